"""The compiled stepping kernel against the Python loop it replaces (kernel="python", the
readable reference): the same bits in every mode, and the same CosimError on every failure."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from cosim import kernel
from cosim.errors import CosimError
from cosim.simulation import Simulation
from cosim.system import System
from cosim.timeline import Timeline
from vdsiflc.depth_loop import RECORD, default_parameters, depth_loop_system, scenario_start_values
from vdsiflc.product_fmus import build_all
from vdsiflc.scenario import load_scenario

KERNELS = ("python", "native")


def both(make_system, step, stop, record=None, record_every=1, method="gauss-seidel", **run):
    """{kernel: result} of the same run through both loops."""
    out = {}
    for k in KERNELS:
        with Simulation(make_system(), step, method=method, record=record, record_every=record_every,
                        kernel=k) as sim:
            out[k] = sim.run(stop, **run)
    return out


def assert_same_bits(runs):
    a, b = runs["python"], runs["native"]
    assert a.dtype.names == b.dtype.names and len(a) == len(b)
    for name in a.dtype.names:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)


def test_the_kernel_is_built_at_install():
    assert kernel.available()  # pip install -e . compiled cosim/_kernel.c


@pytest.mark.slow  # the Python loop over 144,000 steps, four times
@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("every", [1, 7])
def test_the_mission_gives_the_same_bits(method, every):
    sc = load_scenario("paper_mission")
    runs = both(depth_loop_system, 0.01, sc.stop_time, record=RECORD, record_every=every, method=method,
                start_values=scenario_start_values(sc, default_parameters()))
    assert_same_bits(runs)
    assert len(runs["native"]) == 144000 // every + 1


def fed_loop(fmus, **plant):
    """Controller and plant with master-side input events (z_ref steps, the gate switching)."""
    s = System("fed")
    s.add_component("controller", fmus["vdsiflc_controller"])
    s.add_component("plant", fmus["vdsiflc_plant"], seed=3, **plant)
    s.connect("controller.u", "plant.u")
    s.connect("plant.z", "controller.z")
    s.add_input("z_ref", "controller.z_ref")
    s.add_input("strong", "plant.strong")
    return s


EVENTS = {"z_ref": Timeline.of([(0.0, 20.0), (12.34, 30.0), (40.0, 25.0)]),
          "strong": Timeline.of([(0.0, 0.0), (20.0, 1.0), (33.3, 0.0)])}


@pytest.mark.parametrize("method", ["gauss-seidel", "jacobi"])
def test_input_events_and_a_coarse_step_give_the_same_bits(fmus, method):
    runs = both(lambda: fed_loop(fmus), 0.05, 60.0, record_every=3, method=method, inputs=EVENTS)
    assert_same_bits(runs)
    assert np.ptp(runs["native"]["strong"]) == 1.0


@pytest.mark.parametrize("versions", [{"controller": 3, "plant": 3, "mission": 3}, {"controller": 3, "plant": 2}])
def test_fmi3_and_mixed_systems_give_the_same_bits(versions):
    sc = load_scenario("tuning")
    build_all(fmi_version=3)
    runs = both(lambda: depth_loop_system(fmi_version=versions), 0.01, sc.stop_time, record=RECORD,
                start_values=scenario_start_values(sc, default_parameters()))
    assert_same_bits(runs)


def failures(make_system, step, stop, patch=None, **run):
    """{kernel: CosimError} of the same failing run through both loops."""
    out = {}
    for k in KERNELS:
        with Simulation(make_system(), step, kernel=k) as sim:
            if patch:
                patch(sim)
            with pytest.raises(CosimError) as info:
                sim.run(stop, **run)
            out[k] = info.value
    return out


def assert_same_error(errors, component, function):
    a, b = errors["python"], errors["native"]
    fields = lambda e: (e.kind, e.component, e.function, e.variable, e.time, e.log, str(e))
    assert fields(b) == fields(a)
    assert (a.component, a.function) == (component, function)
    return a


@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_error_in_a_step_is_the_same_error(version, fmus):
    build_all(fmi_version=3)

    def system():  # 200 s in internal steps of 1 us: the plant refuses its first step
        s = depth_loop_system(fmi_version=version)
        s.components["plant"].start_values["h_int"] = 1e-6
        return s

    e = assert_same_error(failures(system, 200.0, 400.0), "plant", f"fmi{version}DoStep")
    assert e.time == 0.0 and any("too many" in line for line in e.log)


def test_a_non_finite_value_crossing_a_connection_is_the_same_error(fmus):
    def system():
        s = fed_loop(fmus)
        s.components["plant"].start_values.update({"A[4,4]": 60.0, "x0[4]": 1.0})  # z overflows in ~12 s
        return s

    e = assert_same_error(failures(system, 0.01, 60.0, inputs={"z_ref": 20.0, "strong": 0.0}),
                          "controller", None)
    assert "arrives at controller.z" in str(e) and 5.0 < e.time < 60.0


def test_a_refused_input_is_the_same_error(fmus):
    gate = {"z_ref": 20.0, "strong": Timeline.of([(0.0, 0.0), (2.5, 1.5)])}  # strong's domain is [0, 1]
    e = assert_same_error(failures(lambda: fed_loop(fmus), 0.01, 10.0, inputs=gate), "plant", "fmi2SetReal")
    assert e.time == 2.5 and any("outside its domain" in line for line in e.log)


def test_a_failing_get_is_the_same_error(fmus):
    """The plant's fmi2GetReal refuses a value reference it does not have: patched into the
    step loop's plan (both loops take it from there) after initialisation read the outputs."""
    def patch(sim):
        original = sim.plan.step_specs

        def specs(*args):
            out = original(*args)
            plant = next(sp for sp in out if sp.slave.name == "plant")
            plant.out_vr[0] = 999999
            return out
        sim.plan.step_specs = specs

    e = assert_same_error(failures(lambda: fed_loop(fmus), 0.01, 1.0, patch=patch,
                                   inputs={"z_ref": 20.0, "strong": 0.0}), "plant", "fmi2GetReal")
    assert e.time == 0.01 and any("999999" in line for line in e.log)


def test_an_unknown_kernel_is_refused(fmus):
    with pytest.raises(ValueError, match="neither 'native' nor 'python'"):
        Simulation(fed_loop(fmus), 0.01, kernel="fortran")


def test_the_kernels_structs_match_the_c_layout():
    """The compiler's sizes of the structs (cosim_kernel_sizes) are ctypes' sizes of their mirrors."""
    from importlib.util import find_spec

    sizes = (ctypes.c_uint64 * 4)()
    ctypes.CDLL(find_spec("cosim._kernel").origin).cosim_kernel_sizes(sizes)
    assert list(sizes) == [ctypes.sizeof(kernel.Component), ctypes.sizeof(kernel.Plan), ctypes.sizeof(kernel.State),
                           ctypes.sizeof(kernel.Fault)]
    assert list(sizes) == [21 * 8, 10 * 8, 8 * 8, 13 * 8]
