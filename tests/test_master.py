"""The co-simulation master against an independent loop over fmpy's FMU2Slave, its timing
semantics, SSP files, and every error path."""

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmu_driver import run_controller

from cosim.algorithm import derive_order
from cosim.errors import CosimError, Errc
from cosim.simulation import Simulation, simulate
from cosim.ssp import read_ssd, read_ssv, write_ssv
from cosim.system import System, SystemDescriptionError
from cosim.timeline import Timeline
from vdsiflc.depth_loop import SSD

REF = Timeline.of([(0.0, 20.0), (30.0, 35.0)])
GATE = Timeline.of([(0.0, 0.0), (40.0, 1.0), (50.0, 0.0)])
RECORD = ["plant.z", "plant.q", "plant.theta", "plant.u_applied", "controller.u", "controller.e"]


def depth_loop(fmus, **controller):
    s = System("loop")
    s.add_component("controller", fmus["vdsiflc_controller"], **{"h": 0.01, **controller})
    s.add_component("plant", fmus["vdsiflc_plant"], seed=4)
    s.connect("controller.u", "plant.u")
    s.connect("plant.z", "controller.z")
    s.add_input("z_ref", "controller.z_ref")
    s.add_input("strong", "plant.strong")
    return s


def direct_loop(fmus, tmp_path, n, h, jacobi):
    """The same system stepped by hand with fmpy's high-level FMU2Slave methods."""
    slaves = {}
    for name, ident in (("controller", "vdsiflc_controller"), ("plant", "vdsiflc_plant")):
        d = extract(str(fmus[ident]), str(tmp_path / name))
        md = read_model_description(d)
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=ident, instanceName=name)
        f.instantiate()
        slaves[name] = (f, {v.name: v.valueReference for v in md.modelVariables})
    (c, cv), (p, pv) = slaves["controller"], slaves["plant"]
    c.setupExperiment(startTime=0.0, stopTime=n * h)
    p.setupExperiment(startTime=0.0, stopTime=n * h)
    c.setReal([cv["h"]], [h])
    p.setInteger([pv["seed"]], [4])
    c.enterInitializationMode()
    p.enterInitializationMode()
    times = h * np.arange(n + 1)
    zref, gate = REF.sample(times), GATE.sample(times)
    c.setReal([cv["z_ref"], cv["z"]], [zref[0], p.getReal([pv["z"]])[0]])
    p.setReal([pv["u"], pv["strong"]], [c.getReal([cv["u"]])[0], gate[0]])
    c.exitInitializationMode()
    p.exitInitializationMode()
    out = np.empty((n + 1, 3))
    out[0] = [p.getReal([pv["z"]])[0], p.getReal([pv["q"]])[0], c.getReal([cv["u"]])[0]]
    for i in range(n):
        t = times[i]
        z_now, u_now = p.getReal([pv["z"]])[0], c.getReal([cv["u"]])[0]
        c.setReal([cv["z_ref"], cv["z"]], [zref[i], z_now])
        c.doStep(t, h)
        p.setReal([pv["u"], pv["strong"]], [u_now if jacobi else c.getReal([cv["u"]])[0], gate[i]])
        p.doStep(t, h)
        out[i + 1] = [p.getReal([pv["z"]])[0], p.getReal([pv["q"]])[0], c.getReal([cv["u"]])[0]]
    for f, _ in slaves.values():
        f.terminate()
        f.freeInstance()
    return out


@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
def test_matches_an_independent_fmpy_loop(fmus, tmp_path, method):
    n, h = 6000, 0.01
    r = simulate(depth_loop(fmus), n * h, h, method=method, inputs={"z_ref": REF, "strong": GATE},
                 record=["plant.z", "plant.q", "controller.u"])
    ref = direct_loop(fmus, tmp_path, n, h, jacobi=method == "jacobi")
    for k, name in enumerate(["plant.z", "plant.q", "controller.u"]):
        np.testing.assert_allclose(r[name], ref[:, k], rtol=1e-12, atol=1e-12, err_msg=name)
    assert r["plant.z"][-1] == pytest.approx(35.0, abs=1.0)  # it did dive to the new reference


