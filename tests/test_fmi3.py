"""The FMI 3.0 FMUs: valid, the same interface as FMI 2.0's in FMI 3.0's forms, and the same
numbers bit for bit, alone (driven by fmpy's own simulate_fmu) and in the closed loop (cosim,
FMI 2.0, FMI 3.0 and mixed, Gauss-Seidel and Jacobi, H = h and H = 5 h)."""

from __future__ import annotations

from dataclasses import replace

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

from vdsiflc.declarations import ALL
from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.declarations.plant import A_DSRV, B_DSRV, PLANT
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.fmu.builder import fmu_platforms, win64_compiler
from vdsiflc.product_fmus import build_all, fmu_path
from vdsiflc.scenario import load_scenario

MODELS = ("vdsiflc_controller", "vdsiflc_plant", "vdsiflc_mission")


@pytest.fixture(scope="module")
def fmus3():
    return build_all(fmi_version=3)


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validates_the_fmi3_fmu_and_simulates_it_with_its_defaults(fmus, fmus3, model):
    fmu = fmus3[model]
    assert fmu == fmu_path(model, fmi_version=3) and fmu.parent.name == "fmi3"
    assert validate_fmu(str(fmu)) == []
    platforms = fmu_platforms(fmu)
    assert fmpy.platform_tuple in platforms
    if win64_compiler():
        assert "x86_64-windows" in platforms
    result = fmpy.simulate_fmu(str(fmu))  # its DefaultExperiment; fmpy picks its output interval
    assert result["time"][-1] == ALL[model].default_stop and np.all(np.isfinite(result[result.dtype.names[1]]))
    reference = fmpy.simulate_fmu(str(fmus[model]))
    for name in reference.dtype.names:
        np.testing.assert_array_equal(result[name], reference[name], err_msg=name)


def test_the_fmi3_description_maps_the_declaration(fmus3):
    md = read_model_description(str(fmus3["vdsiflc_plant"]))
    assert md.fmiVersion == "3.0" and md.guid == PLANT.instantiation_token != PLANT.guid
    v = {x.name: x for x in md.modelVariables}
    assert v["time"].causality == "independent" and v["time"].valueReference == len(PLANT.variables)
    # scalars, with the FMI 2.0 names and value references (OMSimulator reads no FMI 3.0 arrays)
    assert not any(x.dimensions for x in md.modelVariables)
    assert {x.name: x.valueReference for x in md.modelVariables if x.name != "time"} == \
        {x.name: i for i, x in enumerate(PLANT.variables)}
    assert [float(v[f"A[{i},{j}]"].start) for i in range(1, 5) for j in range(1, 5)] == \
        [a for row in A_DSRV for a in row]
    assert [float(v[f"B[{i}]"].start) for i in range(1, 5)] == list(B_DSRV)
    assert (v["seed"].type, v["waves"].type, v["u"].type) == ("Int32", "Boolean", "Float64")
    assert (v["theta"].unit, v["theta"].displayUnit) == ("rad", "deg")
    assert [o.variable.name for o in md.outputs] == [x.name for x in PLANT.variables if x.causality == "output"]
    assert all(o.dependencies == [] for o in md.outputs)
    md2 = read_model_description(str(build_all()["vdsiflc_plant"]))
    assert md.defaultExperiment.stopTime == md2.defaultExperiment.stopTime
    assert [c.name for c in md.logCategories] == [c.name for c in md2.logCategories]
    controller = read_model_description(str(fmus3["vdsiflc_controller"]))
    scalars = {x.name: x.valueReference for x in controller.modelVariables if x.name != "time"}
    assert scalars == {x.name: i for i, x in enumerate(CONTROLLER.variables)}  # same value references


