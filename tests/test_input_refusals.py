"""Bad input never gives a wrong answer: every option, parameter file, scenario file, tuning
file, `pick` argument and Python API call is checked against the FMUs' declarations and the
rules between parameters before anything runs, and a refusal names the option, file, key or
parameter and the rule in the user's words (exit 2, no traceback, no folder left behind)."""

from __future__ import annotations

import pytest
from cli_runs import SHORT, cosim, vdsiflc
from fmu_driver import cli_refused

from cosim.ssp import write_ssv

# ---------------------------------------------------------------- options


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
    # number text is what TOML and JSON write, and a name comes once
    (["--set", "k=1_5"], ["--set k = 1_5", "is not a number"]),
    (["--set", "k=１.５"], ["--set k = １.５", "is not a number"]),
    (["--set", "k=2", "k=3"], ["--set k is given twice (k=2, k=3)"]),
    (["--set", "k=2", "controller.k=3"], ["--set k is given twice"]),
])
def test_simulate_options_are_checked_before_anything_runs(tmp_path, short_scenario, args, words):
    out = tmp_path / "out"
    cli_refused(vdsiflc("simulate", "--scenario", short_scenario, "--no-baseline", "--out", out, *args), *words)
    assert not out.exists()  # a refused or failed run leaves no folder behind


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
def test_messages_name_what_is_wrong_and_the_rule_not_the_fmi_call(tmp_path, short_scenario, args, words):
    out = tmp_path / "o"
    done = vdsiflc("simulate", "--scenario", short_scenario, "--out", out, *args, cwd=tmp_path)
    cli_refused(done, *words)
    assert "fmi2" not in done.stderr and "the system file" not in done.stderr
    assert not out.exists()


def test_tune_options_are_named_and_a_refused_tune_leaves_no_folder(tmp_path):
    out = tmp_path / "F"
    cli_refused(vdsiflc("tune", "--seed", "-1", "--out", out), "--seed -1: a seed is a whole number from 0 to")
    cli_refused(vdsiflc("tune", "--workers", "0", "--pop", "4", "--gens", "1", "--out", out),
                "--workers 0: at least one worker is needed")
    cli_refused(vdsiflc("tune", "--pop", "3", "--out", out), "--pop 3")
    cli_refused(vdsiflc("tune", "--pop", "1_0", "--out", out), "argument --pop", "'1_0' is not a number")
    assert not out.exists()


def test_pick_says_what_is_wrong(tmp_path):
    cli_refused(vdsiflc("pick", tmp_path, "--index", "1"), "holds no pareto.csv")
    cli_refused(vdsiflc("pick", tmp_path, "--weights", "ts=-1"), "a weight is a finite number >= 0")
    cli_refused(vdsiflc("pick", tmp_path, "--weights", "ts=abc"), "'abc' is not a number")


# ---------------------------------------------------------------- files


def test_a_parameter_file_is_held_to_the_declared_types(tmp_path):
    half = write_ssv(tmp_path / "half.ssv", {"mode": 0.5})  # a Real for the Integer mode
    cli_refused(vdsiflc("simulate", "--scenario", "tuning", "--params", half, "--out", tmp_path / "o"),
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
    (SHORT.replace("times = [0.0]", "times = [-5.0]"), ["times[0] = -5", "at least 0"]),
    (SHORT + "[plant]\nz = 3.0\n", ["[plant] 'z' is a plant output, not a parameter", "the start depth is z_initial"]),
    (SHORT + "[internal_waves]\nwindows = [[60.0, 30.0]]\n",
     ["internal-wave window [60, 30]: its end must be after its start"]),
])
def test_scenario_files_are_read_strictly(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    cli_refused(vdsiflc("simulate", "--scenario", path, "--out", tmp_path / "o"), str(path), *words)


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
    done = vdsiflc("tune", "--config", path, "--pop", "4", "--gens", "1", "--out", out)
    cli_refused(done, *words)
    assert not out.exists()


@pytest.mark.parametrize("text,words", [("", ["empty"]), ('"time","plant.u"\n', ["a header and no rows"])])
def test_an_empty_input_file_is_named(tmp_path, loop_ssp, text, words):
    f = tmp_path / "F.csv"
    f.write_text(text)
    cli_refused(cosim(loop_ssp, "--input-file", f, cwd=tmp_path), f"--input-file {f}", *words)


# ---------------------------------------------------------------- errors met while running


def test_system_errors_are_in_words_not_errno(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    done = vdsiflc("simulate", "--out", a_file)
    cli_refused(done, f"--out {a_file}: this is a file, not a folder")
    done = vdsiflc("simulate", "--scenario", "tuning", "--no-baseline", "--out", a_file / "sub")
    cli_refused(done, f"--out {a_file / 'sub'}: {a_file} is a file, not a folder")
    assert "[Errno" not in done.stderr
    from cosim.base.command_line import error_text

    assert error_text(FileExistsError(17, "File exists", "/x")) == "/x: File exists"


def test_a_cosim_error_says_why_in_the_fmus_words(tmp_path, loop_ssp):
    done = cosim(loop_ssp, "--start", "controller.a1=20", cwd=tmp_path)
    cli_refused(done, "controller: fmi2", "returned Error at t = 0: a1 = 20 must not exceed b")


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
