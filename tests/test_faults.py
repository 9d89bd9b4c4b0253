"""Faults (cosim.manipulators) in a real loop of our FMUs: each kind delivers what a hand
computation from the clean signal says, the FMU downstream receives exactly that, both kernels
deliver the same bits, a fault that changes nothing is refused, and a run that a fault stops
returns its rows up to there."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.errors import CosimError, Errc
from cosim.manipulators import Fault
from cosim.simulation import Simulation
from cosim.system import SystemDescriptionError
from vdsiflc.depth_loop import depth_loop_system

STOP, H = 20.0, 0.01
RECORD = ["plant.z", "controller.z", "controller.u", "plant.u", "mission.z_ref"]


def run(faults, kernel="native", method="gauss-seidel", record=RECORD):
    with Simulation(depth_loop_system(), H, method=method, record=record, kernel=kernel) as sim:
        return sim.run(STOP, faults=faults)


@pytest.fixture(scope="module")
def clean(fmus):
    return run([])


def active(t, start, end=math.inf):
    return (t >= start - 1e-9) & (t < end - 1e-9)


def hand(kind, c, t, value=0.0, seed=0, start=0.0, end=math.inf):
    """What a fault delivers, from its definition in cosim.manipulators' docstring."""
    on = active(t, start, end)
    out = c.copy()
    n = len(c)
    if kind == "override":
        out[on] = value
    elif kind == "stuck":
        out[on] = c[np.flatnonzero(on)[0]]
    elif kind == "bias":
        out[on] = c[on] + value
    elif kind == "gain":
        out[on] = c[on] * value
    elif kind == "noise":
        z = np.random.default_rng(seed).standard_normal(n)
        out[on] = c[on] + value * z[on]
    elif kind == "delay":
        d = int(value)
        shifted = np.concatenate([np.full(d, c[0]), c[:-d]])
        out[on] = shifted[on]
    elif kind == "dropout":
        drop = np.random.default_rng(seed).random(n) < value
        for k in range(n):
            out[k] = out[k - 1] if (on[k] and drop[k] and k > 0) else c[k]
    elif kind == "nan":
        out[on] = np.nan
    return out


KINDS = [("override", 5.0, 0), ("stuck", 0.0, 0), ("bias", 1.0, 0), ("gain", 0.5, 0), ("noise", 0.1, 4),
         ("delay", 5, 0), ("dropout", 0.3, 2)]


@pytest.mark.parametrize("kind, value, seed", KINDS)
def test_each_kind_on_an_output_delivers_the_hand_computation(clean, kind, value, seed):
    fault = Fault("plant.z", kind, value, seed, start=3.0, end=12.0)
    r = run([fault])
    t = r["time"]
    # the fault does not touch the FMU's own value up to its start: the run is the clean one there
    assert np.array_equal(r["plant.z"][t < 3.0], clean["plant.z"][t < 3.0])
    np.testing.assert_array_equal(r["delivered:plant.z"], hand(kind, r["plant.z"], t, value, seed, 3.0, 12.0))
    # the controller steps first: over the step from t_n it holds what was delivered at t_n
    np.testing.assert_array_equal(r["controller.z"][1:], r["delivered:plant.z"][:-1])


@pytest.mark.parametrize("kind, value, seed", KINDS)
def test_each_kind_on_an_input_and_both_kernels_give_the_same_bits(kind, value, seed):
    fault = Fault("controller.z", kind, value, seed, start=2.0)
    runs = {k: run([fault], kernel=k, method=m) for k in ("python", "native") for m in ("jacobi",)}
    a, b = runs["python"], runs["native"]
    for name in a.dtype.names:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)
    np.testing.assert_array_equal(a["delivered:controller.z"],
                                  hand(kind, a["plant.z"], a["time"], value, seed, 2.0))


def test_a_fault_free_run_is_the_run_without_the_fault_machinery(clean):
    inactive = run([Fault("plant.z", "bias", 1.0, start=STOP - H / 2)])  # acts at the last point only
    for name in clean.dtype.names:
        np.testing.assert_array_equal(inactive[name][:-1], clean[name][:-1], err_msg=name)


def test_faults_on_one_variable_apply_in_turn_and_an_output_fault_comes_first():
    chain = [Fault("controller.z", "gain", 2.0, start=1.0), Fault("plant.z", "bias", 1.0, start=5.0),
             Fault("plant.z", "stuck", start=8.0)]
    r = run(chain)
    t = r["time"]
    out = hand("stuck", hand("bias", r["plant.z"], t, 1.0, start=5.0), t, start=8.0)
    np.testing.assert_array_equal(r["delivered:plant.z"], out)
    np.testing.assert_array_equal(r["delivered:controller.z"], hand("gain", out, t, 2.0, start=1.0))


def test_a_nan_fault_stops_the_run_in_the_fmu_that_takes_it_and_returns_the_rows_before():
    with Simulation(depth_loop_system(), H, record=RECORD) as sim:
        with pytest.raises(CosimError) as err:
            sim.run(STOP, faults=[Fault("controller.u", "nan", start=10.0)])
    e = err.value
    assert e.component == "plant" and e.kind == Errc.MODEL_ERROR and "not a finite number" in str(e)
    # the controller's command at 10 s is NaN; the plant steps after it, from 9.99 s, and refuses it
    assert e.time == pytest.approx(9.99)
    assert e.partial["time"][-1] == pytest.approx(9.99) and np.all(np.isfinite(e.partial["plant.z"]))
    assert np.isnan(e.partial["delivered:controller.u"]).sum() == 0  # point 1000 (10 s) is not complete


@pytest.mark.parametrize("kernel", ["python", "native"])
def test_a_non_finite_value_from_an_fmu_is_refused_at_the_fault_as_at_a_connection(kernel):
    overflow = {"plant.A[4,4]": 60.0, "plant.x0[4]": 1.0}  # dz/dt = ... + 60 z: inf within 60 s
    with Simulation(depth_loop_system(), H, record=RECORD, kernel=kernel) as sim:
        with pytest.raises(CosimError) as err:
            sim.run(60.0, start_values=overflow, faults=[Fault("plant.z", "bias", 0.5)])
    e = err.value  # what the plant gave is refused where the fault follows it, as a connection would
    assert e.kind == Errc.NONFINITE and (e.component, e.variable) == ("plant", "plant.z")
    assert "reaches the fault on plant.z" in str(e) and 5.0 < e.time < 60.0
    assert np.all(np.isfinite(e.partial["plant.z"])) and e.partial["time"][-1] < e.time


@pytest.mark.parametrize("variable, why", [
    ("plant.w", "no connection carries it"),
    ("nobody.z", "no component 'nobody'"),
    ("plant.u_max", "no connection carries it"),
])
def test_a_fault_that_changes_nothing_is_refused(fmus, variable, why):
    with pytest.raises(SystemDescriptionError, match=why):
        run([Fault(variable, "bias", 1.0)])


@pytest.mark.parametrize("kwargs, why", [
    (dict(kind="wobble"), "is not one of"),
    (dict(kind="bias", value=math.nan), "not finite"),
    (dict(kind="delay", value=2.5), "whole number of steps"),
    (dict(kind="dropout", value=1.5), "probability"),
    (dict(kind="noise", value=-1.0), "standard deviation"),
    (dict(kind="bias", start=5.0, end=5.0), "empty"),
])
def test_a_fault_that_cannot_be_is_refused_with_why(kwargs, why):
    with pytest.raises(ValueError, match=why):
        Fault("plant.z", **kwargs)