def test_a_declaration_that_asks_for_arrays_gets_fmi3_array_variables(tmp_path):
    """The build chain's FMI 3.0 arrays (ModelDeclaration.arrays), for a model that wants them:
    one variable with Dimension elements, row-major starts, the value reference of its first element."""
    from vdsiflc.fmu.description3 import model_description_xml

    decl = replace(PLANT, arrays=(("A", "state matrix"), ("B", "input matrix")))
    (tmp_path / "modelDescription.xml").write_bytes(model_description_xml(decl))
    v = {x.name: x for x in read_model_description(str(tmp_path / "modelDescription.xml")).modelVariables}
    assert [int(d.start) for d in v["A"].dimensions] == [4, 4]
    assert [float(x) for x in v["A"].start.split()] == [a for row in A_DSRV for a in row]  # row-major
    assert [float(x) for x in v["B"].start.split()] == list(B_DSRV)
    assert v["A"].valueReference == PLANT.value_reference("A[1,1]")
    assert "A[1,2]" not in v and "x0[4]" in v  # x0's elements have different units: scalars


def test_the_shipped_sources_rebuild_with_fmpy_from_the_build_description(fmus3, tmp_path):
    """sources/buildDescription.xml is what fmpy (and any FMI 3.0 importer) builds from."""
    from fmpy.build import build_platform_binary

    shipped, rebuilt = tmp_path / "shipped", tmp_path / "rebuilt"
    extract(str(fmus3["vdsiflc_plant"]), str(shipped))
    extract(str(fmus3["vdsiflc_plant"]), str(rebuilt))
    binary = rebuilt / "binaries" / fmpy.platform_tuple / "vdsiflc_plant.so"
    binary.unlink()
    (tmp_path / "cmake").mkdir()
    build_platform_binary(str(rebuilt), build_dir=str(tmp_path / "cmake"))
    assert binary.is_file()
    runs = [fmpy.simulate_fmu(str(d), stop_time=20.0, output_interval=0.01, start_values={"u_max": 0.3})
            for d in (shipped, rebuilt)]
    for name in ("z", "q", "d"):
        np.testing.assert_allclose(runs[1][name], runs[0][name], rtol=1e-12, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("arrays, words", [
    ((("A", "state matrix"), ("x0", "initial state")), "differ in type, causality, variability, unit or range"),
    ((("C", "no such array"),), "has no elements"),
])
def test_declared_arrays_must_be_uniform_blocks(arrays, words):
    with pytest.raises(ValueError, match=words):
        replace(PLANT, arrays=arrays)


def _signals(result, names):
    sig = np.zeros(len(result), dtype=[("time", "f8")] + [(n, "f8") for n in names.values()])
    sig["time"] = result["time"]
    for source, target in names.items():
        sig[target] = result[source]
    return sig


@pytest.fixture(scope="module")
def loop_signals():
    """The inputs each FMU sees in the closed loop, per scenario, to drive it alone."""
    out = {}
    for name in ("tuning", "paper_mission"):
        sc = load_scenario(name)
        with DepthLoop(record=["mission.z_ref", "mission.strong", "plant.z", "controller.u"]) as loop:
            out[name] = (sc, loop.run(sc))
    return out


@pytest.mark.parametrize("model,scenario", [
    pytest.param(m, s, marks=[pytest.mark.slow] if s == "paper_mission" else [])  # fmpy over 144,000 steps
    for m in MODELS for s in ("tuning", "paper_mission")
    if not (m == "vdsiflc_mission" and s == "tuning")])  # the mission's first change is at 200 s
def test_alone_in_fmpy_fmi3_and_fmi2_give_the_same_bits(fmus, fmus3, loop_signals, scenario, model):
    sc, loop = loop_signals[scenario]
    if model == "vdsiflc_controller":
        signals = _signals(loop, {"mission.z_ref": "z_ref", "plant.z": "z"})
        outputs = ["u", "e", "alpha", "scale", "y_flc"]
        start = {"z_initial": sc.z_initial}
        intervals = (0.01, 0.05)  # H = h, and H = 5 h: five samples per step
    elif model == "vdsiflc_plant":
        signals = _signals(loop, {"controller.u": "u", "mission.strong": "strong"})
        outputs = ["z", "w", "q", "theta", "d"]
        start = {"seed": sc.seed}
        intervals = (0.01,)
    else:  # the mission source has no inputs; its defaults are the paper mission
        signals, outputs, start, intervals = None, ["z_ref", "strong"], {}, (0.01, 0.3)
    for interval in intervals:
        runs = [fmpy.simulate_fmu(str(f[model]), stop_time=sc.stop_time, output_interval=interval, input=signals,
                                  output=outputs, start_values=start) for f in (fmus, fmus3)]
        assert len(runs[0]) == round(sc.stop_time / interval) + 1
        for name in outputs:
            np.testing.assert_array_equal(runs[1][name], runs[0][name], err_msg=f"{name} at H = {interval}")
        assert np.ptp(runs[0][outputs[0]]) > 0  # a run that does something


@pytest.mark.parametrize("scenario", ["tuning", "paper_mission"])
@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
def test_closed_loop_fmi3_fmi2_and_mixed_give_the_same_bits(scenario, method):
    sc = load_scenario(scenario)
    runs = {}
    for label, version in (("2", 2), ("3", 3), ("3+2", {"controller": 3, "plant": 2}),
                           ("2+3", {"controller": 2, "plant": 3})):
        with DepthLoop(fmi_version=version, method=method) as loop:
            runs[label] = loop.run(sc)
    for label, run in runs.items():
        for name in run.dtype.names:
            np.testing.assert_array_equal(run[name], runs["2"][name], err_msg=f"{label} {name}")
    # a loop that does its job: the last reference is reached
    assert abs(runs["2"]["plant.z"][-1] - runs["2"]["mission.z_ref"][-1]) < 0.5


def test_closed_loop_with_a_master_step_of_five_samples_is_the_same_in_both_versions():
    sc = load_scenario("tuning")
    runs = []
    for version in (2, 3):
        with DepthLoop(step=0.05, fmi_version=version) as loop:
            runs.append(loop.run(sc))
    for name in runs[0].dtype.names:
        np.testing.assert_array_equal(runs[1][name], runs[0][name], err_msg=name)


def test_array_elements_are_set_by_their_fmi2_names_in_both_versions():
    """plant.A[2,3] and plant.B[2] in a start-value set mean the same in an FMI 3.0 system."""
    sc = load_scenario("tuning")
    values = {"plant.A[2,3]": -40.0, "plant.B[2]": -3.5}
    runs = []
    for version in (2, 3):
        with DepthLoop(fmi_version=version) as loop:
            runs.append(loop.run(sc, parameters=values))
            base = loop.run(sc)
    np.testing.assert_array_equal(runs[1]["plant.q"], runs[0]["plant.q"])
    assert not np.array_equal(runs[1]["plant.q"], base["plant.q"])  # the values took effect


def test_depth_loop_refuses_an_unknown_component_in_the_version_map():
    with pytest.raises(ValueError, match="fmi_version names"):
        DepthLoop(fmi_version={"pilot": 3})


def test_an_fmi3_component_error_is_reported_as_for_fmi2():
    """The same CosimError: component, the FMU's function name, time and the FMU's own log."""
    from cosim.errors import CosimError
    from vdsiflc.depth_loop import scenario_start_values

    sc = load_scenario("tuning")
    errors = {}
    for version in (2, 3):
        with DepthLoop(fmi_version=version) as loop, pytest.raises(CosimError) as info:
            # a1 > b, given to the master directly (DepthLoop.run would refuse it before the run, as the
            # declared rule says): refused by the FMU at the first output read
            loop.sim.run(sc.stop_time, start_values={**scenario_start_values(sc), "controller.a1": 20.0})
        errors[version] = info.value
    for version, error in errors.items():
        assert error.component == "controller" and error.time == 0.0
        assert error.function == {2: "fmi2GetReal", 3: "fmi3GetFloat64"}[version]
        assert any("a1" in line and "logStatusError" in line for line in error.log), error.log
    normalised = {v: [line.replace(f"fmi{v}", "fmiN").replace("GetReal", "Get").replace("GetFloat64", "Get")
                      for line in e.log] for v, e in errors.items()}
    assert normalised[2] == normalised[3]
