"""Bad input never gives a wrong answer: every entry point checks names, types and ranges
against the FMUs' declarations and says where the fault is (exit 2, no traceback); interrupts
stop the workers and keep the checkpoint; results files are whole or absent."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from fmu_driver import cli_refused
from process_tools import descendants, mentioning, running

from cosim.ssp import write_ssv

VDSIFLC = [sys.executable, "-m", "vdsiflc.cli"]


def cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """vdsiflc's main in this process (tests/fmu_driver.run_main); the interrupt and --debug
    tests start real processes."""
    from fmu_driver import run_main

    from vdsiflc.cli import main

    return run_main(main, args, cwd)


SHORT = """stop_time = 10.0
seed = 3
[reference]
times = [0.0]
depths = [20.0]
"""


@pytest.mark.parametrize("args,words", [
    (["--set", "mode=1.5"], ["--set mode = 1.5: an Integer takes whole numbers only"]),
    (["--set", "plant.waves=0.5"], ["--set plant.waves = 0.5: a Boolean is true or false"]),
    (["--set", "k=abc"], ["--set k = abc: 'abc' is not a number"]),
    (["--set", "alpha3=2.5"], ["--set alpha3 = 2.5: outside the declared range [0, 2]"]),
    (["--set", "kk=1"], ["--set kk=1: controller has no variable 'kk' (did you mean k?)"]),
    (["--set", "plant.u=1"], ["--set plant.u=1: plant.u is an input of the plant FMU, not a parameter"]),
    (["--step", "0"], ["argument --step: 0 must be a positive number"]),
    (["--step", "nan"], ["argument --step: 'nan' is not a number"]),
    (["--step", "0.003"], ["--step 0.003: the run from 0 s to 10 s is not a whole number of steps of 0.003 s"]),
])
def test_simulate_options_are_checked_before_anything_runs(tmp_path, args, words):
    (tmp_path / "short.toml").write_text(SHORT)
    out = tmp_path / "out"
    cli_refused(cli("simulate", "--scenario", tmp_path / "short.toml", "--no-baseline", "--out", out, *args), *words)
    assert not out.exists()  # a refused or failed run leaves no folder behind


def test_a_parameter_file_is_held_to_the_declared_types(tmp_path):
    half = write_ssv(tmp_path / "half.ssv", {"mode": 0.5})  # a Real for the Integer mode
    cli_refused(cli("simulate", "--scenario", "tuning", "--params", half, "--out", tmp_path / "o"),
            f"{half}: parameter mode = 0.5: an Integer takes whole numbers only")
    whole = write_ssv(tmp_path / "whole.ssv", {"mode": 1.0})  # 1.0 is the Integer 1
    from vdsiflc.depth_loop import parameter_values

    assert parameter_values([whole]) == {"mode": 1} and isinstance(parameter_values([whole])["mode"], int)


@pytest.mark.parametrize("text,words", [
    (SHORT.replace("stop_time", "stop_tme"), ["unknown key 'stop_tme'", "known: description"]),
    (SHORT + "[internal_wave]\nwindows = [[2.0, 4.0]]\n", ["unknown key 'internal_wave'"]),
    (SHORT.replace("depths", "depth"), ["[reference]: unknown key 'depth' (known: depths, times)"]),
    (SHORT + "[plant]\nwaves = 0.5\n", ["[plant] waves = 0.5: a Boolean is true or false"]),
    (SHORT + "[plant]\nwavez = true\n", ["[plant] 'wavez' is not a plant parameter"]),
    (SHORT.replace("seed = 3", "seed = 3.5"), ["seed = 3.5: an Integer takes whole numbers only"]),
    (SHORT.replace("stop_time = 10.0", "stop_time = \"ten\""), ["stop_time = 'ten': not a finite number"]),
    (SHORT + "[internal_waves]\nwindows = [[2.0, 4.0], [3.0, 5.0]]\n", ["must not overlap"]),
    ("stop_time = 10.0\n[reference\n", ["not valid TOML", "line 2"]),
])
def test_scenario_files_are_read_strictly(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    cli_refused(cli("simulate", "--scenario", path, "--out", tmp_path / "o"), str(path), *words)


@pytest.mark.parametrize("text,words", [
    ("[variables\nk = [0.5, 5.0]\n", ["not valid TOML"]),
    ("[variables]\nk = [0.5, 5.0]\n[fixd]\nmode = 1\n", ["unknown key 'fixd' (known: constraints"]),
    ("[variables]\nk = [0.5, 5.0]\n[hypervolume]\nref = [1.0, 1.0, 1.0]\n", ["[hypervolume]: unknown key 'ref'"]),
    ("[variables]\nk = [0.5, 5.0]\n[fixed]\nmode = 1.5\n", ["fixed mode = 1.5: an Integer takes whole numbers"]),
    ("[variables]\nk = [0.5, 5.0]\n[penalty]\nitea = 1.0\n", ["penalty itea: not one of"]),
])
def test_tuning_files_are_read_strictly(tmp_path, text, words):
    path = tmp_path / "broken.toml"
    path.write_text(text)
    out = tmp_path / "t"
    done = cli("tune", "--config", path, "--pop", "4", "--gens", "1", "--out", out)
    cli_refused(done, *words)
    assert not out.exists()


def test_pick_says_what_is_wrong(tmp_path):
    cli_refused(cli("pick", tmp_path, "--index", "1"), "holds no pareto.csv")
    cli_refused(cli("pick", tmp_path, "--weights", "ts=-1"), "a weight is a finite number >= 0")
    cli_refused(cli("pick", tmp_path, "--weights", "ts=abc"), "'abc' is not a number")


def test_metrics_json_is_strict_and_records_where_it_came_from(tmp_path):
    (tmp_path / "short.toml").write_text(SHORT)  # 10 s: the 20 m step cannot settle
    done = cli("simulate", "--scenario", tmp_path / "short.toml", "--no-baseline", "--set", "k=2", "--out",
               tmp_path / "out")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "out" / "metrics.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    m = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    block = m["VD-SIFLC"]["blocks"][0]
    assert block["settling_time"] is None and block["settled"] is False
    assert m["scenario"]["stop_time"] == 10.0 and m["scenario"]["seed"] == 3
    assert m["parameters"]["given"] == {"k": 2.0}
    assert "SIFLC-B" not in done.stdout  # --no-baseline: no word of the baseline


@pytest.mark.slow  # three tuning runs
def test_a_run_folder_is_not_replaced_without_force(tmp_path):
    out = tmp_path / "run"
    args = ["tune", "--pop", "4", "--gens", "1", "--workers", "1", "--out", out]
    assert cli(*args).returncode == 0
    before = (out / "pareto.csv").read_bytes()
    cli_refused(cli(*args), f"--out {out} holds a tuning run already", f"--resume {out}", "--force")
    assert (out / "pareto.csv").read_bytes() == before
    assert cli(*args, "--force").returncode == 0
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    cli_refused(cli("tune", "--pop", "4", "--gens", "1", "--out", tmp_path / "mine", "--force"),
                "holds files that vdsiflc tune did not write: notes.txt")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "mine"


@pytest.mark.slow  # a tuning run per case, signalled mid-run
@pytest.mark.parametrize("sig,backend", [(signal.SIGINT, ["--workers", "2"]), (signal.SIGTERM, ["--workers", "2"]),
                                         (signal.SIGINT, ["--dask", "local"])])
def test_an_interrupted_tuning_run_stops_its_workers_and_says_how_to_go_on(tmp_path, sig, backend):
    out = tmp_path / f"run-{sig.name}"
    # a shell's background job inherits SIGINT ignored, and a Python started so keeps ignoring it:
    # the run under test gets the default disposition whatever launched pytest
    p = subprocess.Popen([*VDSIFLC, "tune", "--pop", "12", "--gens", "400", *backend, "--out", str(out)],
                         stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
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
    deadline = time.monotonic() + 5
    while (running(workers) or mentioning(str(out))) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not running(workers) and mentioning(str(out)) == []  # no worker left behind
    from vdsiflc.tuning.nsga2 import load_checkpoint

    state = load_checkpoint(out)  # intact, and where the message says
    assert f"holds {len(state.history)} of 400 generations" in rest and len(state.history) >= 3


def test_the_python_api_checks_what_it_is_given():
    from cosim.system import SystemDescriptionError
    from vdsiflc import DepthLoop, load_scenario

    sc = load_scenario("tuning")
    with DepthLoop() as loop:
        for params, words in (({"mode": 1.5}, "an Integer takes whole numbers only"),
                              ({"plant.waves": 0.5}, "a Boolean is true or false"),
                              ({"nope": 1.0}, "controller has no variable 'nope'")):
            with pytest.raises(SystemDescriptionError, match=words):
                loop.run(sc, params)
        assert len(loop.run(sc, {"mode": 1})) == 12001  # and the loop still runs
