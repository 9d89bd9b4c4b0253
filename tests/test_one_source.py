"""One source of truth: Pareto solution 1 lives in models/paper/tables.toml (the paper's Table 5),
the controller FMU's defaults are it, and SIFLC-B is one rule (simulate.baseline_of)."""

from __future__ import annotations

import tomllib

import numpy as np
from fmpy import read_model_description

from vdsiflc.baselines import baseline_of
from vdsiflc.depth_loop import DepthLoop, default_parameters, parameter_values
from vdsiflc.paths import MODELS
from vdsiflc.scenario import load_scenario

TUNED = ("k", "b", "a1", "a2", "alpha3", "T_PWM", "D_PWM")


def test_the_built_fmus_defaults_are_table5_solution_1(fmus):
    t5 = tomllib.loads((MODELS / "paper" / "tables.toml").read_text())["table5"]  # read here, independently
    row = dict(zip(t5["columns"], t5["rows"][0], strict=True))
    start = {v.name: v.start for v in read_model_description(str(fmus["vdsiflc_controller"])).modelVariables}
    for name in TUNED:
        assert float(start[name]) == row[name], name
    assert float(start["K_s"]) == row["b"]  # SIFLC-B's gain is solution 1's b
    assert default_parameters() == {name: row[name] for name in TUNED}
    assert not list(MODELS.glob("parameters/*.ssv"))  # no second copy to drift


def test_siflc_b_follows_the_b_that_runs():
    for sets in (["controller.b=12"], ["b=12"]):
        params = parameter_values([], sets)
        assert params == {"b": 12.0}
        assert baseline_of(params)["K_s"] == 12.0 and baseline_of(params)["mode"] == 1
    assert baseline_of({})["K_s"] == 10.1324  # the FMU's b
    assert baseline_of({})["alpha_siflc"] == 1.0 and baseline_of({"alpha_siflc": 0.7})["alpha_siflc"] == 0.7


def test_a_run_without_parameters_is_a_run_of_solution_1():
    sc = load_scenario("tuning")
    with DepthLoop() as loop:
        bare, explicit = loop.run(sc), loop.run(sc, default_parameters())
        other = loop.run(sc, {"b": 12.0})
    for name in bare.dtype.names:
        np.testing.assert_array_equal(bare[name], explicit[name], err_msg=name)
    assert not np.array_equal(bare["plant.z"], other["plant.z"])


def test_the_master_and_the_fmus_take_two_times_as_one_by_the_same_tolerance():
    """cosim's timeline and the FMUs' C code (fmu_src/fmi/model_constants.h, the one C definition)."""
    import re

    from cosim.timeline import TIME_TOLERANCE
    from vdsiflc.paths import FMU_SRC

    header = (FMU_SRC / "fmi" / "model_constants.h").read_text()
    assert float(re.search(r"#define MODEL_TIME_TOLERANCE (\S+)", header)[1]) == TIME_TOLERANCE
    c_text = "\n".join(p.read_text() for p in FMU_SRC.rglob("*.[ch]") if p.name != "model_constants.h")
    code = re.sub(r"/\*.*?\*/", "", c_text, flags=re.S)
    assert "1e-9" not in code and "3.14159" not in code  # each spelled once, in model_constants.h
