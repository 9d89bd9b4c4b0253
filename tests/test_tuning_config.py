"""The tuning configuration loader (vdsiflc.tuning.config.load_config, what `vdsiflc tune --config
FILE` reads) is strict the way every TOML input is: a number is a TOML integer or float (never a
bool, never a string) and finite, a string a string, a table a table; every problem names the
file and the key, all of a file's problems come at once, and a refused configuration stops the
command (exit 2, no traceback) before anything is built or written. The shipped configurations
load to what their files say, and a checkpoint's copy of one reads back the same."""

from __future__ import annotations

import tempfile
import tomllib
from pathlib import Path

import pytest
from fmu_driver import cli_refused, run_main
from hypothesis import given
from test_loaders_property import SETTINGS, corrupted  # the scenario loader's corruptions, applied here too

from vdsiflc.declarations import CONTROLLER, PLANT
from vdsiflc.fmu.declaration import Variable
from vdsiflc.tuning.config import TUNING, Seas, TuningConfig, load_config

BASE = 'scenario = "tuning"\n[variables]\nk = [0.5, 5.0]\n'
SEAS = BASE + "[seas]\nseeds = [1, 2]\n"
QUANTILE = SEAS + 'combine = "quantile"\n'


@pytest.fixture
def nothing_runs(monkeypatch):
    """A refusal comes before the FMUs are built (so before any worker or FMU runs)."""
    def built(*args, **kwargs):
        raise AssertionError("the FMUs were built for a configuration that should have been refused")

    monkeypatch.setattr("vdsiflc.commands.tuning_folder.build_all", built)


def tune(tmp_path, text: str):
    """`vdsiflc tune --config bad.toml ...` on `text`, as a user runs it; the run folder must not appear."""
    from vdsiflc.cli import main

    path, out = tmp_path / "bad.toml", tmp_path / "run"
    path.write_text(text)
    done = run_main(main, ["tune", "--config", path, "--pop", "4", "--gens", "1", "--workers", "1", "--out", out])
    assert not out.exists(), "a refused configuration created its run folder"
    return done, path


