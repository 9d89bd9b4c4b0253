"""The mission FMU (a piecewise-constant signal source) against the closed form of its
signals, under the time arithmetic of real masters, and its refusals."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmu_driver import Slave, refused, run_mission

from vdsiflc.declarations.mission import CAPACITY, PAPER_REFERENCE, PAPER_WINDOWS
from vdsiflc.scenario import Scenario, load_scenario


@pytest.fixture(scope="module")
def mission(fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("mission")
    extract(str(fmus["vdsiflc_mission"]), str(d))
    return d, read_model_description(str(d))


def closed_form(t, reference, windows):
    """z_ref: the depth of the last breakpoint at or before t (the first before it); strong: 1
    inside [start, end). Written from the definition, with exact rational breakpoints."""
    times, depths = np.array([r[0] for r in reference]), np.array([r[1] for r in reference])
    k = np.searchsorted(times, t, side="right") - 1
    z_ref = depths[np.clip(k, 0, None)]
    strong = np.zeros_like(t)
    for a, b in windows:
        strong[(t >= a) & (t < b)] = 1.0
    return z_ref, strong


def test_defaults_are_the_paper_mission_at_every_communication_point(mission):
    d, md = mission
    r = run_mission(d, md, 14400, 0.1)
    # the grid k/10 exactly (the master's times are start + k h, which round to it)
    t = np.arange(14401) / 10
    z_ref, strong = closed_form(t, PAPER_REFERENCE, PAPER_WINDOWS)
    np.testing.assert_array_equal(r["z_ref"], z_ref)
    np.testing.assert_array_equal(r["strong"], strong)
    assert r["strong"].sum() == 4 * 600  # four 60 s windows, 600 points each


def test_a_master_that_accumulates_time_sees_each_change_where_it_falls(mission):
    """t += h in floating point (OMSimulator, fmpy.ssp) drifts from k h; the breakpoints
    are still taken at the communication point they fall on, and a last step shortened to
    land on the stop time changes nothing."""
    d, md = mission
    s = Slave(str(d), md)
    try:
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        t, h, rows, drift = 0.0, 0.01, [s.get("z_ref", "strong")], 0.0
        while t < 1440.0 - h / 2:
            step = min(h, 1440.0 - t)
            s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            t += step
            rows.append(s.get("z_ref", "strong"))
            drift = max(drift, abs(t - (len(rows) - 1) / 100))
        assert 1e-10 < drift < 1e-8  # the drift is real, and far below the FMU's tolerance (1e-9 t)
    finally:
        s.free()
    rows = np.array(rows)
    z_ref, strong = closed_form(np.arange(len(rows)) / 100, PAPER_REFERENCE, PAPER_WINDOWS)
    assert len(rows) == 144001
    np.testing.assert_array_equal(rows[:, 0], z_ref)
    np.testing.assert_array_equal(rows[:, 1], strong)


def test_a_scenario_sets_the_breakpoints(mission):
    d, md = mission
    sc = Scenario("probe", "", 50.0, 1, times=(0.0, 12.5, 30.0), depths=(5.0, 15.0, 10.0),
                  windows=((3.0, 4.0), (20.0, 20.5)), z_initial=0.0)
    r = run_mission(d, md, 2000, 0.025, params=sc.mission_start_values())
    z_ref, strong = closed_form(np.arange(2001) / 40, list(zip(sc.times, sc.depths, strict=True)), sc.windows)
    np.testing.assert_array_equal(r["z_ref"], z_ref)
    np.testing.assert_array_equal(r["strong"], strong)
    # the master-side statement of the same scenario (cosim Timelines) agrees
    np.testing.assert_array_equal(sc.reference.sample(r["t"]), z_ref)
    np.testing.assert_array_equal(sc.strong.sample(r["t"]), strong)


@pytest.mark.parametrize("params,words", [
    ({"ref_time[2]": 0.0}, ["breakpoint 2", "ref_time does not increase"]),
    ({"window_end[1]": 200.0}, ["breakpoint 1", "window_start is not before window_end"]),
    ({"window_start[2]": 250.0}, ["breakpoint 2", "overlaps or precedes"]),
])
def test_inconsistent_breakpoints_are_refused_with_their_place(mission, params, words):
    d, md = mission
    s = Slave(str(d), md)
    try:
        s.set(**params)
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        refused(s, s.fmu.exitInitializationMode, *words)
    finally:
        s.free()


def test_unused_entries_are_ignored(mission):
    d, md = mission
    junk = {f"ref_time[{k}]": -1.0 for k in range(5, CAPACITY + 1)}  # decreasing, but beyond n_ref = 4
    r = run_mission(d, md, 1440, 1.0, params={**junk, "n_windows": 0})
    z_ref, _ = closed_form(np.arange(1441.0), PAPER_REFERENCE, [])
    np.testing.assert_array_equal(r["z_ref"], z_ref)
    assert not r["strong"].any()


def test_scenarios_beyond_the_capacity_or_with_overlapping_windows_are_refused():
    paper = load_scenario("paper_mission")
    with pytest.raises(ValueError, match="at most 16"):
        Scenario("big", "", 100.0, 1, times=tuple(float(i) for i in range(17)), depths=(1.0,) * 17, windows=())
    with pytest.raises(ValueError, match="must not overlap"):
        Scenario("ov", "", 100.0, 1, times=(0.0,), depths=(1.0,), windows=((10.0, 30.0), (20.0, 40.0)))
    assert paper.mission_start_values()["n_windows"] == 4


@pytest.mark.parametrize("scenario,method", [("tuning", "gauss-seidel"), ("tuning", "jacobi"),
                                             ("paper_mission", "gauss-seidel")])
def test_the_loop_with_the_mission_fmu_equals_the_loop_fed_by_the_master(fmus, scenario, method):
    """What moved the mission into an FMU must not move a result: DepthLoop (three FMUs)
    against controller and plant with the same signals given by the master as system inputs."""
    from cosim.simulation import simulate
    from cosim.system import System
    from vdsiflc.depth_loop import DepthLoop, default_parameters, qualified

    sc = load_scenario(scenario)
    with DepthLoop(method=method) as loop:
        ours = loop.run(sc, default_parameters())
    s = System("fed")
    s.add_component("controller", fmus["vdsiflc_controller"])
    s.add_component("plant", fmus["vdsiflc_plant"])
    s.connect("controller.u", "plant.u")
    s.connect("plant.z", "controller.z")
    s.add_input("z_ref", "controller.z_ref")
    s.add_input("strong", "plant.strong")
    record = [n for n in ours.dtype.names if n.startswith(("plant.", "controller."))]
    fed = simulate(s, sc.stop_time, 0.01, method=method, order=["controller", "plant"], record=["z_ref", *record],
                   inputs={"z_ref": sc.reference, "strong": sc.strong},
                   start_values={"controller.z_initial": sc.z_initial, "plant.seed": sc.seed,
                                 **{f"plant.{k}": v for k, v in sc.plant.items()}, **qualified(default_parameters())})
    np.testing.assert_array_equal(ours["mission.z_ref"], fed["z_ref"])
    for name in record:
        np.testing.assert_array_equal(ours[name], fed[name], err_msg=name)
