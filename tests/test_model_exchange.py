"""The plant as Model Exchange (FMI 2.0, in the same .fmu as its Co-Simulation): the
importer's integrator holds the nine states (the vehicle's four, the two wave filters', the servo),
the noise cells are time events, and the results are the co-simulation's (exact integration) to
the solver's tolerance: fmpy's CVode, and fmusim's and the Compliance Checker's where installed.
The controller and the mission stay co-simulation only (docs/fmus.md says why). A hostile
importer's Model Exchange calls are refused with their cause, as the co-simulation ones are. The
FMI 3.0 plant stays co-simulation only for now (docs/fmus.md says why)."""

from __future__ import annotations

import ctypes
import math
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.util import read_csv
from peer_tools import peer

from vdsiflc.declarations import PLANT
from vdsiflc.product_fmus import build_all

START = {"u": 0.05, "strong": 1.0, "seed": 7}  # a dive in the internal wave: every state moves
STOP, INTERVAL = 20.0, 0.01
N_STATES = len(PLANT.states)


@pytest.fixture(scope="module")
def plants():
    return {version: build_all(fmi_version=version)["vdsiflc_plant"] for version in (2, 3)}


def test_the_fmi3_plant_offers_no_model_exchange_yet(plants):
    md = read_model_description(str(plants[3]))
    assert md.modelExchange is None and all(o.dependencies == [] for o in md.outputs)


@pytest.fixture(scope="module")
def co_simulation(plants):
    return simulate_fmu(str(plants[2]), fmi_type="CoSimulation", stop_time=STOP, output_interval=INTERVAL,
                        start_values=START)


def at_points(run, times):
    """A Model Exchange result at the co-simulation's points: the last row at each time (an event
    writes its time twice: before and after)."""
    idx = np.searchsorted(run["time"], times + 1e-9, side="right") - 1
    assert np.max(np.abs(run["time"][idx] - times)) < 1e-9
    return run[idx]


def worst(me, cs) -> float:
    return max(float(np.max(np.abs(me[n] - cs[n]))) for n in ("z", "theta", "q", "w", "d"))


@pytest.mark.parametrize("version", [2])
def test_fmpy_cvode_gives_the_co_simulation_to_its_tolerance(plants, co_simulation, version):
    errors = {}
    for tolerance in (1e-6, 1e-10):
        me = simulate_fmu(str(plants[version]), fmi_type="ModelExchange", stop_time=STOP, output_interval=INTERVAL,
                          start_values=START, relative_tolerance=tolerance)
        errors[tolerance] = worst(at_points(me, co_simulation["time"]), co_simulation)
    assert errors[1e-10] < 1e-6, errors  # z spans about 1 m here
    assert errors[1e-10] < errors[1e-6] / 100, errors  # the difference is the solver's: it shrinks with it
    assert np.ptp(co_simulation["z"]) > 0.5 and np.ptp(co_simulation["d"]) > 0.5


def test_the_noise_cells_are_time_events_in_order(plants):
    folder = extract(str(plants[2]))
    md = read_model_description(folder)
    fmu = FMU2Model(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="me")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    h_int = PLANT.variable("h_int").start
    times = []
    for _ in range(3):
        *_, next_defined, next_time = fmu.newDiscreteStates()
        assert next_defined
        times.append(next_time)
        fmu.enterContinuousTimeMode()
        fmu.setTime(next_time)
        fmu.enterEventMode()
    assert times == [h_int * k for k in (1, 2, 3)]
    fmu.terminate()
    fmu.freeInstance()


def test_the_controller_and_the_mission_stay_co_simulation_only(fmus):
    for ident in ("vdsiflc_controller", "vdsiflc_mission"):
        md = read_model_description(str(fmus[ident]))
        assert md.modelExchange is None and md.coSimulation is not None
    md = read_model_description(str(fmus["vdsiflc_plant"]))
    assert md.modelExchange is not None and md.numberOfContinuousStates == N_STATES
    derivatives = [u.variable.name for u in md.derivatives]
    assert derivatives == [f"der({name})" for name, _ in PLANT.states]


# ---------------------------------------------------------------- peers, where installed


@pytest.mark.parametrize("version", [2])
def test_fmusim_model_exchange_gives_the_co_simulation(plants, co_simulation, tmp_path, version):
    fmusim = peer("fmusim")
    out = tmp_path / "me.csv"
    starts = [arg for name, value in START.items() for arg in ("--start-value", name, str(value))]
    subprocess.run([str(fmusim), "--interface-type", "me", "--solver", "cvode", "--tolerance", "1e-10",
                    "--output-interval", str(INTERVAL), "--stop-time", str(STOP), *starts, "--output-file", str(out),
                    str(plants[version])], check=True, capture_output=True)
    assert worst(at_points(read_csv(str(out)), co_simulation["time"]), co_simulation) < 1e-6


@pytest.mark.parametrize("options", [[], ["-h", "0.01", "-s", "20"]])
def test_the_compliance_checker_finds_nothing_in_model_exchange(plants, tmp_path, options):
    checker = peer("fmuCheck")
    log = tmp_path / "log.txt"
    subprocess.run([str(checker), "-k", "me", *options, "-l", "3", "-t", str(tmp_path), "-e", str(log),
                    "-o", str(tmp_path / "out.csv"), str(plants[2])], check=True, capture_output=True)
    text = log.read_text()
    assert "0 warning(s) and error(s)" in text and "\t0 Warning(s)\n\t0 Error(s)" in text, text[-500:]


