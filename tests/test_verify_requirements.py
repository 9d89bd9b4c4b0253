"""Each requirement kind of cosim verify on signals whose answers are known in closed form:
satisfied (with the margin), violated at a known time (with the value and the bound), and
undecided (a run that stopped before the window's end)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import synthetic_runs
from scipy.optimize import brentq
from synthetic_runs import run_of

from cosim.verify.requirements import Bound, Error, Integral, Overshoot, Settle, Tube
from cosim.verify.verdicts import SATISFIED, UNDECIDED, VIOLATED, RunError

H = 0.001


def grid(stop, h=H):
    return synthetic_runs.grid(stop, h)


def stopped(at):
    return RunError("model error", "plant", None, at, f"plant: fmi2DoStep returned Error at t = {at}")


# ------------------------------------------------------------------ bound


def test_bound_violated_at_the_first_sample_past_the_bound():
    t = grid(10)
    run = run_of(t, 10, s=np.sin(t))
    v = Bound(id="B", signal="s", max=0.9).evaluate(run)
    crossing = math.asin(0.9)  # sin(t) = 0.9 first here
    assert v.verdict == VIOLATED
    assert crossing <= v.first_violation.time < crossing + H
    assert v.first_violation.value == pytest.approx(0.9, abs=H) and v.first_violation.bound == 0.9
    assert v.margin == pytest.approx(0.9 - 1.0, abs=1e-6)  # the worst break: max sin = 1


def test_bound_satisfied_with_its_margin_and_min_side():
    t = grid(10)
    v = Bound(id="B", signal="s", min=-1.25, max=1.1).evaluate(run_of(t, 10, s=np.sin(t)))
    assert v.verdict == SATISFIED and v.margin == pytest.approx(0.1, abs=1e-6)
    low = Bound(id="B", signal="s", min=-0.5).evaluate(run_of(t, 10, s=np.sin(t)))
    assert low.verdict == VIOLATED and low.first_violation.bound == -0.5
    assert math.pi + math.asin(0.5) <= low.first_violation.time < math.pi + math.asin(0.5) + H


def test_bound_undecided_when_the_run_stops_inside_its_window_and_nan_breaks_it():
    t = grid(4)  # the run stopped at 4 s of 10
    v = Bound(id="B", signal="s", max=1.1).evaluate(run_of(t, 10, stopped(4.0), s=np.sin(t)))
    assert v.verdict == UNDECIDED and v.first_violation is None
    inside = Bound(id="B", signal="s", max=1.1, window=(0.0, 3.0)).evaluate(run_of(t, 10, stopped(4.0), s=np.sin(t)))
    assert inside.verdict == SATISFIED  # the window was covered before the stop
    s = np.sin(t)
    s[1234] = np.nan
    broken = Bound(id="B", signal="s", max=1.1).evaluate(run_of(t, 10, stopped(4.0), s=s))
    assert broken.verdict == VIOLATED and broken.first_violation.time == pytest.approx(1.234)


# ------------------------------------------------------------------ settle


TAU, R = 2.0, 10.0  # a first-order step response to R: s = R (1 - exp(-t / TAU)), 2 % at TAU ln 50


def first_order(stop):
    t = grid(stop)
    return t, R * (1 - np.exp(-t / TAU)), np.full(t.shape, R)


def test_settle_satisfied_with_the_closed_form_margin():
    t, s, r = first_order(20)
    v = Settle(id="S", signal="s", reference="r", band_rel=0.02, within=8.0).evaluate(run_of(t, 20, s=s, r=r))
    assert TAU * math.log(50) < 8.0
    assert v.verdict == SATISFIED
    assert v.margin == pytest.approx(0.02 * R - R * math.exp(-8.0 / TAU), rel=1e-9)


def test_settle_violated_at_within_with_the_value_and_the_band():
    t, s, r = first_order(20)
    v = Settle(id="S", signal="s", reference="r", band=0.2, within=7.0).evaluate(run_of(t, 20, s=s, r=r))
    assert v.verdict == VIOLATED
    assert v.first_violation.time == pytest.approx(7.0)
    assert v.first_violation.value == pytest.approx(R * (1 - math.exp(-3.5)))
    assert v.first_violation.bound == pytest.approx(R - 0.2)


def test_settle_tests_every_step_of_the_reference_and_holds_for_hold_seconds():
    t = grid(40)
    r = np.where(t < 20, R, 2 * R)
    # from 20 s a second step of R: the same response, from R
    s = np.where(t < 20, R * (1 - np.exp(-t / TAU)), R + R * (1 - np.exp(-(t - 20) / TAU)))
    ok = Settle(id="S", signal="s", reference="r", band_rel=0.02, within=8.0).evaluate(run_of(t, 40, s=s, r=r))
    assert ok.verdict == SATISFIED
    bump = s.copy()
    bump[(t > 35) & (t < 36)] += 1.0  # a disturbance 15 s after the second step
    hit = Settle(id="S", signal="s", reference="r", band_rel=0.02, within=8.0).evaluate(run_of(t, 40, s=bump, r=r))
    assert hit.verdict == VIOLATED and 35.0 < hit.first_violation.time <= 35.0 + 2 * H
    held = Settle(id="S", signal="s", reference="r", band_rel=0.02, within=8.0, hold=5.0)
    assert held.evaluate(run_of(t, 40, s=bump, r=r)).verdict == SATISFIED  # tested 28-33 s only


def test_settle_undecided_when_the_run_stops_before_a_step_is_tested():
    t, s, r = first_order(5)  # stopped at 5 s: the test from 8 s was never reached
    v = Settle(id="S", signal="s", reference="r", band_rel=0.02, within=8.0).evaluate(run_of(t, 20, stopped(5.0), s=s,
                                                                                              r=r))
    assert v.verdict == UNDECIDED


# ------------------------------------------------------------------ overshoot


ZETA, WN = 0.5, 1.0  # the second-order step response, overshoot exp(-zeta pi / sqrt(1 - zeta^2))


def second_order(t):
    wd = WN * math.sqrt(1 - ZETA ** 2)
    phi = math.acos(ZETA)
    return 1 - np.exp(-ZETA * WN * t) * np.sin(wd * t + phi) / math.sqrt(1 - ZETA ** 2)


def test_overshoot_satisfied_with_the_closed_form_margin():
    t = grid(30)
    peak = math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA ** 2))  # 0.163
    run = run_of(t, 30, s=R * second_order(t), r=np.full(t.shape, R))
    v = Overshoot(id="O", signal="s", reference="r", max_rel=0.2).evaluate(run)
    assert v.verdict == SATISFIED and v.margin == pytest.approx(0.2 - peak, abs=1e-6)


def test_overshoot_violated_where_the_response_first_passes_the_limit():
    t = grid(30)
    run = run_of(t, 30, s=R * second_order(t), r=np.full(t.shape, R))
    v = Overshoot(id="O", signal="s", reference="r", max_rel=0.1).evaluate(run)
    peak_time = math.pi / (WN * math.sqrt(1 - ZETA ** 2))
    crossing = brentq(lambda x: second_order(np.array([x]))[0] - 1.1, 1.0, peak_time)
    assert v.verdict == VIOLATED
    assert crossing <= v.first_violation.time < crossing + H and v.first_violation.bound == pytest.approx(1.1 * R)


def test_overshoot_of_a_downward_step_counts_below_the_reference():
    t = grid(30)
    run = run_of(t, 30, s=R - R * second_order(t), r=np.zeros(t.shape))  # from R down to 0
    v = Overshoot(id="O", signal="s", reference="r", max_rel=0.1).evaluate(run)
    assert v.verdict == VIOLATED and v.first_violation.bound == pytest.approx(-0.1 * R)
    assert Overshoot(id="O", signal="s", reference="r", max_rel=0.2).evaluate(run).verdict == SATISFIED


# ------------------------------------------------------------------ integral


@pytest.mark.parametrize("of, exact", [
    ("IAE", lambda T: R * TAU * (1 - math.exp(-T / TAU))),
    ("ISE", lambda T: R ** 2 * TAU / 2 * (1 - math.exp(-2 * T / TAU))),
    ("ITAE", lambda T: R * TAU ** 2 * (1 - math.exp(-T / TAU) * (1 + T / TAU))),
])
def test_integrals_match_their_closed_forms(of, exact):
    t, s, r = first_order(20)
    total = exact(20.0)
    ok = Integral(id="I", signal="s", reference="r", of=of, max=1.01 * total).evaluate(run_of(t, 20, s=s, r=r))
    assert ok.verdict == SATISFIED and ok.margin == pytest.approx(0.01 * total, rel=1e-3)  # trapezoids, h = 1 ms
    v = Integral(id="I", signal="s", reference="r", of=of, max=0.5 * total).evaluate(run_of(t, 20, s=s, r=r))
    crossing = brentq(lambda x: exact(x) - 0.5 * total, 0.0, 20.0)
    assert v.verdict == VIOLATED and v.first_violation.time == pytest.approx(crossing, abs=2 * H)


def test_an_integral_already_over_its_max_is_violated_by_a_stopped_run_else_undecided():
    t, s, r = first_order(5)
    iae5 = R * TAU * (1 - math.exp(-5 / TAU))
    over = Integral(id="I", signal="s", reference="r", of="IAE", max=0.5 * iae5)
    assert over.evaluate(run_of(t, 20, stopped(5.0), s=s, r=r)).verdict == VIOLATED
    under = Integral(id="I", signal="s", reference="r", of="IAE", max=2 * iae5)
    assert under.evaluate(run_of(t, 20, stopped(5.0), s=s, r=r)).verdict == UNDECIDED


# ------------------------------------------------------------------ tube


def test_tube_around_a_coarser_reference():
    tr = np.arange(0, 10.0001, 0.1)
    t = grid(10)
    run = run_of(t, 10, s=np.sin(t) + 0.05)
    wide = Tube(id="T", signal="s", file="ref.csv", column="y", abs_tol=0.1, reference_data=(tr, np.sin(tr)))
    v = wide.evaluate(run)
    assert v.verdict == SATISFIED and 0.04 < v.margin < 0.05  # 0.1 - 0.05, less the chords' sag (<= 0.00125)
    narrow = Tube(id="T", signal="s", file="ref.csv", column="y", abs_tol=0.01, reference_data=(tr, np.sin(tr)))
    n = narrow.evaluate(run)
    assert n.verdict == VIOLATED and n.first_violation.time == 0.0 and n.first_violation.bound == pytest.approx(0.01)
    rel = Tube(id="T", signal="s", file="ref.csv", column="y", rel_tol=0.5, reference_data=(tr, np.sin(tr)))
    assert rel.evaluate(run).verdict == VIOLATED  # near sin = 0 the relative tube is thin


def test_tube_time_tolerance_takes_a_step_that_comes_a_little_late():
    tr = np.array([0.0, 5.0, 5.0, 10.0])  # a step at 5 s (two rows with one time)
    yr = np.array([0.0, 0.0, 1.0, 1.0])
    t = grid(10)
    run = run_of(t, 10, s=np.where(t >= 5.05, 1.0, 0.0))
    strict = Tube(id="T", signal="s", file="ref.csv", column="y", abs_tol=0.01, reference_data=(tr, yr))
    v = strict.evaluate(run)
    assert v.verdict == VIOLATED and v.first_violation.time == pytest.approx(5.0)
    loose = Tube(id="T", signal="s", file="ref.csv", column="y", abs_tol=0.01, time_tol=0.06, reference_data=(tr, yr))
    assert loose.evaluate(run).verdict == SATISFIED


def test_tube_undecided_where_the_reference_or_the_run_ends_early():
    tr = np.arange(0, 5.0001, 0.1)
    t = grid(10)
    short = Tube(id="T", signal="s", file="ref.csv", column="y", abs_tol=0.1, reference_data=(tr, np.sin(tr)))
    assert short.evaluate(run_of(t, 10, s=np.sin(t))).verdict == UNDECIDED
    tr = np.arange(0, 10.0001, 0.1)
    full = Tube(id="T", signal="s", file="ref.csv", column="y", abs_tol=0.1, reference_data=(tr, np.sin(tr)))
    t = grid(6)
    assert full.evaluate(run_of(t, 10, stopped(6.0), s=np.sin(t))).verdict == UNDECIDED


# ------------------------------------------------------------------ error


def test_error_requirement_both_ways():
    t = grid(4)
    failed = run_of(t, 10, stopped(4.0), s=np.zeros(t.shape))
    clean = run_of(grid(10), 10, s=np.zeros(len(grid(10))))
    none = Error(id="E", expect="none")
    assert none.evaluate(clean).verdict == SATISFIED
    v = none.evaluate(failed)
    assert v.verdict == VIOLATED and v.first_violation.time == 4.0 and "fmi2DoStep" in v.note
    assert Error(id="E", expect="none", window=(5.0, 10.0)).evaluate(failed).verdict == UNDECIDED
    assert Error(id="E", expect="error", component="plant").evaluate(failed).verdict == SATISFIED
    assert Error(id="E", expect="error", component="controller").evaluate(failed).verdict == VIOLATED
    assert Error(id="E", expect="error").evaluate(clean).verdict == VIOLATED