@pytest.mark.parametrize("text,key,why", [
    # the tracebacks and silent acceptances
    (QUANTILE + "quantile = [0.5]\n", "seas.quantile", "[0.5] is not a number in [0, 1]"),
    (QUANTILE + 'quantile = "abc"\n', "seas.quantile", '"abc" is not a number in [0, 1]'),
    (QUANTILE + "quantile = true\n", "seas.quantile", "true is not a number in [0, 1]"),
    (QUANTILE + 'quantile = "0.5"\n', "seas.quantile", '"0.5" is not a number in [0, 1]'),
    (QUANTILE + "quantile = nan\n", "seas.quantile", "nan is not a number in [0, 1]"),
    (QUANTILE + "quantile = 1.5\n", "seas.quantile", "1.5 is not a number in [0, 1]"),
    (SEAS + 'combine = "mean"\nquantile = 0.5\n', "seas.quantile", 'combine = "mean" takes no quantile'),
    (SEAS + 'combine = "worst"\nquantile = 0.5\n', "seas.quantile", 'combine = "worst" takes no quantile'),
    (SEAS + "quantile = 0.5\n", "seas.quantile", 'combine = "mean" (the default) takes no quantile'),
    # what TuningConfig itself refuses, now with the file
    (BASE + "kk = [0.0, 1.0]\n", "variable kk", "the controller FMU has no parameter 'kk'"),
    (BASE + "alpha3 = [0.0, 2.5]\n", "variable alpha3", "range [0.0, 2.5] must be increasing and inside the "
                                                         "parameter's domain [0, 2]"),
    (SEAS.replace("[1, 2]", "[-1]"), "seas.seeds", "-1 is not a seed (an integer in [0, 2147483647])"),
    (SEAS.replace("[1, 2]", "[1, 1]"), "seas.seeds", "a sea is listed twice"),
    # numbers that are strings, booleans or not finite
    ('step = "0.01"\n' + BASE, "step", '"0.01" is not a positive number'),
    ("step = true\n" + BASE, "step", "true is not a positive number"),
    ("step = inf\n" + BASE, "step", "inf is not a positive number"),
    ("step = 0\n" + BASE, "step", "0 is not a positive number"),
    (BASE + '[divergence]\nmax_depth_error = "100"\n', "divergence.max_depth_error", '"100" is not a positive'),
    (BASE + "[divergence]\nmax_depth_error = true\n", "divergence.max_depth_error", "true is not a positive number"),
    (BASE + "[divergence]\nmax_depth_error = -1.0\n", "divergence.max_depth_error", "-1.0 is not a positive number"),
    # decision variables: a range is a list of two finite numbers
    (BASE.replace("[0.5, 5.0]", "[0.5]"), "variable k", "[0.5] is not a range [lower, upper]"),
    (BASE.replace("[0.5, 5.0]", '"0.5, 5.0"'), "variable k", '"0.5, 5.0" is not a range [lower, upper]'),
    (BASE.replace("[0.5, 5.0]", '[0.5, "5.0"]'), "variable k", '[0.5, "5.0"] is not a range [lower, upper]'),
    (BASE.replace("[0.5, 5.0]", "[true, 5.0]"), "variable k", "[true, 5.0] is not a range [lower, upper]"),
    (BASE.replace("[0.5, 5.0]", "[0.5, 5.0, 6.0]"), "variable k", "[0.5, 5.0, 6.0] is not a range"),
    (BASE.replace("[0.5, 5.0]", "0.5"), "variable k", "0.5 is not a range [lower, upper]"),
    (BASE + "mode = [0.0, 1.0]\n", "variable mode", "only Real parameters can be tuned"),
    (BASE.replace("k = [0.5, 5.0]\n", ""), "[variables]", "no decision variable"),
    ('scenario = "tuning"\n', "[variables]", "no decision variable"),
    # the hypervolume's reference point
    (BASE + '[hypervolume]\nreference = ["120", "2e4", "3"]\n', "hypervolume.reference",
     '["120", "2e4", "3"] is not three positive numbers'),
    (BASE + "[hypervolume]\nreference = [120.0, 2.0e4]\n", "hypervolume.reference", "is not three positive numbers"),
    (BASE + "[hypervolume]\nreference = [true, 2.0e4, 3.0]\n", "hypervolume.reference", "is not three positive"),
    # [constraints] and [penalty]
    (BASE + '[constraints]\ntheta_max_deg = "15"\n', "constraint theta_max_deg", '"15" is not an upper bound > 0'),
    (BASE + "[constraints]\ntheta_max_deg = true\n", "constraint theta_max_deg", "true is not an upper bound > 0"),
    (BASE + "[constraints]\ntheta_max_deg = -1.0\n", "constraint theta_max_deg", "-1.0 is not an upper bound > 0"),
    (BASE + "[constraints]\nfoo = 1.0\n", "constraint foo", "not one of settling_time, itae, q_max, theta_max_deg"),
    (BASE + '[penalty]\nitae = "1e7"\n', "penalty itae", '"1e7" is not a positive score'),
    (BASE + "[penalty]\nitae = false\n", "penalty itae", "false is not a positive score"),
    (BASE + "[penalty]\nconstraint = 0.0\n", "penalty constraint", "0.0 is not a positive score"),
    (BASE + "[penalty]\nitea = 1.0\n", "penalty itea", "not one of settling_time, itae, q_max, constraint"),
    # strings
    (BASE.replace('"tuning"', "3"), "scenario", "3 is not a non-empty string"),
    (BASE.replace('"tuning"', '"tunig"'), "scenario", "no scenario 'tunig' (known: "),
    ('name = 3\n' + BASE, "name", "3 is not a non-empty string"),
    ('name = ["robust"]\n' + BASE, "name", '["robust"] is not a non-empty string'),
    ('name = ""\n' + BASE, "name", '"" is not a non-empty string'),
    # seeds are integers, sigma_w numbers: one per seed
    (SEAS.replace("[1, 2]", "[1.0, 2.0]"), "seas.seeds", "1.0 is not a seed (an integer in [0, 2147483647])"),
    (SEAS.replace("[1, 2]", '["1", 2]'), "seas.seeds", '"1" is not a seed'),
    (SEAS.replace("[1, 2]", "[true, 2]"), "seas.seeds", "true is not a seed"),
    (SEAS.replace("[1, 2]", "[1, 2147483648]"), "seas.seeds", "2147483648 is not a seed"),
    (SEAS.replace("[1, 2]", "[1, " + "9" * 400 + "]"), "seas.seeds", "is not a seed"),
    (SEAS.replace("[1, 2]", "7"), "seas.seeds", "7 is not a list: [seas] needs seeds"),
    (BASE + '[seas]\ncombine = "mean"\n', "seas.seeds", "missing: [seas] needs seeds"),
    (SEAS + "sigma_w = [true, 0.5]\n", "seas.sigma_w", "true is not a wave strength (a number in [0, inf])"),
    (SEAS + 'sigma_w = ["0.5", 0.5]\n', "seas.sigma_w", '"0.5" is not a wave strength'),
    (SEAS + "sigma_w = [-0.5, 0.5]\n", "seas.sigma_w", "-0.5 is not a wave strength"),
    (SEAS + "sigma_w = 0.5\n", "seas.sigma_w", "0.5 is not a list of strengths, one per seed"),
    (SEAS + "sigma_w = [0.5]\n", "seas.sigma_w", "1 strengths for 2 seeds"),
    (SEAS.replace("[1, 2]", "[1, 1]") + "sigma_w = [0.5, 0.5]\n", "seas", "a sea (its seed and sigma_w) is listed"),
    (SEAS + 'combine = "median"\n', "seas.combine", '"median" is not one of mean, worst, quantile'),
    (SEAS + "combine = 1\n", "seas.combine", "1 is not one of mean, worst, quantile"),
    # [fixed]: start values as the controller declares them, never twice
    (BASE + "[fixed]\nmode = true\n", "fixed mode", "= true: an Integer is a number"),
    (BASE + "[fixed]\nmode = 1.5\n", "fixed mode", "= 1.5: an Integer takes whole numbers only"),
    (BASE + '[fixed]\nd_range = "20"\n', "fixed d_range", '= "20": a Real is a number'),
    (BASE + "[fixed]\nd_range = " + "9" * 400 + "\n", "fixed d_range", "beyond the range of a double"),
    (BASE + "[fixed]\nk = 2.0\n", "fixed k", "k is a decision variable ([variables]); a fixed value would be ignored"),
    (BASE + "[fixed]\nkk = 2.0\n", "fixed kk", "the controller FMU has no parameter 'kk'"),
])
def test_a_hostile_value_is_refused_with_the_file_and_the_key(tmp_path, nothing_runs, text, key, why):
    done, path = tune(tmp_path, text)
    cli_refused(done, f"{path}: {key}", why)
    assert any(f"{path}: {key}" in line and why in line for line in done.stderr.splitlines()), done.stderr  # one line