# ---------------------------------------------------------------- a hostile importer (FMI 2.0)


class Me2:
    """An FMI 2.0 Model Exchange instance of the plant, its messages kept."""

    def __init__(self, fmu, tmp):
        from fmpy.fmi2 import (
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        self.dir = extract(str(fmu), str(tmp))
        self.md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, category, message: self.messages.append((status, message.decode())))
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName="hostile")
        self.fmu.instantiate(callbacks=self.callbacks)

    def continuous(self):
        """Reset, initialised, the first event handled, in continuous-time mode."""
        f = self.fmu
        f.reset()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        f.newDiscreteStates()
        f.enterContinuousTimeMode()
        return self

    def refused(self, call, *words):
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3
        text = self.messages[-1][1]
        assert all(w in text for w in words), text


def doubles(values):
    return (ctypes.c_double * len(values))(*values)


@pytest.fixture
def me2(plants, tmp_path):
    s = Me2(plants[2], tmp_path)
    yield s
    s.fmu.freeInstance()


def test_model_exchange_calls_out_of_sequence_are_refused(me2):
    f = me2.fmu
    x = doubles([0.0] * N_STATES)
    me2.refused(lambda: f.setTime(1.0), "fmi2SetTime", "not allowed in state 'instantiated'")
    f.reset()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()  # event mode
    me2.refused(lambda: f.setContinuousStates(x, N_STATES), "not allowed in state 'event mode'")
    me2.continuous()
    me2.refused(f.newDiscreteStates, "fmi2NewDiscreteStates", "continuous-time mode")
    me2.continuous()
    do_step = f.dll.fmi2DoStep  # a co-simulation call on a Model Exchange instance (fmpy's FMU2Model has none)
    do_step.argtypes, do_step.restype = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int], ctypes.c_int
    assert do_step(f.component, 0.0, 0.01, 1) == 3
    assert "fmi2DoStep: not allowed in state 'continuous-time mode'" in me2.messages[-1][1]


def test_bad_arguments_are_refused_and_change_nothing(me2):
    f, vr = me2.fmu, me2.vr
    me2.continuous()
    good = doubles([0.0] * N_STATES)
    f.getContinuousStates(good, N_STATES)
    me2.refused(lambda: f.setContinuousStates(doubles([0.0] * 4), 4), "nx = 4", f"{N_STATES} continuous states")
    me2.continuous()
    bad = list(good)
    bad[3] = math.nan
    me2.refused(lambda: f.setContinuousStates(doubles(bad), N_STATES), "x[3] ('z')", "not a finite number")
    me2.continuous()
    me2.refused(lambda: f.fmi2GetDerivatives(f.component, None, N_STATES), "NULL")
    me2.continuous()
    me2.refused(lambda: f.setTime(math.inf), "not a finite number")
    me2.continuous()
    me2.refused(lambda: f.setReal([vr["sigma_w"]], [1.0]), "'sigma_w' cannot be set in continuous-time mode")
    me2.continuous()
    f.setReal([vr["u"]], [0.2])  # an input may be set at any time
    me2.refused(lambda: f.getEventIndicators(doubles([0.0]), 1), "no event indicators")


def test_the_derivatives_are_the_models_and_an_fmu_state_restores_them(me2):
    f, vr = me2.fmu, me2.vr
    me2.continuous()
    x = [0.1, -0.02, 0.01, 20.0, 0.001, -0.002, 0.003, 0.0, 0.0]
    f.setContinuousStates(doubles(x), N_STATES)
    f.setTime(0.003)
    dx = doubles([0.0] * N_STATES)
    f.getDerivatives(dx, N_STATES)
    a = np.array(PLANT_A)
    b = np.array([PLANT.variable(f"B[{i}]").start for i in range(1, 5)])
    expected = a @ np.array(x[:4]) + b * 0.0  # u = 0 (its start value)
    np.testing.assert_allclose(list(dx)[:3], expected[:3], rtol=1e-15, atol=1e-15)
    assert f.getReal([vr["der(z)"]]) == [dx[3]] and f.getReal([vr["z"]]) == [20.0]
    state = f.getFMUstate()
    f.setContinuousStates(doubles([0.0] * N_STATES), N_STATES)
    f.setFMUstate(state)
    again = doubles([0.0] * N_STATES)
    f.getDerivatives(again, N_STATES)
    assert list(again) == list(dx)
    f.freeFMUstate(state)


PLANT_A = [[PLANT.variable(f"A[{i},{j}]").start for j in range(1, 5)] for i in range(1, 5)]


def test_a_declaration_names_real_continuous_states_and_derivatives():
    from dataclasses import replace

    with pytest.raises(ValueError, match="state 'seed' is not a continuous Real"):
        replace(PLANT, states=(("seed", "der(w)"),))
    with pytest.raises(ValueError, match="derivative 'theta' is not a continuous Real local"):
        replace(PLANT, states=(("w", "theta"),))
    with pytest.raises(ValueError, match="appears twice"):
        replace(PLANT, states=(("w", "der(w)"), ("w", "der(q)")))
    with pytest.raises(ValueError, match="feedthrough 'd'"):
        replace(PLANT, feedthrough=(("d", ("sigma_w",)),))
    assert replace(PLANT, states=(), feedthrough=()).guid != PLANT.guid  # the states are interface