def test_gauss_seidel_controller_first_has_zero_delay(fmus, controller_dir, controller_md):
    """The command applied over [t_i, t_i + h] (plant.u_applied of row i + 1) is what the
    controller computes from z(t_i) (plant.z of row i): replayed through a lone controller."""
    n = 3000
    r = simulate(depth_loop(fmus), n * 0.01, 0.01, inputs={"z_ref": 20.0, "strong": 0.0}, record=RECORD)
    lone = run_controller(controller_dir, controller_md, 20.0, r["plant.z"][:-1], stop=n * 0.01)
    np.testing.assert_array_equal(r["plant.u_applied"][1:], lone["u"])
    np.testing.assert_array_equal(r["controller.e"][1:], 20.0 - r["plant.z"][:-1])
    jac = simulate(depth_loop(fmus), n * 0.01, 0.01, method="jacobi", inputs={"z_ref": 20.0, "strong": 0.0},
                   record=RECORD)
    np.testing.assert_array_equal(jac["plant.u_applied"][2:], jac["controller.u"][1:-1])  # one step late


def test_record_every_nth_step_gives_the_same_samples(fmus):
    kw = dict(inputs={"z_ref": REF, "strong": GATE}, record=RECORD)
    full = simulate(depth_loop(fmus), 20.0, 0.01, **kw)
    thin = simulate(depth_loop(fmus), 20.0, 0.01, record_every=7, **kw)
    np.testing.assert_array_equal(thin["time"], full["time"][::7])
    for name in RECORD:
        np.testing.assert_array_equal(thin[name], full[name][::7])


def test_runs_repeat_exactly_on_reused_instances(fmus):
    with Simulation(depth_loop(fmus), 0.01, record=RECORD) as sim:
        a = sim.run(30.0, inputs={"z_ref": REF, "strong": GATE})
        b = sim.run(30.0, inputs={"z_ref": REF, "strong": GATE}, start_values={"controller.k": 3.0})
        c = sim.run(30.0, inputs={"z_ref": REF, "strong": GATE})
    for name in RECORD:
        np.testing.assert_array_equal(a[name], c[name])
    assert not np.array_equal(a["plant.z"], b["plant.z"])


def test_ssd_file_means_the_same_as_the_python_system(fmus):
    """models/uuv_depth_loop.ssd (the mission FMU inside) against the Python system whose
    system inputs carry the same signals as master-side Timelines (REF, GATE)."""
    from_file = read_ssd(SSD, fmu_dir=fmus["vdsiflc_controller"].parent)
    assert list(from_file.components) == ["controller", "plant", "mission"] and from_file.inputs == {}
    assert {(c.source, c.target) for c in from_file.connections} == {
        (("controller", "u"), ("plant", "u")), (("plant", "z"), ("controller", "z")),
        (("mission", "z_ref"), ("controller", "z_ref")), (("mission", "strong"), ("plant", "strong"))}
    assert from_file.components["controller"].start_values == {}  # the FMU's defaults: Pareto solution 1
    from_file.components["controller"].start_values["h"] = 0.01
    from_file.components["plant"].start_values["seed"] = 4
    from_file.components["mission"].start_values.update({
        "n_ref": 2, "ref_time[1]": 0.0, "ref_depth[1]": 20.0, "ref_time[2]": 30.0, "ref_depth[2]": 35.0,
        "n_windows": 1, "window_start[1]": 40.0, "window_end[1]": 50.0})
    ours = simulate(from_file, 60.0, 0.01, record=["mission.z_ref", "mission.strong", *RECORD])
    python = simulate(depth_loop(fmus), 60.0, 0.01,
                      inputs={"z_ref": REF, "strong": GATE}, record=["z_ref", "strong", *RECORD])
    np.testing.assert_array_equal(ours["mission.z_ref"], python["z_ref"])
    np.testing.assert_array_equal(ours["mission.strong"], python["strong"])
    for name in RECORD:
        np.testing.assert_array_equal(ours[name], python[name], err_msg=name)