@pytest.mark.parametrize("text,words", [
    ("variables = 3\n", ["variables: 3 is not a table [variables]"]),
    ("fixed = [1]\n" + BASE, ["fixed: [1] is not a table [fixed]"]),
    ("constraints = 1.0\n" + BASE, ["constraints: 1.0 is not a table [constraints]"]),
    ("penalty = \"x\"\n" + BASE, ['penalty: "x" is not a table [penalty]']),
    ("seas = [1, 2]\n" + BASE, ["seas: [1, 2] is not a table [seas]"]),
    ("hypervolume = 3\n" + BASE, ["hypervolume: 3 is not a table [hypervolume]"]),
    ("divergence = true\n" + BASE, ["divergence: true is not a table [divergence]"]),
    (BASE + "[seas]\nseeds = [1]\nseed = 2\n", ["[seas]: unknown key 'seed' (known: combine, quantile, seeds"]),
    ("stepp = 0.01\n" + BASE, ["unknown key 'stepp' (known: constraints, divergence, fixed"]),
    ("[variables\n", ["not valid TOML"]),
])
def test_a_table_that_is_no_table_or_an_unknown_key_is_refused(tmp_path, nothing_runs, text, words):
    done, path = tune(tmp_path, text)
    cli_refused(done, str(path), *words)


