"""A result folder holds one whole run and only what the program wrote (cosim.base.result_folders
and its marker): a re-run replaces the whole folder; `vdsiflc export` and `vdsiflc tune --force`
replace an earlier run of their own and never delete a folder that holds anything else; an
interrupt while the results are written leaves the earlier run whole."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess

import pytest
from cli_runs import VDSIFLC, metrics, tree, vdsiflc
from fmu_driver import cli_refused

from cosim.base.result_folders import MARKER


def test_export_never_deletes_a_folder_that_merely_holds_a_sha256sums(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    (d / "a.iso").write_text("x\n")
    subprocess.run("sha256sum a.iso > SHA256SUMS", shell=True, cwd=d, check=True)
    (d / "photos").mkdir()
    before = tree(d)
    cli_refused(vdsiflc("export", "--out", d), f"--out {d}", "did not write", "a.iso", "photos")
    assert tree(d) == before


def test_files_a_user_added_to_an_earlier_export_are_kept(tmp_path):
    from vdsiflc.commands.export import export

    d = tmp_path / "export"
    export(d, "tuning")
    (d / "notes.txt").write_text("mine")
    before = tree(d)
    cli_refused(vdsiflc("export", "--out", d, "--scenario", "tuning"), "notes.txt",
                "also files vdsiflc export did not write")
    assert tree(d) == before
    (d / "notes.txt").unlink()
    export(d, "tuning")  # the earlier export alone: replaced, by the same bytes
    assert tree(d) == {k: v for k, v in before.items() if k != "notes.txt"}


def test_tune_force_never_deletes_a_folder_holding_a_fake_checkpoint(tmp_path):
    f = tmp_path / "F"
    f.mkdir()
    (f / "checkpoint.pkl").write_bytes(b"not mine to judge")
    (f / "thesis.tex").write_text("years of work")
    before = tree(f)
    cli_refused(vdsiflc("tune", "--out", f, "--force", "--pop", "4", "--gens", "1"), f"--out {f}", "thesis.tex")
    assert tree(f) == before


def test_tune_replaces_only_its_own_earlier_run_and_only_with_force(tuning_run, tmp_path):
    """Without --force a run folder is refused and kept to the byte; with it, replaced by the new
    run; a file a user added, or a folder of a user's files, is refused even with --force."""
    run = tmp_path / "run"
    shutil.copytree(tuning_run, run)
    before = (run / "pareto.csv").read_bytes()
    cli_refused(vdsiflc("tune", "--out", run, "--pop", "4", "--gens", "1", "--workers", "1"),
                f"--out {run} holds a tuning run already", f"--resume {run}", "--force")
    assert (run / "pareto.csv").read_bytes() == before
    done = vdsiflc("tune", "--out", run, "--force", "--pop", "4", "--gens", "1", "--seed", "4", "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert json.loads((run / MARKER).read_text())["written_by"] == "vdsiflc tune"
    (run / "mine.txt").write_text("x")
    cli_refused(vdsiflc("tune", "--out", run, "--force", "--pop", "4", "--gens", "1"), "mine.txt")
    assert (run / "mine.txt").read_text() == "x" and (run / "pareto.csv").is_file()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    cli_refused(vdsiflc("tune", "--pop", "4", "--gens", "1", "--out", mine, "--force"),
                "holds files that vdsiflc tune did not write: notes.txt")
    assert (mine / "notes.txt").read_text() == "mine"


def test_a_rerun_replaces_the_whole_folder(tmp_path, short_scenario):
    d = tmp_path / "D"
    assert vdsiflc("simulate", "--scenario", short_scenario, "--format", "mat", "--out", d).returncode == 0
    assert {"results.mat", "results_siflc_b.csv", "results_siflc_b.mat"} <= set(tree(d))
    assert vdsiflc("simulate", "--scenario", short_scenario, "--no-baseline", "--set", "k=3", "--out",
                   d).returncode == 0
    assert set(tree(d)) == {MARKER, "results.csv", "mission.png", "metrics.json"}
    assert metrics(d)["parameters"]["given"] == {"k": 3.0}


def test_an_interrupt_while_writing_leaves_the_earlier_run_whole(tmp_path, short_scenario, monkeypatch):
    from vdsiflc.commands import simulate as module

    d = tmp_path / "D"
    module.simulate(str(short_scenario), [], [], 0.01, d)
    before = tree(d)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C after results.csv, before mission.png and metrics.json

    monkeypatch.setattr(module, "mission_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        module.simulate(str(short_scenario), [], ["k=3"], 0.01, d)
    assert tree(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D", "short.toml"]  # no half-written stage


def test_a_real_sigint_while_writing_never_leaves_a_mixed_folder(tmp_path, short_scenario):
    d = tmp_path / "D"
    assert vdsiflc("simulate", "--scenario", short_scenario, "--out", d).returncode == 0
    first = tree(d)
    p = subprocess.Popen([*VDSIFLC, "simulate", "--scenario", str(short_scenario), "--set", "k=3", "--out", str(d)],
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in p.stderr:
        if line.startswith("writing results"):
            p.send_signal(signal.SIGINT)
            break
    p.communicate(timeout=60)
    now = tree(d)
    given = json.loads(now["metrics.json"])["parameters"]["given"]
    assert now == first or (given == {"k": 3.0} and set(now) == set(first))  # one run or the other, whole
    assert sorted(x.name for x in tmp_path.iterdir()) == ["D", "short.toml"]