def test_ssv_round_trip_and_schema(tmp_path):
    values = {"k": 1.25, "mode": 1, "waves": False, "b": 1e-3}
    path = write_ssv(tmp_path / "p.ssv", values, name="p")
    assert read_ssv(path) == values  # read_ssv validates against the SSP 1.0 schema
    with pytest.raises(ValueError, match="not finite"):
        write_ssv(tmp_path / "q.ssv", {"k": math.nan})


def test_derived_order_keeps_the_file_order_without_feedthrough(fmus):
    assert derive_order(depth_loop(fmus)) == ["controller", "plant"]


def test_only_a_connected_output_with_direct_feedthrough_orders(fmus):
    """The plant's d follows its input strong at once (Model Exchange: its ModelStructure says
    so), but in the loop d feeds nothing: the file's order stands. Fed to a component, it orders."""
    from vdsiflc.depth_loop import depth_loop_system

    system = depth_loop_system()
    system.order = None
    assert derive_order(system) == ["controller", "plant", "mission"]
    plant_md = system.components["plant"].model_description
    assert any(d.name == "strong" for u in plant_md.outputs if u.variable.name == "d" for d in u.dependencies)
    system.connections = [c for c in system.connections if c.target != ("controller", "z")]
    system.connect("plant.d", "controller.z")  # now a connected output depends on mission.strong
    assert derive_order(system) == ["controller", "mission", "plant"]


# ---------------------------------------------------------------- errors


def too_fine_plant(fmus):
    """A loop whose plant refuses its first step: 200 s in internal steps of 1 us is more than
    the 1e8 internal steps a plant step may take."""
    s = depth_loop(fmus)
    s.components["plant"].start_values["h_int"] = 1e-6
    return s


def test_fmu_error_names_component_function_time_and_log(fmus):
    with pytest.raises(CosimError) as info:
        simulate(too_fine_plant(fmus), 400.0, 200.0, inputs={"z_ref": 20.0, "strong": 0.0})
    e = info.value
    assert (e.component, e.function, e.time) == ("plant", "fmi2DoStep", 0.0)
    assert any("internal steps of h_int = 1e-06 s: too many" in line for line in e.log)
    assert "plant: fmi2DoStep returned Error at t = 0" in str(e)


def test_error_during_initialisation_is_reported(fmus):
    with pytest.raises(CosimError) as info:
        simulate(depth_loop(fmus, x_e=0.5), 10.0, 0.01, inputs={"z_ref": 20.0, "strong": 0.0})
    # the controller computes its outputs when they are first read in initialisation mode
    assert info.value.component == "controller"
    assert info.value.function in ("fmi2GetReal", "fmi2ExitInitializationMode")
    assert any("x_e = 0.5 must be smaller than x_p" in line for line in info.value.log)


def test_start_values_are_checked_against_the_model_description_before_anything_runs(fmus):
    """Out of range, a fraction for an Integer, a number for a Boolean: refused by the master,
    in the system and per run, naming the value; never truncated on the way to the FMU."""
    with pytest.raises(SystemDescriptionError) as info:
        Simulation(depth_loop(fmus, alpha3=2.5, mode=1.5), 0.01)
    text = "\n".join(info.value.problems)
    assert "start value controller.alpha3 = 2.5: outside the declared range [0, 2]" in text
    assert "start value controller.mode = 1.5: an Integer takes whole numbers only" in text
    with Simulation(depth_loop(fmus), 0.01) as sim:
        for bad, words in (({"plant.waves": 0.5}, "a Boolean is true or false"),
                           ({"plant.seed": 2.5}, "whole numbers only"), ({"controller.k": math.nan}, "not a finite")):
            with pytest.raises(SystemDescriptionError, match=words):
                sim.run(1.0, inputs={"z_ref": 20.0, "strong": 0.0}, start_values=bad)
        whole = sim.run(1.0, inputs={"z_ref": 20.0, "strong": 0.0}, start_values={"controller.mode": 1.0})
        assert len(whole) == 101  # 1.0 is the Integer 1


