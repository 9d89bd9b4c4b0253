"""Every process a command starts ends with it, and a cut pipe or a SIGKILL leaves nothing
(docs/running.md), run as CI runs commands: in subprocesses, their output piped and cut, the
whole job killed. A closed stdout or stderr ends the run as an interrupt does (exit 141, the
workers stopped, nothing half-written) within seconds; after `kill -9` the workers end at once,
and the next run removes the staging folders and temporary roots that the killed one left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from process_tools import descendants, running, until

COSIM = [sys.executable, "-m", "cosim"]
VDSIFLC = [sys.executable, "-m", "vdsiflc.cli"]


@pytest.fixture(scope="module")
def export(fmus, tmp_path_factory) -> Path:
    """A fresh export: the paper mission's archive and its acceptance plan (30 cases, ~25 s)."""
    from vdsiflc.commands.export import export as run_export

    out = tmp_path_factory.mktemp("processes") / "export"
    run_export(out)
    return out


@pytest.fixture
def env(tmp_path) -> dict:
    """The commands' temporary folder, to see what they leave there."""
    (tmp_path / "tmp").mkdir()
    return {**os.environ, "TMPDIR": str(tmp_path / "tmp")}


def leftovers(folder: Path, env: dict) -> list[str]:
    """What a run left: staging folders beside its results, anything in its temporary folder."""
    return sorted([p.name for p in folder.iterdir() if ".partial-" in p.name or ".old-" in p.name]
                  + os.listdir(env["TMPDIR"]))


def cut(cmd: list, cwd: Path, env: dict, both: bool) -> tuple[int, float, str]:
    """Run cmd with its stdout (and, if both, its stderr) into a pipe that is closed after the
    first line, as `cmd 2>&1 | head -1` (`cmd | head -0`) does; (exit status, seconds from the
    cut to the end, stderr when it was not cut)."""
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, text=True,
                         stderr=subprocess.STDOUT if both else subprocess.PIPE)
    if both:
        p.stdout.readline()
    p.stdout.close()
    start = time.monotonic()
    try:
        code = p.wait(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"{cmd}: still running 60 s after its output was closed")
    return code, time.monotonic() - start, "" if both else p.stderr.read()


@pytest.mark.parametrize("both", [True, False], ids=["stdout-and-stderr", "stdout-only"])
def test_a_cut_pipe_ends_verify_at_once_and_leaves_nothing(export, env, both):
    code, seconds, err = cut([*COSIM, "verify", "uuv_depth_acceptance.toml", "--workers", "2", "--out", "o"],
                             export, env, both)
    assert code == 128 + signal.SIGPIPE and seconds < 10
    assert "Traceback" not in err and (both or "stdout or stderr was closed); nothing of this run was kept" in err)
    assert not (export / "o").exists() and leftovers(export, env) == []


@pytest.mark.parametrize("cmd", [["tune", "--pop", "8", "--gens", "300", "--workers", "2", "--out", "run"],
                                 ["simulate", "--out", "sim"]], ids=["tune", "simulate"])
def test_a_cut_stdout_ends_a_vdsiflc_command_with_a_word(fmus, tmp_path, env, cmd):
    code, seconds, err = cut([*VDSIFLC, *cmd], tmp_path, env, both=False)
    assert code == 128 + signal.SIGPIPE and seconds < 10
    assert "Traceback" not in err and "interrupted (SIGPIPE: stdout or stderr was closed)" in err
    assert not (tmp_path / "sim").exists() and leftovers(tmp_path, env) == []


def started(cmd: list, cwd: Path, env: dict, workers: int) -> tuple[subprocess.Popen, set[int]]:
    """cmd running with its workers (its descendants) up."""
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert until(lambda: len(descendants(p.pid)) >= workers, 30), "the workers never started"
    time.sleep(0.5)  # mid-chunk
    return p, descendants(p.pid)


def test_kill_9_of_verify_takes_its_workers_and_the_next_run_sweeps_what_it_left(export, env):
    p, workers = started([*COSIM, "verify", "uuv_depth_acceptance.toml", "--workers", "2", "--out", "o"],
                         export, env, 2)
    p.kill()
    p.wait()
    assert until(lambda: not running(workers), 3), f"workers {running(workers)} outlived their parent"
    left = leftovers(export, env)
    assert any(n.startswith(".o.partial-") for n in left) and any(n.startswith("cosim-verify-") for n in left)
    done = subprocess.run([*COSIM, "verify", "uuv_depth_acceptance.toml", "--workers", "1", "--out", "o",
                           "--cases", "cross*"], cwd=export, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert leftovers(export, env) == []


def test_kill_9_of_tune_takes_its_workers_and_the_next_run_sweeps_its_root(fmus, tmp_path, env):
    cmd = [*VDSIFLC, "tune", "--pop", "8", "--gens", "300", "--workers", "2"]
    p, workers = started([*cmd, "--out", "run"], tmp_path, env, 2)
    p.kill()
    p.wait()
    assert until(lambda: not running(workers), 3), f"workers {running(workers)} outlived their parent"
    assert [n for n in os.listdir(env["TMPDIR"]) if n.startswith("vdsiflc-tune-")]
    (Path(env["TMPDIR"]) / "vdsiflc-tune-mine").mkdir()  # a folder of that name but without our marker
    done = subprocess.run([*VDSIFLC, "tune", "--pop", "4", "--gens", "1", "--workers", "1", "--out", "again"],
                          cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert os.listdir(env["TMPDIR"]) == ["vdsiflc-tune-mine"]  # ours swept, the other left
