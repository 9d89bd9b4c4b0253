"""Dask for real: a scheduler and two workers started as separate processes on 127.0.0.1, a
small tuning run through them with one worker killed (SIGKILL) mid-run, and the same Pareto set
as the local pool gives; every process gone at the end."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
VDSIFLC = [sys.executable, "-m", "vdsiflc.cli"]
TUNE = ["tune", "--pop", "12", "--gens", "6", "--seed", "3"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").exists() and "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()


@pytest.mark.slow
def test_a_run_through_a_real_cluster_survives_a_killed_worker(tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                       "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([str(BIN / "dask"), "worker", "--scheduler-file", str(scheduler_file),
                                           "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        run = subprocess.Popen([*VDSIFLC, *TUNE, "--dask", address, "--out", str(tmp_path / "dask")],
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        killed, said = False, []
        for line in run.stderr:
            said.append(line)
            if line.startswith("gen   2/") and not killed:
                os.kill(procs[1].pid, signal.SIGKILL)  # one worker dies mid-run, without a word
                killed = True
        assert run.wait(timeout=600) == 0 and killed, "".join(said[-30:])
        pool = subprocess.run([*VDSIFLC, *TUNE, "--workers", "2", "--out", str(tmp_path / "pool")],
                              capture_output=True, text=True, timeout=600)
        assert pool.returncode == 0, pool.stderr[-2000:]
        assert (tmp_path / "dask" / "pareto.csv").read_bytes() == (tmp_path / "pool" / "pareto.csv").read_bytes()
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    assert not any(_alive(p.pid) for p in procs)
