"""cosim.parallel's Dask LocalCluster: its workers run without the MALLOC_TRIM_THRESHOLD_ that
Dask's nanny gives them (it hands every freed result frame back to the OS, so that each run
faults its memory in again: a tuning evaluation 30 % slower, docs/performance.md) and without
the statistical profiler (a thread taking the GIL every 10 ms: a robust tuning 7 % slower)."""

from __future__ import annotations

import os

import dask

from cosim.parallel import DaskRunner


def _environment(folder, chunk):
    return [os.environ.get("MALLOC_TRIM_THRESHOLD_") for _ in chunk]


def test_local_dask_workers_keep_glibcs_own_malloc_trimming(tmp_path):
    (tmp_path / "some.file").write_bytes(b"data")  # what the jobs need travels with them
    runner = DaskRunner(tmp_path, ["some.file"], "local", workers=1, tmp_root=str(tmp_path))
    try:
        assert runner.map(_environment, [1, 2]) == [None, None]
        # the rest of the nanny's environment is as Dask sets it (one thread for numerical libraries)
        assert runner.client.run(lambda: os.environ.get("OMP_NUM_THREADS")) == {
            w: "1" for w in runner.client.scheduler_info()["workers"]}
        assert set(runner.client.run(lambda: dask.config.get("distributed.worker.profile.enabled")).values()) == {False}
    finally:
        runner.close()
