"""The controller takes any communication step (docs/fmus.md, Timing): its samples fall at
t0 + n h whatever the master's step H, each step takes the samples due in [t, t + H) with the
inputs held, and the outputs hold the command of the last sample taken.

The reference for a run at steps H is the same FMU stepped at H = h with each sample fed the
input that the H-run holds at that sample's instant; which H-step holds sample n is worked
out here independently (exact rationals, not the FMU's rounding tolerance)."""

from bisect import bisect_left, bisect_right
from fractions import Fraction

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmu_driver import CONTROLLER_OUTPUTS, Slave, run_controller, step_controller

from vdsiflc.declarations import CONTROLLER

H_SAMPLE = 0.01


def depth(t):
    """A depth signal that moves all the time (so every sample's input matters)."""
    return 3.0 * np.sin(0.7 * np.asarray(t)) + 0.02 * np.asarray(t) ** 2


def step_run(controller_dir, controller_md, starts, stop, z_ref=20.0, params=None):
    """Step at the given communication points (the last step ends at stop); the inputs are set
    once per step, at its start. Returns the outputs after each step."""
    ends = list(starts[1:]) + [stop]
    z = [float(depth(t)) for t in starts]
    steps = [(t, end - t) for t, end in zip(starts, ends, strict=True)]
    _, rec, _ = step_controller(controller_dir, controller_md, steps, stop, [z_ref] * len(starts), z, params=params)
    return rec


def reference(controller_dir, controller_md, starts, stop, exact_starts, z_ref=20.0, params=None):
    """The H = h run in which sample n sees the input of the step that holds it, and the H-run's
    outputs after step j are those after the last sample before that step's end."""
    n_samples = round(stop / H_SAMPLE)
    sample_t = [Fraction(n) * Fraction(H_SAMPLE).limit_denominator(10**6) for n in range(n_samples)]
    holder = [bisect_right(exact_starts, ts) - 1 for ts in sample_t]  # the last step starting at or before
    z = np.array([float(depth(starts[j])) for j in holder])
    r = run_controller(controller_dir, controller_md, z_ref, z, h=H_SAMPLE, stop=stop, params=params)
    rec = np.column_stack([r[o] for o in CONTROLLER_OUTPUTS])
    ends = list(exact_starts[1:]) + [Fraction(stop).limit_denominator(10**6)]
    last = [bisect_left(sample_t, end) - 1 for end in ends]  # the last sample strictly before the end
    return np.array([rec[k] if k >= 0 else np.full(len(CONTROLLER_OUTPUTS), np.nan) for k in last])


@pytest.mark.parametrize("big", ["2/100", "5/100", "137/10000", "4/1000"])
@pytest.mark.parametrize("mode", [0, 1])
def test_any_fixed_step_gives_the_samples_of_the_h_run(controller_dir, controller_md, big, mode):
    """H = 2h, 5h, an incommensurate 0.0137 s, and 0.004 s (shorter than h), with the master
    computing t = j H; both controller modes. Bit for bit."""
    stop = 6.0
    H = Fraction(big)
    exact = [j * H for j in range(int(Fraction(stop) / H) + (Fraction(stop) % H != 0))]
    starts = [float(t) for t in exact]
    got = step_run(controller_dir, controller_md, starts, stop, params={"mode": mode})
    want = reference(controller_dir, controller_md, starts, stop, exact, params={"mode": mode})
    took = ~np.isnan(want[:, 0])  # steps that ended before the first sample was due hold the preview
    assert took.sum() > 0.9 * len(starts) or H < Fraction(1, 100)
    np.testing.assert_array_equal(got[took], want[took])


def test_an_accumulating_master_with_a_shortened_last_step(controller_dir, controller_md):
    """OMSimulator-style: t += H in floating point, the last step cut to land on the stop time
    (120 s at 0.01 s ends with a step of 0.0099999999755 s or so). Every sample is taken once:
    the result equals the H = h run at exact sample times."""
    stop, H = 120.0, 0.01
    starts, t = [], 0.0
    while t < stop - 1e-12:
        starts.append(t)
        t += H
    assert abs(t - stop) > 1e-13  # the accumulation really drifted
    exact = [Fraction(j, 100) for j in range(len(starts))]
    got = step_run(controller_dir, controller_md, starts, stop)
    want = reference(controller_dir, controller_md, starts, stop, exact)
    np.testing.assert_array_equal(got, want)