def test_non_finite_values_crossing_a_connection_stop_the_run(fmus):
    s = depth_loop(fmus)
    s.components["plant"].start_values["A[4,4]"] = 60.0  # dz/dt = ... + 60 z: overflows in ~12 s
    s.components["plant"].start_values["x0[4]"] = 1.0
    with pytest.raises(CosimError) as info:
        simulate(s, 60.0, 0.01, inputs={"z_ref": 20.0, "strong": 0.0})
    e = info.value  # no FMI function failed: the kind says what happened, the variable where
    assert e.kind is Errc.NONFINITE and e.function is None
    assert (e.component, e.variable) == ("controller", "controller.z")
    assert "arrives at controller.z" in str(e) and 5.0 < e.time < 60.0


def test_inconsistent_systems_are_reported_before_anything_runs(fmus):
    s = depth_loop(fmus)
    s.connect("plant.zz", "controller.z_ref")        # no such variable
    s.connect("plant.theta", "controller.mode")      # a parameter, and Real -> Integer
    s.connect("controller.z", "plant.strong")        # an input as a source
    s.add_component("ghost", "/no/such.fmu")
    s.components["controller"].start_values["nope"] = 1.0
    with pytest.raises(SystemDescriptionError) as info:
        Simulation(s, 0.01)
    text = "\n".join(info.value.problems)
    for words in ("plant has no variable 'zz'", "controller.mode is a parameter, not an input",
                  "controller.z is an input, not an output",
                  "type mismatch, Real -> Integer", "FMU /no/such.fmu not found", "controller has no variable 'nope'"):
        assert words in text, (words, text)


def test_bad_run_arguments(fmus):
    with Simulation(depth_loop(fmus), 0.01) as sim:
        with pytest.raises(SystemDescriptionError, match="system input strong has no signal"):
            sim.run(1.0, inputs={"z_ref": 20.0})
        with pytest.raises(ValueError, match="whole number of steps"):
            sim.run(1.005, inputs={"z_ref": 20.0, "strong": 0.0})
        with pytest.raises(SystemDescriptionError, match="no variable 'kk'"):
            sim.run(1.0, inputs={"z_ref": 20.0, "strong": 0.0}, start_values={"controller.kk": 1})
        r = sim.run(1.0, inputs={"z_ref": 20.0, "strong": 0.0})  # and it still runs
        assert len(r) == 101


def test_a_corrupt_system_file_is_reported_with_its_line(tmp_path):
    bad = tmp_path / "bad.ssd"
    bad.write_text(SSD.read_text().replace('<ssd:Connection startElement="controller"',
                                           '<ssd:Wire startElement="controller"', 1)
                   .replace('endConnector="u"/>', 'endConnector="u"/>', 1))
    with pytest.raises(SystemDescriptionError) as info:
        read_ssd(bad)
    assert any("Wire" in p for p in info.value.problems)
    (tmp_path / "junk.ssd").write_text("<not xml")
    with pytest.raises(SystemDescriptionError, match="cannot be read as XML"):
        read_ssd(tmp_path / "junk.ssd")


def test_instances_are_freed_after_an_error(fmus):
    sim = Simulation(too_fine_plant(fmus), 200.0)
    with pytest.raises(CosimError):
        with sim:
            sim.run(400.0, inputs={"z_ref": 20.0, "strong": 0.0})
    assert sim._slaves == {}