def test_every_problem_of_a_file_is_reported_at_once(tmp_path, nothing_runs):
    text = ('name = 3\nstep = "0.01"\nstepp = 1\n[variables]\nk = [0.5]\nkk = [0.0, 1.0]\n[penalty]\nitae = true\n'
            '[hypervolume]\nreference = [1.0]\n[seas]\nseeds = [1.5]\ncombine = "mean"\nquantile = 0.5\n')
    done, path = tune(tmp_path, text)
    lines = [f"{path}: unknown key 'stepp'", f"{path}: name: 3", f'{path}: step: "0.01"', f"{path}: variable k: [0.5]",
             f"{path}: variable kk: the controller", f"{path}: penalty itae: true", f"{path}: hypervolume.reference",
             f"{path}: seas.seeds: 1.5", f"{path}: seas.quantile: 0.5 is given"]
    cli_refused(done, f"the tuning configuration cannot be used ({len(lines)} problems)", *lines)
    assert len(done.stderr.strip().splitlines()) == 1 + len(lines), done.stderr


def test_a_missing_configuration_says_which_there_are(tmp_path, nothing_runs):
    from vdsiflc.cli import main

    done = run_main(main, ["tune", "--config", "papr", "--out", tmp_path / "run"])
    cli_refused(done, f"no tuning configuration 'papr' (known: {', '.join(p.stem for p in SHIPPED)})")
    assert not (tmp_path / "run").exists()


def expected(path) -> dict:
    """What the file says, read with tomllib alone, and the documented defaults for what it leaves out."""
    data = tomllib.loads(path.read_text())
    seas = data.get("seas")
    return dict(
        name=data.get("name", path.stem), scenario=data.get("scenario", "tuning"), step=data.get("step", 0.01),
        variables={k: tuple(v) for k, v in data["variables"].items()}, fixed=data.get("fixed", {}),
        constraints=data.get("constraints", {}), penalty=data.get("penalty", {}),
        hv_reference=tuple(data.get("hypervolume", {}).get("reference", (120.0, 2.0e4, 3.0))),
        max_depth_error=data.get("divergence", {}).get("max_depth_error", 100.0),
        seas=None if seas is None else Seas(tuple(seas["seeds"]), None if "sigma_w" not in seas else
                                            tuple(seas["sigma_w"]), seas.get("combine", "mean"),
                                            seas.get("quantile", 0.9)))


SHIPPED = sorted(TUNING.glob("*.toml"))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_configuration_loads_to_what_its_file_says(path):
    config = load_config(path.stem)
    assert config == load_config(path)  # by name and by path
    assert {f: getattr(config, f) for f in TuningConfig.__dataclass_fields__} == expected(path)
    numbers = [config.step, config.max_depth_error, *config.hv_reference, *config.constraints.values(),
               *config.penalty.values(), *(x for bounds in config.variables.values() for x in bounds)]
    assert all(type(x) is float for x in numbers)  # as before: a TOML 5 is read as 5.0
    assert config.seas is None or all(type(s) is int for s in config.seas.seeds)
    assert TuningConfig.from_data(config.to_data(), "checkpoint.json") == config  # what a checkpoint keeps


def test_the_shipped_set_is_what_the_paper_and_the_readme_describe():
    paper = load_config("paper")
    assert paper.names == ["k", "b", "a1", "a2", "alpha3", "T_PWM", "D_PWM"]  # Table 4
    assert paper.variables["alpha3"] == (0.01, 1.99) and paper.variables["D_PWM"] == (30.0, 40.0)
    assert paper.step == 0.01 and paper.seas is None and paper.fixed == {} and paper.constraints == {}
    assert load_config("paper_L20").fixed == {"d_range": 20.0}
    assert load_config("robust").seas == Seas((2022, 1, 2, 3, 4, 5, 6, 7))