def test_steps_at_h_are_the_sampled_controller_of_before(controller_dir, controller_md):
    """At H = h each step takes exactly one sample, read at its start: with z piecewise constant
    over m h, the m h run's outputs after each step equal the h run's after that step's last
    sample (the issue's check, for m = 1..4)."""
    stop = 10.0
    n = round(stop / H_SAMPLE)
    for m in (1, 2, 3, 4):
        z = np.repeat(depth(np.arange(0, n, m) * H_SAMPLE), m)[:n]
        ref = run_controller(controller_dir, controller_md, 20.0, z, h=H_SAMPLE, stop=stop)
        starts = [j * m * H_SAMPLE for j in range(-(-n // m))]
        got = step_run(controller_dir, controller_md, starts, stop)
        last = [min((j + 1) * m, n) - 1 for j in range(len(starts))]
        want = np.column_stack([ref[o] for o in CONTROLLER_OUTPUTS])[last]
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("interval", [0.04, 0.005, 0.0137, None])
def test_fmpy_simulate_fmu_runs_at_any_output_interval(controller_fmu, controller_dir, controller_md, interval):
    """fmpy's simulate_fmu picks its own step (None: fmpy's default for 120 s, 0.16 s here)."""
    signal = np.array([(0.0, 20.0, 1.5)], dtype=[("time", float), ("z_ref", float), ("z", float)])
    result = simulate_fmu(str(controller_fmu), stop_time=12.0, output_interval=interval, input=signal,
                          output=["u", "e", "alpha"])
    assert np.all(result["e"][1:] == 18.5)
    # with constant inputs the H-run's outputs at a step end are the h run's at the last sample before it
    ref = run_controller(controller_dir, controller_md, 20.0, np.full(1200, 1.5), h=H_SAMPLE, stop=12.0)
    t = result["time"][1:]
    last = np.ceil(np.round(t / H_SAMPLE, 6)).astype(int) - 1
    np.testing.assert_array_equal(result["u"][1:], ref["u"][last])


def test_tunable_b_takes_effect_at_the_next_sample(controller_dir, controller_md):
    """b changed to 12 at t = 30 s in step mode: nothing before changes; from the sample at 30 s
    on, scale follows docs/models.md section 2.5's r_c with the new b (computed here from e and the reference),
    and u = scale * y_flc."""
    stop, n_switch = 40.0, 3000
    z = 20.0 - 19.0 * np.exp(-np.arange(4000) * H_SAMPLE / 8.0)  # settles towards 20 m
    base = run_controller(controller_dir, controller_md, 20.0, z, h=H_SAMPLE, stop=stop)
    retune = lambda slave, j: slave.set(b=12.0) if j == n_switch else None
    _, rec, _ = step_controller(controller_dir, controller_md, [(i * H_SAMPLE, H_SAMPLE) for i in range(4000)], stop,
                                [20.0] * 4000, z, before_step=retune)
    out = {o: rec[:, j] for j, o in enumerate(CONTROLLER_OUTPUTS)}
    for o in CONTROLLER_OUTPUTS:
        np.testing.assert_array_equal(out[o][:n_switch], base[o][:n_switch])
    d = {v.name: float(v.start) for v in CONTROLLER.variables if v.causality == "parameter"}
    d["b"] = 12.0
    x = np.abs(out["e"][n_switch:]) / 20.0  # ref_before = 0, ref_now = 20
    softsign = lambda v: v / (1 + np.abs(v))
    rc = np.where(x > d["x_p"], 0.5 * (d["b"] - d["a1"]) * softsign(-d["k1"] * x + d["m1"]) + 0.5 * (d["b"] + d["a1"]),
                  np.where(x > d["x_e"], 0.5 * (d["b"] - d["a2"]) * softsign(-d["k2"] * x + d["m2"])
                           + 0.5 * (d["b"] + d["a2"]), d["b"]))
    np.testing.assert_allclose(out["scale"][n_switch:], rc, rtol=1e-14)
    assert np.any(out["scale"][n_switch:] != base["scale"][n_switch:])
    np.testing.assert_array_equal(out["u"], out["scale"] * out["y_flc"])


def test_fixed_parameters_stay_fixed_and_tunable_cross_checks_hold_in_step_mode(controller_dir, controller_md):
    s = Slave(str(controller_dir), controller_md)
    try:
        s.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.fmu.doStep(0.0, 0.01)
        with pytest.raises(FMICallException):
            s.set(h=0.02)  # sizes the history: fixed
        assert any("'h' is a fixed parameter" in m for _, _, m in s.messages)
        s.fmu.reset()
        s.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        s.set(b=3.0)  # a1 = 4.07 > b: refused at the step where it would act
        with pytest.raises(FMICallException):
            s.fmu.doStep(0.0, 0.01)
        assert any("a1 = 4.0732 must not exceed b = 3" in m for _, _, m in s.messages)
    finally:
        s.free()


def test_tunable_and_fixed_parameters_are_declared_as_such(controller_md):
    var = {v.name: v.variability for v in controller_md.modelVariables if v.causality == "parameter"}
    assert {n for n, v in var.items() if v == "tunable"} == {
        "k", "d_range", "r_min", "T_PWM", "D_PWM", "b", "a1", "a2", "k1", "m1", "k2", "m2", "x_p", "x_e", "K_s"}
    assert controller_md.coSimulation.canHandleVariableCommunicationStepSize


def test_the_closed_loop_tracks_at_coarser_communication_steps(fmus):
    """cosim at H = 0.02 and 0.05 s with the controller sampling at 0.01 s: the 20 m dive of
    the tuning scenario still settles, close to the H = 0.01 s run (the loop is then closed
    only every H, so the response moves a little; docs/fmus.md says what H > h gives up)."""
    from vdsiflc.depth_loop import DepthLoop, default_parameters
    from vdsiflc.metrics import mission_metrics
    from vdsiflc.scenario import load_scenario

    sc = load_scenario("tuning")
    metrics = {}
    for step in (0.01, 0.02, 0.05):
        with DepthLoop(step=step, fmu_dir=fmus["vdsiflc_controller"].parent) as loop:
            result = loop.run(sc, default_parameters(), plant={"waves": False})
        assert np.all(np.diff(result["time"]) > 0) and result["time"][-1] == pytest.approx(sc.stop_time)
        metrics[step] = mission_metrics(result)["blocks"][0]
        assert abs(result["plant.z"][-1] - 20.0) < 0.1  # tracks
    base = metrics[0.01]
    for step in (0.02, 0.05):
        assert abs(metrics[step]["settling_time"] - base["settling_time"]) < 5.0, metrics
        assert abs(metrics[step]["q_extremum"] - base["q_extremum"]) < 0.25 * abs(base["q_extremum"]), metrics
