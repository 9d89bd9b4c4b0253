"""Ctrl-C (SIGINT) and SIGTERM end a run as the user asked: exit 130 / 143 and no traceback, the
workers stopped within seconds, the checkpoint intact and the command to go on named, and no
result file or temporary folder left behind. (An interrupt while the results are written:
tests/test_result_folders.py; a slow run stopped by Ctrl-C: tests/test_run_budget.py.)"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from cli_runs import VDSIFLC
from process_tools import descendants, mentioning, running


def test_sigterm_is_handled_as_ctrl_c_is(tmp_path, loop_ssp):
    """`cosim` on a slow run (the plant integrating by 1e-6 s: about 20 s), killed with SIGTERM: exit 143,
    no result file, no temporary folder (the unpacked archive and FMUs are removed)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out.csv"
    p = subprocess.Popen([sys.executable, "-m", "cosim", str(loop_ssp), "--start", "plant.h_int=0.000001", "--step",
                          "1", "--stop-time", "600", "--output-file", str(out)], stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "TMPDIR": str(tmp)})
    for line in p.stderr:
        if "expected to take about" in line:
            break
    assert list(tmp.iterdir())  # the archive unpacked while it runs
    p.send_signal(signal.SIGTERM)
    rest = p.communicate(timeout=60)[1]
    assert p.returncode == 143 and "interrupted (SIGTERM); nothing of this run was kept" in rest, rest
    assert not out.exists() and list(tmp.iterdir()) == []


def wait_until(done, seconds=5.0) -> None:
    """Processes end and folders go a little after the parent exits: poll done() for a while."""
    deadline = time.monotonic() + seconds
    while not done() and time.monotonic() < deadline:
        time.sleep(0.1)


@pytest.mark.slow  # a tuning run per case, signalled mid-run
@pytest.mark.parametrize("sig,backend", [(signal.SIGINT, ["--workers", "2"]), (signal.SIGTERM, ["--workers", "2"]),
                                         (signal.SIGINT, ["--dask", "local"])],
                         ids=["sigint-pool", "sigterm-pool", "sigint-dask"])
def test_an_interrupted_tune_stops_its_workers_keeps_its_checkpoint_and_leaves_no_temporary_folder(
        tmp_path, sig, backend):
    out, tmp = tmp_path / f"run-{sig.name}", tmp_path / "tmp"
    tmp.mkdir()
    # a shell's background job inherits SIGINT ignored, and a Python started so keeps ignoring it:
    # the run under test gets the default disposition whatever launched pytest
    p = subprocess.Popen([*VDSIFLC, "tune", "--pop", "12", "--gens", "400", *backend, "--out", str(out)],
                         stderr=subprocess.PIPE, text=True, env={**os.environ, "TMPDIR": str(tmp)},
                         start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in p.stderr:  # a few generations in, so that there is a checkpoint
        if line.startswith("gen   3/"):
            break
    workers = descendants(p.pid)
    assert workers  # the pool's or the cluster's processes
    start = time.monotonic()
    # Ctrl-C signals the whole process group, workers included; SIGTERM (kill) the parent alone
    os.killpg(p.pid, sig) if sig == signal.SIGINT else p.send_signal(sig)
    rest = p.stderr.read()
    assert p.wait(timeout=30) == 128 + sig
    assert time.monotonic() - start < 10  # within seconds
    assert "Traceback" not in rest and f"vdsiflc tune --resume {out}" in rest
    wait_until(lambda: not running(workers) and not mentioning(str(out)))
    assert not running(workers) and mentioning(str(out)) == []  # no worker left behind
    wait_until(lambda: not list(tmp.iterdir()))
    assert list(tmp.iterdir()) == []  # no temporary folder left behind
    from vdsiflc.tuning.nsga2 import load_checkpoint

    state = load_checkpoint(out)  # intact, and where the message says
    # at least the first generation: the saves after it may be spaced (nsga2.Checkpoints), as they
    # are whenever a save (its fsync) takes over 50 ms on a loaded machine, against 25 ms generations
    assert f"holds {len(state.history)} of 400 generations" in rest and len(state.history) >= 1
