"""The file rule (cosim.base.output_file; docs/running.md) on every option that names a FILE, as a user
meets it: `cosim verify --junit`, `cosim --output-file`, `vdsiflc pick --out`, the builder's FMUs
and the export's run_with_fmpy.py --output. An existing path is replaced only when it is a file
the program wrote (known by its content), never when it is an input of the same run (by path,
symbolic link or hard link), never a folder or a device; a refusal exits 2 before anything runs
and leaves every byte as it was; what is written is written whole, under the umask."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmu_driver import cli_refused, run_main

PLAN = """system = "uuv_depth_loop.ssp"
stop_time = 2.0
[[requirement]]
id = "DEPTH"
kind = "bound"
signal = "plant.z"
max = 50.0
"""


def cosim(*args, cwd=None):
    from cosim.cli import main

    return run_main(main, args, cwd)


def vdsiflc(*args, cwd=None):
    from vdsiflc.cli import main

    return run_main(main, args, cwd)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): (b"<dir>" if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def export(fmus, tmp_path_factory) -> Path:
    from vdsiflc.commands.export import export as run_export

    out = tmp_path_factory.mktemp("files") / "export"
    run_export(out, "tuning")
    (out / "plan.toml").write_text(PLAN)
    return out


@pytest.fixture
def here(export, tmp_path) -> Path:
    """A copy of the export to spoil: the archive, the plan and a user's own files."""
    folder = tmp_path / "work"
    shutil.copytree(export, folder)
    (folder / "mine.xml").write_text("<notes>a user's own XML</notes>\n")
    (folder / "notes.txt").write_text("a user's notes\n")
    os.symlink("uuv_depth_loop.ssp", folder / "link.ssp")
    os.link(folder / "uuv_depth_loop.ssp", folder / "hard.ssp")
    return folder


@pytest.mark.parametrize("target, words", [
    ("uuv_depth_loop.ssp", "this is"), ("plan.toml", "this is"), ("link.ssp", "this leads to"),
    ("hard.ssp", "a hard link"), ("mine.xml", "not a JUnit file that cosim verify wrote"), ("fmus", "a folder"),
    ("/dev/null", "not a regular file"), ("nowhere/j.xml", "does not exist")])
def test_junit_never_replaces_what_is_not_its_own_and_nothing_runs(here, target, words):
    before = snapshot(here)
    done = cosim("verify", "plan.toml", "--workers", "1", "--junit", target, "--out", "o", cwd=here)
    cli_refused(done, f"--junit {target}", words, "nothing was written")
    assert "cases on" not in done.stderr  # refused before the first case
    assert snapshot(here) == before


def test_junit_replaces_its_own_file_whole_and_not_inside_out(here):
    assert cosim("verify", "plan.toml", "--workers", "1", "--junit", "j.xml", "--out", "o", cwd=here).returncode == 0
    first = (here / "j.xml").read_bytes()
    assert first == (here / "o" / "junit.xml").read_bytes() and b"<!-- generator: cosim verify -->" in first
    (here / "j.xml").write_bytes(first.replace(b'name="DEPTH"', b'name="OLD"'))
    assert cosim("verify", "plan.toml", "--workers", "1", "--junit", "j.xml", "--out", "o", cwd=here).returncode == 0
    again = (here / "j.xml").read_bytes()  # an earlier JUnit file of ours: replaced by this run's
    assert b'name="OLD"' not in again and again == (here / "o" / "junit.xml").read_bytes()
    assert not [p for p in here.iterdir() if ".partial" in p.name]
    cli_refused(cosim("verify", "plan.toml", "--junit", "o/j.xml", "--out", "o", cwd=here), "inside --out o")


@pytest.mark.parametrize("target, words", [
    ("uuv_depth_loop.ssp", "this is"), ("link.ssp", "this leads to"), ("hard.ssp", "a hard link"),
    ("notes.txt", "not a result CSV that cosim wrote"), ("fmus", "a folder"), ("/dev/null", "not a regular file")])
def test_output_file_never_replaces_the_archive_or_a_users_file(here, target, words):
    before = snapshot(here)
    cli_refused(cosim("uuv_depth_loop.ssp", "--stop-time", "1", "--output-file", target, cwd=here),
                f"--output-file {target}", words)
    assert snapshot(here) == before


