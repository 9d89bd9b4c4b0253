"""A run is bounded before it starts: a step too small for the machine is refused with the steps
and the memory or disk it would need, workers are capped at the cores, and a long run says how
long it will take and shows its progress even when stderr is no terminal."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from cli_runs import VDSIFLC, cosim, vdsiflc
from fmu_driver import cli_refused


def test_a_tiny_step_is_refused_with_its_size(tmp_path, loop_ssp):
    cli_refused(vdsiflc("simulate", "--step", "1e-9", "--out", tmp_path / "o"), "--step 1e-09",
                "1440000000000 steps", "TiB of memory")
    cli_refused(cosim(loop_ssp, "--step", "1e-9", cwd=tmp_path), "--step 1e-09", "TiB of memory", "larger --step")
    assert not list(tmp_path.iterdir())


def test_memory_and_disk_are_checked_before_a_long_run(tmp_path, monkeypatch):
    """--step 1e-5 on the paper mission: 144 million steps; refused by the memory it needs (here
    as if the machine had 8 GiB) or the disk its CSV needs (as if 1 GiB were free)."""
    import cosim.base.budget as resources

    monkeypatch.setattr(resources, "available_memory", lambda: 8 * 2**30)
    cli_refused(vdsiflc("simulate", "--step", "1e-5", "--no-baseline", "--out", tmp_path / "o"), "--step 1e-05",
                "144000000 steps", "GiB of memory", "7.2 GiB are available")
    monkeypatch.setattr(resources, "available_memory", lambda: 2**50)

    class Small:
        free = 2**30

    monkeypatch.setattr(resources.shutil, "disk_usage", lambda path: Small)
    cli_refused(vdsiflc("simulate", "--step", "1e-5", "--no-baseline", "--out", tmp_path / "o"), "--step 1e-05",
                "GiB of disk", "1.0 GiB free")
    assert not (tmp_path / "o").exists()


def test_workers_are_capped_at_the_cores(tmp_path):
    from cosim.parallel import cores

    done = vdsiflc("tune", "--workers", "1000", "--pop", "4", "--gens", "1", "--out", tmp_path / "run")
    assert done.returncode == 0, done.stderr
    assert f"--workers 1000: this machine has {cores()} cores; using {cores()}" in done.stderr
    assert f"with {cores()} worker(s)" in done.stderr


@pytest.mark.slow  # waits for a progress line 10 s into a long run
def test_a_slow_run_says_so_and_shows_progress_without_a_terminal(tmp_path):
    """A run of a minute or more: the plant integrating by 1e-6 s (the issue's h = 1e-4 s for the
    controller now runs in 1.6 s, its sum's tail by exponentials; 1e-5 s, since the plant's step
    got faster, in under 10 s), 1.44e9 internal steps a run of the paper mission. It says so
    within seconds, then reports its progress every 10 s though stderr is a pipe; Ctrl-C stops it
    and leaves no folder, not even a temporary one."""
    out, tmp = tmp_path / "D", tmp_path / "tmp"
    tmp.mkdir()
    p = subprocess.Popen([*VDSIFLC, "simulate", "--set", "plant.h_int=0.000001", "--step", "1", "--out", str(out)],
                         stderr=subprocess.PIPE, text=True, env={**os.environ, "TMPDIR": str(tmp)},
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    started, lines = time.monotonic(), []
    for line in p.stderr:
        lines.append(line)
        if "% after" in line:
            break
    p.send_signal(signal.SIGINT)
    rest = p.communicate(timeout=60)[1]
    text = "".join(lines)
    assert "VD-SIFLC on paper_mission (1440 s, 1440 steps): expected to take about" in text, text
    assert time.monotonic() - started < 60 and "left" in lines[-1], text
    assert p.returncode == 130 and "interrupted (SIGINT)" in rest and "Traceback" not in rest
    assert not out.exists() and list(tmp.iterdir()) == []