def test_valid_variations_load_as_written(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text('scenario = "tuning"\nstep = 1\n[variables]\nk = [1, 5]\n[constraints]\ntheta_max_deg = 15\n'
                    '[seas]\nseeds = [3, 3]\nsigma_w = [0, 1.5]\ncombine = "quantile"\nquantile = 0\n')
    config = load_config(path)
    assert config.name == "ok" and config.step == 1.0 and config.variables == {"k": (1.0, 5.0)}
    assert config.constraints == {"theta_max_deg": 15.0}
    assert config.seas == Seas((3, 3), (0.0, 1.5), "quantile", 0.0)  # one seed, two strengths: two seas
    assert type(config.seas.sigma_w[0]) is float and type(config.seas.quantile) is float
    path.write_text(QUANTILE)
    assert load_config(path).seas.quantile == 0.9  # combine = "quantile" alone: the default quantile


@SETTINGS
@given(text=corrupted((TUNING / "robust.toml").read_text() + "[constraints]\ntheta_max_deg = 15.0\n[fixed]\n"
                         "d_range = 20.0\n"))
def test_a_corrupted_configuration_is_refused_naming_its_file_or_read_as_written(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "c.toml"
        path.write_text(text)
        try:
            config = load_config(path)
        except ValueError as exc:  # nothing else: no TypeError, no OverflowError
            lines = str(exc).splitlines()
            assert all(str(path) in line for line in (lines[1:] if len(lines) > 1 else lines)), str(exc)
            return
        assert {f: getattr(config, f) for f in TuningConfig.__dataclass_fields__} == expected(path)


@pytest.mark.parametrize("change,words", [
    ({"step": "0.01"}, 'step: "0.01" is not a positive number'),
    ({"step": True}, "step: true is not a positive number"),
    ({"name": None}, "name: None is not a non-empty string"),
    ({"penalty": {"itae": -1.0}}, "penalty itae: -1.0 is not a positive score"),
    ({"hv_reference": [1.0, 2.0]}, "hypervolume.reference"),
    ({"variables": [["k", 0.5]]}, "a variable or constraint is not a list of a name and numbers"),
    ({"seas": {"seeds": [1.5], "sigma_w": None, "combine": "mean", "quantile": 0.9}}, "seas.seeds: 1.5 is not a seed"),
    ({"seas": {"seeds": [1], "sigma_w": None, "combine": "mean", "quantile": "0.9"}}, 'seas.quantile: "0.9"'),
    ({"extra": 1}, "keys"),
])
def test_a_damaged_checkpoint_configuration_is_refused_naming_where(change, words):
    data = {**load_config("robust").to_data(), **change}
    with pytest.raises(ValueError) as info:
        TuningConfig.from_data(data, "run/checkpoint.json")
    assert str(info.value).startswith("run/checkpoint.json: not a tuning configuration") and words in str(info.value)


def test_a_configuration_built_in_code_is_held_to_the_same_rules():
    with pytest.raises(ValueError, match=r"tuning configuration robust:\n  seas.quantile: 2.0 is not a number"):
        TuningConfig(**{**vars(load_config("robust")), "seas": Seas((1,), combine="quantile", quantile=2.0)})


def test_a_domain_shows_its_bounds_as_written():
    assert PLANT.variable("seed").domain_text() == "[0, 2147483647]"  # not [0, 2.14748e+09]
    assert PLANT.variable("sigma_w").domain_text() == "[0, inf]"
    assert CONTROLLER.variable("alpha3").domain_text() == "[0, 2]"
    v = Variable("x", "Real", "parameter", "tunable", "", start=1.0, min=0.005, max=1e60)
    assert v.domain_text() == "[0.005, 1e+60]"
    assert Variable("y", "Real", "parameter", "tunable", "", start=0.0, min=-1.5).domain_text() == "[-1.5, inf]"
    assert Variable("z", "Real", "parameter", "tunable", "", start=0.0).domain_text() == "[-inf, inf]"
    exact = Variable("w", "Real", "parameter", "tunable", "", start=0.5, min=0.1234567, max=1e6)
    assert exact.domain_text() == "[0.1234567, 1000000]"  # :g showed [0.123457, 1e+06]