OMS_STYLE = """<?xml version="1.0"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
  xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary" name="loop" version="1.0">
  <ssd:System name="root">
    <ssd:Connectors>
      <ssd:Connector name="z_ref" kind="input"><ssc:Real /><ssd:ConnectorGeometry x="0" y="0.5" /></ssd:Connector>
      <ssd:Connector name="strong" kind="input"><ssc:Real /></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="parameters">
            <ssv:Parameters>
              <ssv:Parameter name="controller.h"><ssv:Real value="0.01" /></ssv:Parameter>
              <ssv:Parameter name="controller.k"><ssv:Real value="1.5124" /></ssv:Parameter>
              <ssv:Parameter name="plant.seed"><ssv:Integer value="4" /></ssv:Parameter>
              <ssv:Parameter name="plant.waves"><ssv:Boolean value="true" /></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="controller" type="application/x-fmu-sharedlibrary" source="resources/0001_controller.fmu">
        <ssd:Connectors>
          <ssd:Connector name="z_ref" kind="input"><ssc:Real /><ssd:ConnectorGeometry x="0" y="0.3" /></ssd:Connector>
          <ssd:Connector name="z" kind="input"><ssc:Real /></ssd:Connector>
          <ssd:Connector name="u" kind="output"><ssc:Real /></ssd:Connector>
        </ssd:Connectors>
        <ssd:ElementGeometry x1="10" y1="10" x2="30" y2="30" />
      </ssd:Component>
      <ssd:Component name="plant" type="application/x-fmu-sharedlibrary" source="resources/0002_plant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real /></ssd:Connector>
          <ssd:Connector name="strong" kind="input"><ssc:Real /></ssd:Connector>
          <ssd:Connector name="z" kind="output"><ssc:Real /></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="controller" startConnector="u" endElement="plant" endConnector="u" />
      <ssd:Connection startElement="plant" startConnector="z" endElement="controller" endConnector="z" />
      <ssd:Connection startConnector="z_ref" endElement="controller" endConnector="z_ref" />
      <ssd:Connection startConnector="strong" endElement="plant" endConnector="strong" />
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="20.0" />
</ssd:SystemStructureDescription>
"""


def test_an_omsimulator_style_file_with_system_level_bindings(fmus, tmp_path):
    """OMSimulator exports bind parameters at the system level as 'component.parameter' and
    number the FMUs in resources/: the same system as built in Python."""
    import shutil

    (tmp_path / "resources").mkdir()
    shutil.copy(fmus["vdsiflc_controller"], tmp_path / "resources" / "0001_controller.fmu")
    shutil.copy(fmus["vdsiflc_plant"], tmp_path / "resources" / "0002_plant.fmu")
    (tmp_path / "SystemStructure.ssd").write_text(OMS_STYLE)
    s = read_ssd(tmp_path / "SystemStructure.ssd")
    assert s.components["plant"].start_values == {"seed": 4, "waves": True}
    kw = dict(inputs={"z_ref": REF, "strong": GATE}, record=RECORD)
    np.testing.assert_array_equal(simulate(s, 20.0, 0.01, **kw)["plant.z"],
                                  simulate(depth_loop(fmus), 20.0, 0.01, **kw)["plant.z"])
    bad = tmp_path / "bad.ssd"
    bad.write_text(OMS_STYLE.replace('name="plant.seed"', 'name="ghost.seed"'))
    with pytest.raises(SystemDescriptionError, match="ghost.seed: names no component parameter"):
        read_ssd(bad)


def test_results_round_trip_through_fmpys_csv(fmus, tmp_path):
    from cosim.results import load_csv, save_csv

    r = simulate(depth_loop(fmus), 5.0, 0.01, inputs={"z_ref": REF, "strong": GATE}, record=["z_ref", *RECORD])
    back = load_csv(save_csv(r, tmp_path / "r.csv"))
    assert back.dtype.names == r.dtype.names
    for name in r.dtype.names:
        np.testing.assert_array_equal(back[name], r[name])  # fmpy writes repr-exact floats
