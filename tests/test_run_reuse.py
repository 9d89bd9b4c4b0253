"""What a Simulation keeps from run to run (cosim.simulation: the layouts' buffers, step specs and
kernel structs, initialisation's arrays, the start values' grouping, the times) is never a run's
own: each run equals the same run of a fresh Simulation, whatever ran before it on the same one
(other faults, stop times, start values, kernels, a failed run), and returns arrays of its own.
The batched propagation of initialisation gives what one get per input gives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from test_master import depth_loop  # the controller and plant fed by system inputs

from cosim.errors import CosimError
from cosim.manipulators import Fault
from cosim.simulation import Simulation
from cosim.system import System, SystemDescriptionError
from cosim.timeline import Timeline
from vdsiflc.depth_loop import default_parameters, depth_loop_system, scenario_start_values
from vdsiflc.scenario import load_scenario

RECORD = ["plant.z", "plant.q", "controller.u", "controller.z", "plant.u", "mission.z_ref", "mission.strong"]
H = 0.01


def tuning_values(**over) -> dict:
    return {**scenario_start_values(load_scenario("tuning"), default_parameters()), **over}


def fresh(method="gauss-seidel", kernel="native", record=RECORD, **run):
    """The run on a Simulation of its own: the reference."""
    with Simulation(depth_loop_system(), H, method=method, record=record, kernel=kernel) as sim:
        return sim.run(**run)


def failure(sim, **run) -> CosimError:
    with pytest.raises(CosimError) as info:
        sim.run(**run)
    return info.value


def same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for name in a:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    else:
        assert a.dtype == b.dtype
        for name in a.dtype.names:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def fields(e: CosimError) -> tuple:
    return str(e), e.kind, e.component, e.function, e.variable, e.time, e.log


@pytest.mark.parametrize("kernel", ["native", "python"])
def test_two_runs_return_arrays_of_their_own(fmus, kernel):
    with Simulation(depth_loop_system(), H, record=RECORD, kernel=kernel) as sim:
        a = sim.run(10.0, start_values=tuning_values(), columns=True)
        kept = {name: column.copy() for name, column in a.items()}
        b = sim.run(10.0, start_values=tuning_values(**{"controller.k": 2.0}), columns=True)
        a["time"][:] = -1.0  # a caller may write into its result: the next run's is not touched
        c = sim.run(10.0, start_values=tuning_values(), columns=True)
    for name, column in kept.items():
        if name != "time":
            np.testing.assert_array_equal(a[name], column, err_msg=name)  # b did not overwrite a
        assert not np.shares_memory(a[name], b[name]) and not np.shares_memory(b[name], c[name]), name
    assert not np.array_equal(a["plant.z"], b["plant.z"])
    same(c, kept)
    same(b, fresh(kernel=kernel, stop_time=10.0, start_values=tuning_values(**{"controller.k": 2.0}), columns=True))


def test_a_change_of_faults_stop_time_or_start_time_is_never_served_an_earlier_runs_plan(fmus):
    bias = Fault("plant.z", "bias", 1.0, start=2.0, end=6.0)
    runs = [dict(stop_time=10.0), dict(stop_time=10.0, faults=[bias]), dict(stop_time=10.0),
            dict(stop_time=10.0, faults=[Fault("plant.z", "bias", 2.0, start=2.0, end=6.0)]),
            dict(stop_time=10.0, faults=[bias, Fault("controller.u", "gain", 0.5, start=1.0)]),
            dict(stop_time=4.0), dict(stop_time=10.0, start_time=3.0), dict(stop_time=10.0, faults=[bias]),
            dict(stop_time=10.0, columns=True), dict(stop_time=7.5, faults=[bias], columns=True)]
    with Simulation(depth_loop_system(), H, record=RECORD) as sim:
        for run in runs:
            same(sim.run(**run), fresh(**run))


@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
def test_kernels_and_the_finite_check_may_change_between_runs(fmus, method):
    with Simulation(depth_loop_system(), H, method=method, record=RECORD) as sim:
        for kernel in ("python", "native", "python"):
            sim.kernel = kernel
            same(sim.run(5.0), fresh(method=method, stop_time=5.0))
        sim.check_finite = False
        overflow = {"plant.A[4,4]": 60.0, "plant.x0[4]": 1.0}  # z reaches inf within 60 s
        unchecked = failure(sim, stop_time=60.0, start_values=overflow)
        sim.check_finite = True
        checked = failure(sim, stop_time=60.0, start_values=overflow)
    assert unchecked.function == "fmi2SetReal" and "inf is not a finite number" in str(unchecked)  # the FMU's refusal
    assert checked.function is None and "non-finite value inf arrives at controller.z" in str(checked)


FAILURES = {
    "initialisation": dict(start_values={"controller.x_e": 0.5}),  # refused at the first output read
    "start value": dict(start_values={"plant.seed": 5, "plant.z": 1.0, "plant.waves": False}),  # an output
    "step": dict(stop_time=400.0, step=200.0, start_values={"plant.h_int": 1e-6}),  # 2e8 internal steps
    "non-finite": dict(stop_time=60.0, start_values={"plant.A[4,4]": 60.0, "plant.x0[4]": 1.0}),
    "fault": dict(faults=[Fault("controller.u", "nan", start=5.0)]),
    "fault at the start": dict(faults=[Fault("mission.z_ref", "nan")]),
}


@pytest.mark.parametrize("kernel", ["native", "python"])
@pytest.mark.parametrize("case", FAILURES)
def test_a_failed_run_is_the_fresh_failure_and_the_next_run_the_fresh_run(fmus, case, kernel):
    run = {"stop_time": 10.0, **FAILURES[case]}
    step = run.pop("step", H)

    def simulation():
        return Simulation(depth_loop_system(), step, record=RECORD, kernel=kernel)

    with simulation() as sim:
        expected = failure(sim, **run)
    with simulation() as sim:
        sim.run(10.0 if step == H else 400.0)  # a good run first: what it leaves must not count
        e = failure(sim, **run)
        again = failure(sim, **run)
        after = sim.run(10.0 if step == H else 400.0, columns=True)
    assert fields(e) == fields(expected) == fields(again)
    assert type(e.__cause__) is type(expected.__cause__) and str(e.__cause__) == str(expected.__cause__)
    same(e.partial, expected.partial)
    with simulation() as sim:
        same(after, sim.run(10.0 if step == H else 400.0, columns=True))


def test_a_refused_start_value_names_the_values_of_its_own_run(fmus):
    with Simulation(depth_loop_system(), H, record=RECORD) as sim:
        first = failure(sim, stop_time=1.0, start_values={"plant.seed": 5, "plant.x0[4]": 0.5, "plant.z": 1.0})
        second = failure(sim, stop_time=1.0, start_values={"plant.seed": 6, "plant.x0[4]": 0.25, "plant.z": -0.0})
        with pytest.raises(SystemDescriptionError, match="plant.seed = 2.5: an Integer takes whole numbers only"):
            sim.run(1.0, start_values={"plant.seed": 2.5, "plant.z": 1.0})
        with pytest.raises(SystemDescriptionError, match=r"controller.k = nan: not a finite number"):
            sim.run(1.0, start_values={"controller.k": math.nan})
        sim.run(1.0, start_values={"controller.k": 3})  # an int for a Real: checked_value's float
    # the Reals in one call (the seed, an Integer, in its own before them), named with this run's values
    assert str(first).startswith("plant: setting start values (x0[4] = 0.5, z = 1.0) returned Error at t = 0: ")
    assert str(second).startswith("plant: setting start values (x0[4] = 0.25, z = -0.0) returned Error at t = 0: ")
    assert first.function == "setting start values (x0[4] = 0.5, z = 1.0)"
    assert str(first.__cause__) == "fmi2SetReal failed with status 3 (error)."


def test_start_values_given_as_other_types_are_what_checked_value_makes_of_them(fmus):
    runs = [({"controller.k": 3}, {"controller.k": 3.0}), ({"controller.mode": 1.0}, {"controller.mode": 1}),
            ({"plant.waves": 1}, {"plant.waves": True}), ({"controller.k": np.float64(2.5)}, {"controller.k": 2.5})]
    with Simulation(depth_loop_system(), H, record=RECORD) as sim:
        for given, meant in runs:
            same(sim.run(5.0, start_values=given), fresh(stop_time=5.0, start_values=meant))


def by_hand(system: System, inputs: dict[str, float], stop: float, tmp_path) -> tuple[dict, list, dict]:
    """The system initialised with fmpy's FMU2Slave as cosim's master did before it batched the
    gets: each pass, in stepping order, one get per connected input from its source, then the
    component's set of its inputs (connections first, then system inputs), in later passes only
    if a value changed, until a pass sets nothing; then the outputs. The outputs by component
    and variable, the sets [(component, values)] and how many gets each source answered."""
    order, slaves, gets, sets = system.order, {}, dict.fromkeys(system.order, 0), []
    for name in order:
        d = extract(str(system.components[name].fmu), str(tmp_path / name))
        md = read_model_description(d)
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        f.instantiate()
        f.setupExperiment(startTime=0.0, stopTime=stop)
        f.enterInitializationMode()
        slaves[name] = (f, md)
    vr = {name: {v.name: v.valueReference for v in md.modelVariables} for name, (_, md) in slaves.items()}
    fed = {n: [(c.source, c.target[1]) for c in system.connections if c.target[0] == n] +
           [(inputs[i], var) for i, ports in system.inputs.items() for comp, var in ports if comp == n] for n in order}
    given: dict[str, list] = {}
    for n_pass in range(len(order)):
        changed = False
        for name in order:
            values = []
            for source, _ in fed[name]:
                if isinstance(source, tuple):
                    values.append(slaves[source[0]][0].getReal([vr[source[0]][source[1]]])[0])
                    gets[source[0]] += 1
                else:
                    values.append(source)
            if values and (n_pass == 0 or values != given[name]):
                slaves[name][0].setReal([vr[name][var] for _, var in fed[name]], values)
                given[name], changed = values, True
                sets.append((name, values))
        if not changed:
            break
    outputs = {}
    for name, (f, md) in slaves.items():
        f.exitInitializationMode()
        outputs[name] = {v.name: f.getReal([v.valueReference])[0] for v in md.modelVariables
                         if v.causality == "output" and v.type == "Real"}
        f.terminate()
        f.freeInstance()
    return outputs, sets, gets


def two_plants(fmus) -> System:
    """The controller between two plants in stepping order: its u is read by the plant before it
    (before the controller is set in a pass) and by the one after it (after)."""
    s = System("two plants")
    s.add_component("first", fmus["vdsiflc_plant"], seed=1)
    s.add_component("controller", fmus["vdsiflc_controller"])
    s.add_component("second", fmus["vdsiflc_plant"], seed=2)
    s.connect("controller.u", "first.u")
    s.connect("controller.u", "second.u")
    s.connect("first.z", "controller.z")
    s.add_input("z_ref", "controller.z_ref")
    s.add_input("strong", "first.strong", "second.strong")
    s.order = ["first", "controller", "second"]
    return s


@pytest.mark.parametrize("which", ["depth loop", "two plants"])
def test_the_batched_propagation_sets_what_one_get_per_input_sets(fmus, tmp_path, which):
    system = depth_loop_system() if which == "depth loop" else two_plants(fmus)
    inputs = {} if which == "depth loop" else {"z_ref": 25.0, "strong": 0.0}
    outputs, sets, gets = by_hand(system, inputs, 10.0, tmp_path)
    calls: list[tuple[str, str]] = []
    record = [f"{n}.{v}" for n, values in outputs.items() for v in values]
    with Simulation(system, H, record=record) as sim:
        for slave in sim._slaves.values():  # fmpy's call log: every FMI call of initialisation
            slave.fmu.fmiCallLogger = lambda message, name=slave.name: calls.append((name, message))
        run = sim.run(10.0, inputs=inputs)
    for port in record:  # the first row: the outputs after initialisation
        comp, var = port.split(".")
        assert run[port][0] == outputs[comp][var], port
    entered = max(i for i, (_, m) in enumerate(calls) if m.startswith("fmi2EnterInitializationMode"))
    exits = min(i for i, (_, m) in enumerate(calls) if m.startswith("fmi2ExitInitializationMode"))
    passes = calls[entered + 1:exits]
    set_values = [(name, [float(x) for x in m.split("value=[")[1].split("]")[0].split(", ")])
                  for name, m in passes if m.startswith("fmi2SetReal(")]
    assert set_values == sets  # the same sets of the same values in the same order
    got = [name for name, m in passes if m.startswith("fmi2GetReal(")]
    if which == "depth loop":  # two passes; the mission's z_ref (controller) and strong (plant) in one get each
        assert gets["mission"] == 4 and got.count("mission") == 2
    else:  # the controller's u for the first plant before its set, and for the second after it: a get each
        assert got.count("controller") == gets["controller"] and [name for name, _ in sets][:4] == [
            "first", "controller", "second", "first"]  # the first plant takes the controller's new u in pass 2


def test_two_inputs_from_one_source_are_got_in_one_call_into_their_own_slots(fmus):
    """The mission gives the controller both its inputs (z from strong, a gate of 0 and 1), one
    group of two values, listed in either order."""
    def system(swap: bool) -> System:
        s = System("two")
        s.add_component("mission", fmus["vdsiflc_mission"])
        s.add_component("controller", fmus["vdsiflc_controller"])
        pairs = [("mission.z_ref", "controller.z_ref"), ("mission.strong", "controller.z")]
        for source, target in (pairs[::-1] if swap else pairs):
            s.connect(source, target)
        s.order = ["mission", "controller"]
        return s

    record = ["controller.u", "controller.z", "controller.z_ref", "mission.z_ref", "mission.strong"]
    with Simulation(system(False), H, record=record) as a, Simulation(system(True), H, record=record) as b:
        ra, rb = a.run(60.0), b.run(60.0)
        same(a.run(60.0), ra)
    same(ra, rb)
    for r in (ra, rb):  # the controller is stepped after the mission: it holds the values of the same row
        np.testing.assert_array_equal(r["controller.z"], r["mission.strong"])
        np.testing.assert_array_equal(r["controller.z_ref"], r["mission.z_ref"])
    assert ra["mission.z_ref"][0] != ra["mission.strong"][0]


def test_input_events_on_a_reused_plan_are_the_fresh_runs(fmus):
    system = lambda: depth_loop(fmus)
    signals = [{"z_ref": Timeline.of([(0.0, 20.0), (12.34, 30.0)]), "strong": Timeline.of([(0.0, 0.0), (20.0, 1.0)])},
               {"z_ref": 25.0, "strong": 0.0}, {"z_ref": Timeline.of([(0.0, 10.0), (5.0, 15.0)]), "strong": 1.0}]
    with Simulation(system(), 0.05, record_every=3) as sim:
        runs = [sim.run(30.0, inputs=s) for s in signals]
    for run, s in zip(runs, signals, strict=True):
        with Simulation(system(), 0.05, record_every=3) as sim:
            same(run, sim.run(30.0, inputs=s))
