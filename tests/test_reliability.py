"""The third round of bad input (the reliability issue), case by case with its own commands:
nothing the program did not write is ever deleted; no checkpoint or archive makes it run code
or read outside itself; every metric describes what ran; a run is bounded before it starts;
every refusal names the option, file, key or parameter and the rule (exit 2, no traceback)."""

from __future__ import annotations

import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_driver import cli_refused, run_main

from cosim.base.result_folders import MARKER

VDSIFLC = [sys.executable, "-m", "vdsiflc.cli"]
SHORT = """stop_time = 10.0
seed = 3
[reference]
times = [0.0]
depths = [20.0]
"""


def vdsiflc(*args, cwd=None):
    from vdsiflc.cli import main

    return run_main(main, args, cwd)


def cosim(*args, cwd=None):
    from cosim.cli import main

    return run_main(main, args, cwd)


def tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): (b"<dir>" if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob("*"))}


@pytest.fixture
def short(tmp_path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


@pytest.fixture(scope="module")
def ssp(tmp_path_factory) -> Path:
    """The depth loop as an .ssp of the tuning scenario (what `vdsiflc export` ships)."""
    from cosim.ssp import write_ssp
    from vdsiflc.depth_loop import default_parameters
    from vdsiflc.handoff import handoff_system
    from vdsiflc.scenario import load_scenario

    path = tmp_path_factory.mktemp("ssp") / "loop.ssp"
    return write_ssp(handoff_system(load_scenario("tuning"), default_parameters()), path)


@pytest.fixture(scope="module")
def tuning_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tune") / "run"
    done = vdsiflc("tune", "--pop", "4", "--gens", "2", "--seed", "3", "--workers", "1", "--out", out)
    assert done.returncode == 0, done.stderr
    return out


# ---------------------------------------------------------------- 1. data loss


def test_1_export_never_deletes_a_folder_that_merely_holds_a_sha256sums(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    (d / "a.iso").write_text("x\n")
    subprocess.run("sha256sum a.iso > SHA256SUMS", shell=True, cwd=d, check=True)
    (d / "photos").mkdir()
    before = tree(d)
    cli_refused(vdsiflc("export", "--out", d), f"--out {d}", "did not write", "a.iso", "photos")
    assert tree(d) == before


def test_1_files_a_user_added_to_an_earlier_export_are_kept(tmp_path):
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


def test_1_tune_force_never_deletes_a_folder_holding_a_fake_checkpoint(tmp_path):
    f = tmp_path / "F"
    f.mkdir()
    (f / "checkpoint.pkl").write_bytes(b"not mine to judge")
    (f / "thesis.tex").write_text("years of work")
    before = tree(f)
    cli_refused(vdsiflc("tune", "--out", f, "--force", "--pop", "4", "--gens", "1"), f"--out {f}", "thesis.tex")
    assert tree(f) == before


def test_1_tune_force_replaces_only_the_files_of_the_earlier_run(tuning_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tuning_run, run)
    cli_refused(vdsiflc("tune", "--out", run, "--pop", "4", "--gens", "1", "--workers", "1"), "--force")
    done = vdsiflc("tune", "--out", run, "--force", "--pop", "4", "--gens", "1", "--seed", "4", "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert json.loads((run / MARKER).read_text())["written_by"] == "vdsiflc tune"
    (run / "mine.txt").write_text("x")
    cli_refused(vdsiflc("tune", "--out", run, "--force", "--pop", "4", "--gens", "1"), "mine.txt")
    assert (run / "mine.txt").read_text() == "x" and (run / "pareto.csv").is_file()


# ---------------------------------------------------------------- 2. code from a data file


def test_2_a_crafted_pickle_checkpoint_is_never_unpickled(tmp_path):
    import pickle

    marker = tmp_path / "code-ran"

    class Crafted:
        def __reduce__(self):
            return (exec, (f"open({str(marker)!r}, 'w').write('x')",))

    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoint.pkl").write_bytes(pickle.dumps(Crafted()))
    (run / MARKER).write_text(json.dumps({"written_by": "vdsiflc tune", "files": ["checkpoint.pkl"]}))
    cli_refused(vdsiflc("tune", "--resume", run), "checkpoint.pkl", "pickle", "does not read")
    assert not marker.exists()


def test_2_every_single_bit_flip_of_a_checkpoint_is_refused_before_anything_runs(tuning_run):
    from vdsiflc.tuning.checkpoint import CheckpointError
    from vdsiflc.tuning.nsga2 import load_checkpoint

    raw = (tuning_run / "checkpoint.json").read_bytes()
    rng = random.Random(300)
    with_copy = tuning_run.parent / "flipped"
    shutil.copytree(tuning_run, with_copy, dirs_exist_ok=True)
    refused = 0
    for _ in range(300):
        bit = rng.randrange(8 * len(raw))
        flipped = bytearray(raw)
        flipped[bit // 8] ^= 1 << (bit % 8)
        (with_copy / "checkpoint.json").write_bytes(bytes(flipped))
        try:
            load_checkpoint(with_copy)
        except CheckpointError as exc:
            assert "checkpoint.json" in str(exc)
            refused += 1
    assert refused == 300
    (with_copy / "checkpoint.json").write_bytes(raw)
    load_checkpoint(with_copy)  # the intact file loads


def test_2_a_flipped_settling_time_is_refused_by_the_command_and_changes_nothing(tuning_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tuning_run, run)
    text = (run / "checkpoint.json").read_text()
    data = json.loads(text)
    ts = data["content"]["evaluated"][0]["settling_time"]
    data["content"]["evaluated"][0]["settling_time"] = ts + 1.0  # an edit that stays valid JSON
    (run / "checkpoint.json").write_text(json.dumps(data, indent=1))
    before = tree(run)
    cli_refused(vdsiflc("tune", "--resume", run, "--workers", "1"), "does not match its SHA-256 checksum")
    assert tree(run) == before


def test_2_resuming_from_the_data_checkpoint_continues_exactly(tmp_path):
    """An NSGA-II run rebuilt from its checkpoint asks for the same generations as the run it was
    saved from, kept in memory (the reference), to its end."""
    from pymoo.problems.static import StaticProblem

    from vdsiflc.tuning.config import load_config
    from vdsiflc.tuning.nsga2 import load_checkpoint, new_run, save_checkpoint

    def generation(state) -> np.ndarray:  # a cheap stand-in for the FMU runs: three smooth objectives
        pop = state.algorithm.ask()
        X = pop.get("X")
        F = np.column_stack([X[:, 0] ** 2 + X[:, 1], (X[:, 0] - 2) ** 2 + X[:, 2], np.sin(X[:, 3]) + X[:, 4]])
        state.algorithm.evaluator.eval(StaticProblem(state.algorithm.problem, F=F), pop)
        state.algorithm.tell(infills=pop)
        state.history.append({"generation": state.algorithm.n_gen - 1})
        return X

    original = new_run(load_config("paper"), 12, 8, 3)
    for _ in range(3):
        generation(original)
    save_checkpoint(original, tmp_path)
    resumed = load_checkpoint(tmp_path)
    while original.algorithm.has_next():
        np.testing.assert_array_equal(generation(original), generation(resumed))
    assert not resumed.algorithm.has_next()
    np.testing.assert_array_equal(original.algorithm.opt.get("F"), resumed.algorithm.opt.get("F"))


def test_2_the_incremental_evaluations_text_writes_the_same_content(tmp_path):
    """RowsText (the evaluations' JSON made once per row) gives what a whole json.dumps
    of them gives, over appends, with a non-finite value, and for a list that is not its own."""
    from vdsiflc.tuning import checkpoint

    rows, text = [{"generation": 1, "t_s": 12.5, "itae": 3.0}], checkpoint.RowsText()
    content = {"config": {"name": "x"}, "n": 3}
    whole, spliced = tmp_path / "whole", tmp_path / "spliced"
    whole.mkdir(), spliced.mkdir()
    for extra in ([], [{"generation": 2, "t_s": float("inf"), "itae": 1e300}], [{"generation": 3, "t_s": -0.0}]):
        rows += extra
        checkpoint.save({**content, "evaluated": rows}, whole)
        checkpoint.save(content, spliced, texts={"evaluated": text.text(rows)})
        assert checkpoint.load(whole) == checkpoint.load(spliced)
        assert checkpoint.load(spliced)["evaluated"][1:2] == [{"generation": 2, "t_s": float("inf"), "itae": 1e300}][
            :len(rows) - 1]
    assert text.text(rows[:1]) == json.dumps([checkpoint._plain(rows[0])], separators=checkpoint.SEPARATORS)


def test_2_a_checkpoint_of_other_library_versions_is_refused(tuning_run, tmp_path, monkeypatch):
    from vdsiflc.tuning import checkpoint
    from vdsiflc.tuning.nsga2 import load_checkpoint

    run = tmp_path / "run"
    shutil.copytree(tuning_run, run)
    content = json.loads((run / "checkpoint.json").read_text())["content"]
    monkeypatch.setattr(checkpoint, "library_versions", lambda: {**content["libraries"], "pymoo": "0.0.1"})
    checkpoint.save({k: v for k, v in content.items() if k != "libraries"}, run)  # a whole, honest file
    monkeypatch.undo()
    with pytest.raises(checkpoint.CheckpointError, match=r"written with pymoo 0\.0\.1; this is pymoo .*new run"):
        load_checkpoint(run)


# ---------------------------------------------------------------- 3. silent wrong answers


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


def test_3_a_mission_set_by_set_is_measured_as_it_ran(tmp_path, short):
    from fmpy.util import read_csv

    from vdsiflc.metrics import settling_time

    out = tmp_path / "set"
    done = vdsiflc("simulate", "--scenario", short, "--no-baseline", "--set", "mission.ref_depth[1]=30", "--out", out)
    assert done.returncode == 0, done.stderr
    block = _metrics(out)["VD-SIFLC"]["blocks"][0]
    r = read_csv(str(out / "results.csv"))
    assert block["z_ref"] == 30.0 and np.all(r["mission.z_ref"] == 30.0)
    # the same dive from a scenario file that says 30 m, and the band of 2 % of 30 m on the recorded error
    (tmp_path / "thirty.toml").write_text(SHORT.replace("depths = [20.0]", "depths = [30.0]"))
    other = tmp_path / "file"
    assert vdsiflc("simulate", "--scenario", tmp_path / "thirty.toml", "--no-baseline", "--out", other).returncode == 0
    assert _metrics(other)["VD-SIFLC"]["blocks"][0] == block
    direct = settling_time(r["time"], r["mission.z_ref"] - r["plant.z"], 0.0, 10.0, 30.0)
    assert block["settling_time"] == (None if direct == float("inf") else direct)
    assert _metrics(out)["start_values"]["VD-SIFLC"]["mission.ref_depth[1]"] == 30.0


def test_3_a_negative_reference_time_is_refused(tmp_path):
    bad = tmp_path / "neg.toml"
    bad.write_text(SHORT.replace("times = [0.0]", "times = [-5.0]"))
    cli_refused(vdsiflc("simulate", "--scenario", bad, "--out", tmp_path / "o"), str(bad), "times[0] = -5",
                "at least 0")


def test_3_z_initial_sets_the_vehicle_start_depth_too(tmp_path):
    from fmpy.util import read_csv

    sc = tmp_path / "deep.toml"
    sc.write_text("z_initial = 20.0\n" + SHORT.replace("depths = [20.0]", "depths = [25.0]"))
    out = tmp_path / "o"
    assert vdsiflc("simulate", "--scenario", sc, "--no-baseline", "--out", out).returncode == 0
    r = read_csv(str(out / "results.csv"))
    assert r["plant.z"][0] == 20.0  # the vehicle starts at 20 m
    block = _metrics(out)["VD-SIFLC"]["blocks"][0]
    assert block["ref_before"] == 20.0 and block["z_ref"] == 25.0  # a 5 m step
    start = _metrics(out)["start_values"]["VD-SIFLC"]
    assert start["controller.z_initial"] == 20.0 and start["plant.x0[4]"] == 20.0
    both = tmp_path / "both.toml"
    both.write_text(SHORT + "[plant]\n\"x0[4]\" = 3.0\n")
    cli_refused(vdsiflc("simulate", "--scenario", both, "--out", out), "[plant] x0[4]", "z_initial")


@pytest.mark.parametrize("sets,words", [
    (["k=1_5"], ["--set k = 1_5", "is not a number"]),
    (["k=１.５"], ["--set k = １.５", "is not a number"]),
    (["k=2", "k=3"], ["--set k is given twice (k=2, k=3)"]),
    (["k=2", "controller.k=3"], ["--set k is given twice"]),
])
def test_3_number_text_is_what_toml_and_json_write_and_names_come_once(tmp_path, short, sets, words):
    out = tmp_path / "o"
    cli_refused(vdsiflc("simulate", "--scenario", short, "--set", *sets, "--out", out), *words)
    assert not out.exists()


# ---------------------------------------------------------------- 4. stale and mixed result folders


def test_4_a_rerun_replaces_the_whole_folder(tmp_path, short):
    d = tmp_path / "D"
    assert vdsiflc("simulate", "--scenario", short, "--format", "mat", "--out", d).returncode == 0
    assert {"results.mat", "results_siflc_b.csv", "results_siflc_b.mat"} <= set(tree(d))
    assert vdsiflc("simulate", "--scenario", short, "--no-baseline", "--set", "k=3", "--out", d).returncode == 0
    assert set(tree(d)) == {MARKER, "results.csv", "mission.png", "metrics.json"}
    assert _metrics(d)["parameters"]["given"] == {"k": 3.0}


def test_4_an_interrupt_while_writing_leaves_the_earlier_run_whole(tmp_path, short, monkeypatch):
    from vdsiflc.commands import simulate as module

    d = tmp_path / "D"
    module.simulate(str(short), [], [], 0.01, d)
    before = tree(d)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C after results.csv, before mission.png and metrics.json

    monkeypatch.setattr(module, "mission_figure", interrupted)
    with pytest.raises(KeyboardInterrupt):
        module.simulate(str(short), [], ["k=3"], 0.01, d)
    assert tree(d) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D", "short.toml"]  # no half-written stage


def test_4_a_real_sigint_never_leaves_a_mixed_folder(tmp_path, short):
    d = tmp_path / "D"
    assert vdsiflc("simulate", "--scenario", short, "--out", d).returncode == 0
    first = tree(d)
    p = subprocess.Popen([*VDSIFLC, "simulate", "--scenario", str(short), "--set", "k=3", "--out", str(d)],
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


# ---------------------------------------------------------------- 5. tracebacks


def test_5_a_tiny_step_is_refused_with_its_size(tmp_path, ssp):
    cli_refused(vdsiflc("simulate", "--step", "1e-9", "--out", tmp_path / "o"), "--step 1e-09",
                "1440000000000 steps", "TiB of memory")
    cli_refused(cosim(ssp, "--step", "1e-9", cwd=tmp_path), "--step 1e-09", "TiB of memory", "larger --step")
    assert not list(tmp_path.iterdir())


def test_5_memory_and_disk_are_checked_before_a_long_run(tmp_path, monkeypatch):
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


@pytest.mark.parametrize("text,words", [("", ["empty"]), ('"time","plant.u"\n', ["a header and no rows"])])
def test_5_an_empty_input_file_is_named(tmp_path, ssp, text, words):
    f = tmp_path / "F.csv"
    f.write_text(text)
    cli_refused(cosim(ssp, "--input-file", f, cwd=tmp_path), f"--input-file {f}", *words)


# ---------------------------------------------------------------- 6. unbounded resources


def test_6_workers_are_capped_at_the_cores(tmp_path):
    from cosim.parallel import cores

    done = vdsiflc("tune", "--workers", "1000", "--pop", "4", "--gens", "1", "--out", tmp_path / "run")
    assert done.returncode == 0, done.stderr
    assert f"--workers 1000: this machine has {cores()} cores; using {cores()}" in done.stderr
    assert f"with {cores()} worker(s)" in done.stderr


@pytest.mark.slow  # waits for a progress line 10 s into a long run
def test_6_a_slow_run_says_so_and_shows_progress_without_a_terminal(tmp_path):
    """A run of several minutes: the plant integrating by 1e-5 s (the issue's h = 1e-4 s for the
    controller now runs in 1.6 s, its sum's tail by exponentials), 1.44e8 internal steps a run
    of the paper mission. It says so within seconds, then reports its progress every 10 s though
    stderr is a pipe; Ctrl-C stops it and leaves no folder, not even a temporary one."""
    out, tmp = tmp_path / "D", tmp_path / "tmp"
    tmp.mkdir()
    p = subprocess.Popen([*VDSIFLC, "simulate", "--set", "plant.h_int=0.00001", "--step", "1", "--out", str(out)],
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


def test_6_sigterm_is_handled_as_ctrl_c_is(tmp_path, ssp):
    """`cosim` on a slow run (the plant integrating by 1e-5 s), killed with SIGTERM: exit 143,
    no result file, no temporary folder (the unpacked archive and FMUs are removed)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out.csv"
    p = subprocess.Popen([sys.executable, "-m", "cosim", str(ssp), "--start", "plant.h_int=0.00001", "--step", "1",
                          "--stop-time", "600", "--output-file", str(out)], stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "TMPDIR": str(tmp)})
    for line in p.stderr:
        if "expected to take about" in line:
            break
    assert list(tmp.iterdir())  # the archive unpacked while it runs
    p.send_signal(signal.SIGTERM)
    rest = p.communicate(timeout=60)[1]
    assert p.returncode == 143 and "interrupted (SIGTERM); nothing of this run was kept" in rest, rest
    assert not out.exists() and list(tmp.iterdir()) == []


@pytest.mark.slow  # a tuning run, interrupted
@pytest.mark.parametrize("backend", [["--workers", "2"], ["--dask", "local"]])
def test_6_an_interrupted_tune_leaves_no_temporary_folder(tmp_path, backend):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "run"
    p = subprocess.Popen([*VDSIFLC, "tune", "--pop", "12", "--gens", "400", *backend, "--out", str(out)],
                         stderr=subprocess.PIPE, text=True, env={**os.environ, "TMPDIR": str(tmp)},
                         start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in p.stderr:
        if line.startswith("gen   2/"):
            break
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C: the whole process group, workers included
    rest = p.communicate(timeout=60)[1]
    assert p.returncode == 130 and "Traceback" not in rest, rest
    deadline = time.monotonic() + 5
    while list(tmp.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert list(tmp.iterdir()) == []


def _with_members(ssp: Path, target: Path, extra: dict[str, bytes], replace_ssd=None) -> Path:
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if replace_ssd and info.filename == "SystemStructure.ssd":
                data = replace_ssd(data.decode()).encode()
            dst.writestr(info.filename, data)
        for name, data in extra.items():
            dst.writestr(name, data)
    return target


def test_6_an_ssp_unpacks_only_what_the_system_uses_within_limits(tmp_path, ssp, monkeypatch):
    from cosim.ssp import read_ssp

    bomb = _with_members(ssp, tmp_path / "bomb.ssp", {"junk.bin": bytes(2**28)})  # 256 MiB of zeros, unused
    assert bomb.stat().st_size < ssp.stat().st_size + 2**20
    system = read_ssp(bomb)
    unpacked = {p.relative_to(system.resources.name).as_posix() for p in Path(system.resources.name).rglob("*")
                if p.is_file()}
    assert "junk.bin" not in unpacked and "SystemStructure.ssd" in unpacked
    assert cosim(bomb, "--stop-time", "1", "--output-file", tmp_path / "out.csv").returncode == 0
    # the same zeros as the plant's parameter set: used, so held to the ratio limit
    used = _with_members(ssp, tmp_path / "used.ssp", {"resources/zeros.ssv": bytes(2**28)},
                         lambda ssd: ssd.replace("resources/plant.ssv", "resources/zeros.ssv"))
    cli_refused(cosim(used, cwd=tmp_path), "resources/zeros.ssv", "times larger")
    import cosim.base.archives as archives

    monkeypatch.setattr(archives, "MAX_MEMBERS", 3)
    cli_refused(cosim(ssp, cwd=tmp_path), "members, more than the 3")


# ---------------------------------------------------------------- 7. an archive is its own world


@pytest.mark.parametrize("old,new,words", [
    ("resources/vdsiflc_plant.fmu", "../../../../../../tmp/vdsiflc_plant.fmu", ["its '..' leads outside"]),
    ("resources/vdsiflc_plant.fmu", "/tmp/vdsiflc_plant.fmu", ["it is an absolute path"]),
    ("resources/plant.ssv", "/etc/passwd", ["/etc/passwd", "it is an absolute path"]),
    ("resources/plant.ssv", "../../../../../../../etc/passwd", ["its '..' leads outside"]),
    ("resources/plant.ssv", "resources\\plant.ssv", ["backslash"]),
    ("resources/plant.ssv", "C:/resources/plant.ssv", ["drive or a URI scheme"]),
    ("resources/plant.ssv", "file:///etc/passwd", ["drive or a URI scheme"]),
])
def test_7_every_path_an_ssp_names_stays_inside_it(tmp_path, ssp, old, new, words):
    hostile = _with_members(ssp, tmp_path / "hostile.ssp", {}, lambda ssd: ssd.replace(old, new))
    done = cosim(hostile, cwd=tmp_path)
    cli_refused(done, repr(new), *words)
    assert "root:" not in done.stderr  # /etc/passwd was never read


def test_7_a_member_with_a_backslash_name_refuses_the_archive(tmp_path, ssp):
    hostile = _with_members(ssp, tmp_path / "evil.ssp", {"..\\..\\winevil.txt": b"x"})
    cli_refused(cosim(hostile, cwd=tmp_path), "..\\\\..\\\\winevil.txt", "backslash")
    assert not list(tmp_path.rglob("*winevil*"))


def test_7_an_ssd_names_only_files_in_its_folder(tmp_path, fmus):
    from cosim.ssp import read_ssd
    from cosim.system import SystemDescriptionError

    folder = tmp_path / "sys"
    folder.mkdir()
    ssd = folder / "s.ssd"
    text = (Path(__file__).parent.parent / "models" / "uuv_depth_loop.ssd").read_text()
    ssd.write_text(text.replace("resources/vdsiflc_plant.fmu", str(fmus["vdsiflc_plant"])))
    with pytest.raises(SystemDescriptionError, match="it is an absolute path"):
        read_ssd(ssd)
    (folder / "link").symlink_to(Path(fmus["vdsiflc_plant"]).parent)
    ssd.write_text(text.replace("resources/vdsiflc_plant.fmu", "link/vdsiflc_plant.fmu"))
    with pytest.raises(SystemDescriptionError, match="through a symbolic link"):
        read_ssd(ssd)


# ---------------------------------------------------------------- 8. messages that mislead


@pytest.mark.parametrize("args,words", [
    (["--params", "nosuch.ssv"], ["--params nosuch.ssv: no such file"]),
    (["--set", "plant.z=3"], ["plant.z is an output of the plant FMU, not a parameter"]),
    (["--set", "a1=13"], ["controller: a1 = 13 must not exceed b = 10.1324 (a1 is the lower bound)"]),
    (["--set", "tau=0.001"], ["controller: tau = 0.001 must be at least one sample period h = 0.01"]),
    (["--set", "x_e=0.05"], ["controller: x_e = 0.05 must be smaller than x_p = 0.02"]),
    (["--set", "k=1e400"], ["--set k = 1e400: 1e400 is not a finite number"]),
    (["--set", "plant.seed=-1"], ["outside the declared range [0, 2147483647]"]),
    (["--step", "0.0137"], ["--step 0.0137: the run from 0 s to 10 s is not a whole number of steps"]),
    (["--set", "z_initial=3"], ["controller.z_initial is the start depth", "z_initial"]),
])
def test_8_messages_name_what_is_wrong_and_the_rule(tmp_path, short, args, words):
    out = tmp_path / "o"
    done = vdsiflc("simulate", "--scenario", short, "--out", out, *args, cwd=tmp_path)
    cli_refused(done, *words)
    assert "fmi2" not in done.stderr and "the system file" not in done.stderr
    assert not out.exists()


@pytest.mark.parametrize("extra,words", [
    ("[plant]\nz = 3.0\n", ["[plant] 'z' is a plant output, not a parameter", "the start depth is z_initial"]),
    ("[internal_waves]\nwindows = [[60.0, 30.0]]\n",
     ["internal-wave window [60, 30]: its end must be after its start"]),
])
def test_8_scenario_messages(tmp_path, extra, words):
    sc = tmp_path / "s.toml"
    sc.write_text(SHORT + extra)
    cli_refused(vdsiflc("simulate", "--scenario", sc, "--out", tmp_path / "o"), str(sc), *words)


def test_8_tune_options_are_named_and_a_refused_tune_leaves_no_folder(tmp_path):
    out = tmp_path / "F"
    cli_refused(vdsiflc("tune", "--seed", "-1", "--out", out), "--seed -1: a seed is a whole number from 0 to")
    cli_refused(vdsiflc("tune", "--workers", "0", "--pop", "4", "--gens", "1", "--out", out),
                "--workers 0: at least one worker is needed")
    cli_refused(vdsiflc("tune", "--pop", "3", "--out", out), "--pop 3")
    cli_refused(vdsiflc("tune", "--pop", "1_0", "--out", out), "argument --pop", "'1_0' is not a number")
    assert not out.exists()


def test_8_system_errors_are_in_words_not_errno(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    done = vdsiflc("simulate", "--out", a_file)
    cli_refused(done, f"--out {a_file}: this is a file, not a folder")
    done = vdsiflc("simulate", "--scenario", "tuning", "--no-baseline", "--out", a_file / "sub")
    cli_refused(done, f"--out {a_file / 'sub'}: {a_file} is a file, not a folder")
    assert "[Errno" not in done.stderr
    from cosim.base.command_line import error_text

    assert error_text(FileExistsError(17, "File exists", "/x")) == "/x: File exists"


def test_8_a_cosim_error_says_why_in_the_fmus_words(tmp_path, ssp):
    done = cosim(ssp, "--start", "controller.a1=20", cwd=tmp_path)
    cli_refused(done, "controller: fmi2", "returned Error at t = 0: a1 = 20 must not exceed b")


# ---------------------------------------------------------------- 9. docs


def test_9_the_docs_say_what_the_code_does():
    root = Path(__file__).parent.parent
    readme = (root / "README.md").read_text()
    for word in ("results_siflc_b.csv", "--start-time", "hypervolume.png", "docs/scenarios.md"):
        assert word in readme, word
    scenarios = (root / "docs" / "scenarios.md").read_text()
    for word in ("z_initial", "[plant]", "16", "seed", "stop_time", "[internal_waves]", "x0[4]", "--set"):
        assert word in scenarios, word
    tuning = (root / "models" / "tuning" / "paper.toml").read_text()
    assert "refuses" not in tuning
    models = (root / "docs" / "models.md").read_text()
    paper = (root / "docs" / "paper.md").read_text()
    # the pitch-rate price of the 1 s lag, as the report computes it (difference (d)), said alike in both
    assert "1.26 against 0.67" not in models and "1.20 rad/s with the lag against 0.641" in models
    assert "1.20 rad/s against 0.641" in paper


def test_9_summaries_hold_no_rounding_artefacts(tmp_path, short):
    out = tmp_path / "o"
    assert vdsiflc("simulate", "--scenario", "tuning", "--no-baseline", "--out", out).returncode == 0
    ts = _metrics(out)["VD-SIFLC"]["blocks"][0]["settling_time"]
    assert ts == round(ts, 2) and len(repr(ts)) <= 8, ts  # a time on the 0.01 s grid, e.g. 37.7


def test_9_hashes_of_identical_exports_are_stable(tmp_path):
    """What the export's README promises: the same inputs give the same bytes (also its marker)."""
    from vdsiflc.commands.export import export

    a, b = tmp_path / "a", tmp_path / "b"
    export(a, "tuning")
    export(b, "tuning")
    digest = lambda d: {k: hashlib.sha256(v).hexdigest() for k, v in tree(d).items()}
    assert digest(a) == digest(b)