def test_output_file_replaces_an_earlier_result_and_refuses_its_own_input(here):
    assert cosim("uuv_depth_loop.ssp", "--stop-time", "1", "--output-file", "r.csv", cwd=here).returncode == 0
    first = (here / "r.csv").read_bytes()
    assert first.startswith(b'"time",')
    assert cosim("uuv_depth_loop.ssp", "--stop-time", "2", "--output-file", "r.csv", cwd=here).returncode == 0
    assert len((here / "r.csv").read_bytes()) > len(first)
    (here / "in.csv").write_text('"time","u"\n0.0,0.1\n')  # a CSV of the result form, but this run's input
    cli_refused(cosim("uuv_depth_loop.ssp", "--stop-time", "1", "--start", "controller.k=2", "--input-file", "in.csv",
                      "--output-file", "in.csv", cwd=here), "--output-file in.csv", "an input of this run")


@pytest.fixture(scope="module")
def run(fmus, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pick") / "run"
    assert vdsiflc("tune", "--pop", "4", "--gens", "1", "--seed", "3", "--workers", "1", "--out", out).returncode == 0
    return out


def test_pick_never_writes_over_the_run_or_a_users_file(run, tmp_path):
    (tmp_path / "notes.txt").write_text("a user's notes\n")
    before, mine = snapshot(run), snapshot(tmp_path)
    for out, words in ((tmp_path / "notes.txt", "not an .ssv parameter set that vdsiflc wrote"),
                       (run / "pareto.csv", "an input of this run"),
                       (run / "solutions" / "solution_01.ssv", "an input of this run"),
                       (run / "checkpoint.json", "an input of this run"), (run / "solutions", "a folder")):
        cli_refused(vdsiflc("pick", run, "--index", "1", "--out", out), f"--out {out}", words)
    assert snapshot(run) == before and snapshot(tmp_path) == mine
    assert vdsiflc("pick", run, "--index", "1").returncode == 0  # the run is intact: its default pick
    assert vdsiflc("pick", run, "--index", "1", "--out", tmp_path / "p.ssv").returncode == 0
    assert vdsiflc("pick", run, "--index", "1", "--out", tmp_path / "p.ssv").returncode == 0  # its own: replaced
    from cosim.ssp import read_ssv

    assert read_ssv(tmp_path / "p.ssv") == read_ssv(run / "solutions" / "solution_01.ssv")


def test_the_builder_never_replaces_a_file_it_did_not_build(tmp_path):
    (tmp_path / "vdsiflc_controller.fmu").write_text("a file of someone else's")
    cli_refused(vdsiflc("build", "--out", tmp_path), "vdsiflc_controller.fmu",
                "not an FMU that the vdsiflc builder wrote")
    assert (tmp_path / "vdsiflc_controller.fmu").read_text() == "a file of someone else's"


def test_run_with_fmpy_never_writes_over_the_archive(here):
    script = [sys.executable, "run_with_fmpy.py", "uuv_depth_loop.ssp", "--stop", "0.5"]
    before = snapshot(here)
    for target in ("uuv_depth_loop.ssp", "hard.ssp", "notes.txt", "fmus"):
        done = subprocess.run([*script, "--output", target], cwd=here, capture_output=True, text=True)
        assert done.returncode == 2 and "Traceback" not in done.stderr and f"--output {target}" in done.stderr
    assert snapshot(here) == before
    done = subprocess.run([*script, "--output", "f.csv"], cwd=here, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert subprocess.run([*script, "--output", "f.csv"], cwd=here).returncode == 0  # its own result: replaced


def test_results_honour_the_umask(here, tmp_path):
    old = os.umask(0o027)
    try:
        assert cosim("verify", "plan.toml", "--workers", "1", "--junit", "j.xml", "--out", "o",
                     cwd=here).returncode == 0
        assert cosim("uuv_depth_loop.ssp", "--stop-time", "1", "--output-file", "r.csv", cwd=here).returncode == 0
    finally:
        os.umask(old)
    assert (here / "o").stat().st_mode & 0o777 == 0o750
    for path in (here / "o" / "verdicts.json", here / "j.xml", here / "r.csv"):
        assert path.stat().st_mode & 0o777 == 0o640, path
