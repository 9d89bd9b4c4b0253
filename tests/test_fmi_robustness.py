"""Bad input to the controller FMU: every case returns an error status with a log message
that names the cause, and the process lives on. FMI 2.0 puts an instance that returned
fmi2Error into its error state, from which fmi2Reset (or fmi2SetFMUstate) recovers it."""

import ctypes
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2CoSimulation
from fmu_driver import Slave, refused, run_controller


@pytest.fixture
def slave(controller_dir, controller_md):
    s = Slave(str(controller_dir), controller_md)
    yield s
    s.free()


def initialised(s, stop=10.0, **params):
    s.set(**params)
    s.fmu.setupExperiment(startTime=0.0, stopTime=stop)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()
    return s


def test_calls_out_of_sequence_are_refused(slave):
    refused(slave, lambda: slave.fmu.doStep(0.0, 0.01), "fmi2DoStep", "not allowed", "instantiated")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.exitInitializationMode(), "fmi2ExitInitializationMode", "instantiated")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.getReal([2]), "fmi2GetReal", "not allowed")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.terminate(), "fmi2Terminate")
    slave.fmu.reset()
    slave.fmu.enterInitializationMode()
    refused(slave, lambda: slave.fmu.enterInitializationMode(), "initialization mode")
    slave.fmu.reset()
    slave.fmu.enterInitializationMode()
    refused(slave, lambda: slave.fmu.setupExperiment(startTime=0.0), "fmi2SetupExperiment")


def test_an_error_state_holds_until_reset_and_reset_restores_a_clean_instance(slave, controller_dir, controller_md):
    initialised(slave)
    refused(slave, lambda: slave.fmu.doStep(5.0, 0.01), "currentCommunicationPoint")
    refused(slave, lambda: slave.fmu.doStep(0.0, 0.01), "state 'error'")
    (u,) = slave.get("u")  # getters stay allowed in the error state, and answer a number
    assert np.isfinite(u) and slave.fmu.getReal([slave.vr["u"]])[0] == u
    slave.fmu.reset()
    initialised(slave, stop=1.0)
    z = np.linspace(0, 3, 100)
    vrs = [slave.vr["z_ref"], slave.vr["z"]]
    out = []
    for i in range(100):
        slave.fmu.setReal(vrs, [20.0, z[i]])
        slave.fmu.doStep(i * 0.01, 0.01)
        out.append(slave.get("u")[0])
    fresh = run_controller(controller_dir, controller_md, 20.0, z, stop=1.0)
    np.testing.assert_array_equal(out, fresh["u"])


def test_null_and_bad_arguments(slave):
    f = slave.fmu

    def fresh():
        f.reset()
        return initialised(slave).fmu.component

    c = fresh()
    refused(slave, lambda: f.fmi2GetReal(c, None, 1, None), "vr is NULL")
    c = fresh()
    vr = (ctypes.c_uint * 1)(0)
    refused(slave, lambda: f.fmi2SetReal(c, vr, 1, None), "value is NULL")
    c = fresh()
    refused(slave, lambda: f.fmi2GetFMUstate(c, None), "FMUstate is NULL")
    c = fresh()
    refused(slave, lambda: f.fmi2SerializedFMUstateSize(c, None, None), "NULL")
    c = fresh()
    refused(slave, lambda: f.fmi2SetFMUstate(c, None), "FMUstate is NULL")
    c = fresh()
    refused(slave, lambda: f.fmi2SetDebugLogging(c, 1, 2, None), "categories is NULL")
    fresh()
    refused(slave, lambda: f.setDebugLogging(True, ["logNoSuchThing"]), "unknown log category 'logNoSuchThing'")
    for fn, args in (("fmi2DoStep", (None, 0.0, 0.01, 1)), ("fmi2Reset", (None,)),
                     ("fmi2GetReal", (None, None, 0, None))):
        with pytest.raises(FMICallException):  # no instance at all: an error, no crash
            getattr(f, fn)(*args)
    f.fmi2FreeInstance(None)  # a no-op


def test_unknown_references_types_and_causalities(slave):
    refused(slave, lambda: slave.fmu.setReal([999], [1.0]), "unknown value reference 999")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.setInteger([slave.vr["k"]], [1]), "'k'", "Real", "not a Integer")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.setReal([slave.vr["u"]], [1.0]), "'u' is an output")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.setString([0], ["x"]), "no String variables")
    slave.fmu.reset()
    initialised(slave)
    refused(slave, lambda: slave.fmu.setReal([slave.vr["alpha3"]], [0.9]), "'alpha3' is a fixed parameter", "fmi2Reset")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_are_refused_and_change_nothing(slave, bad):
    initialised(slave)
    before = slave.get("z")[0]
    refused(slave, lambda: slave.fmu.setReal([slave.vr["z_ref"], slave.vr["z"]], [10.0, bad]), "'z'", "not a finite")
    # the whole call was refused: z_ref was not written either
    assert slave.get("z_ref", "z") == [0.0, before]


@pytest.mark.parametrize("name,value,domain", [
    ("alpha1", 2.000001, "[0, 2]"), ("alpha3", -1e-9, "[0, 2]"), ("alpha_siflc", -0.5, "[0, 2]"),
    ("D_PWM", 100.5, "[0, 100]"), ("k", -1e-12, "[0, inf]"), ("T_PWM", 0.0, "[0.0001, inf]"),
    ("memory", -1.0, "[0, inf]"), ("h", 0.0, "[0.0001, 1]"), ("h", 1.5, "[0.0001, 1]"),
    ("d_range", 0.0, "[0.001, inf]"),
])
def test_out_of_domain_parameters_are_refused(slave, name, value, domain):
    refused(slave, lambda: slave.set(**{name: value}), f"'{name}'", "outside its domain", domain)


def test_integer_parameter_out_of_range(slave):
    refused(slave, lambda: slave.set(mode=2), "'mode'", "[0, 1]")


@pytest.mark.parametrize("params,words", [
    ({"x_e": 0.05}, ("x_e = 0.05", "x_p")),
    ({"a1": 12.0}, ("a1 = 12", "b = 10.1324")),
    ({"a2": 11.0}, ("a2 = 11",)),
    ({"tau": 0.001}, ("tau = 0.001", "sample period")),
    ({"memory": 0.001}, ("memory = 0.001",)),
    ({"memory": 1e6}, ("more than",)),
])
def test_inconsistent_parameters_are_refused_at_initialisation(slave, params, words):
    slave.set(**params)
    slave.fmu.setupExperiment(startTime=0.0, stopTime=10.0)
    slave.fmu.enterInitializationMode()
    refused(slave, lambda: slave.fmu.exitInitializationMode(), "fmi2ExitInitializationMode", *words)


def test_full_memory_needs_a_stop_time(slave):
    slave.set(memory=0.0)
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    refused(slave, lambda: slave.fmu.exitInitializationMode(), "full memory", "stop time")


def test_bad_steps(slave):
    initialised(slave, stop=1.0)
    refused(slave, lambda: slave.fmu.doStep(0.0, 0.0), "communicationStepSize = 0 must be > 0")
    slave.fmu.reset()
    initialised(slave, stop=1.0)
    refused(slave, lambda: slave.fmu.doStep(0.0, -0.01), "must be > 0")
    slave.fmu.reset()
    initialised(slave, stop=1.0)
    refused(slave, lambda: slave.fmu.doStep(math.nan, 0.01), "currentCommunicationPoint")
    slave.fmu.reset()
    initialised(slave, stop=0.015)
    slave.fmu.doStep(0.0, 0.01)
    refused(slave, lambda: slave.fmu.doStep(0.01, 0.01), "past the stop time")


def test_a_pwm_too_fast_for_the_sample_period_is_a_warning(slave):
    slave.set(h=0.1)  # the high phase is 0.2 s * 33.32 % = 0.067 s
    slave.fmu.setupExperiment(startTime=0.0, stopTime=10.0)
    slave.fmu.enterInitializationMode()
    assert slave.fmu.fmi2ExitInitializationMode(slave.fmu.component) == 1  # fmi2Warning
    assert any("PWM high phase" in m for _, _, m in slave.messages)


@pytest.mark.parametrize("name,kind,guid,words", [
    (b"c", fmi2CoSimulation, b"{bad}", "GUID {bad} does not match"),
    (b"c", 0, None, "co-simulation only"),
    (b"", fmi2CoSimulation, None, "instanceName is missing or empty"),
    (None, fmi2CoSimulation, None, "instanceName is missing"),
    (b"c", fmi2CoSimulation, b"", "GUID  does not match"),
])
def test_instantiate_refuses_bad_arguments_with_a_message(slave, name, kind, guid, words):
    guid = slave.md.guid.encode() if guid is None else guid
    c = slave.fmu.fmi2Instantiate(name, kind, guid, b"", ctypes.byref(slave.callbacks), 0, 0)
    assert not c
    assert any(words in m for status, _, m in slave.messages if status == 3), slave.messages


def test_instantiate_without_callbacks_returns_null(slave):
    assert not slave.fmu.fmi2Instantiate(b"c", fmi2CoSimulation, slave.md.guid.encode(), b"", None, 0, 0)


def test_two_instances_with_different_parameters_step_independently(controller_dir, controller_md):
    z = 20 * (1 - np.exp(-0.1 * np.arange(400) * 0.01))
    pa = {"k": 1.5124, "b": 10.1324}
    pb = {"k": 3.0, "b": 14.0, "alpha3": 0.6}
    alone_a = run_controller(controller_dir, controller_md, 20.0, z, params=pa)["u"]
    alone_b = run_controller(controller_dir, controller_md, 20.0, z, params=pb)["u"]
    assert not np.array_equal(alone_a, alone_b)
    a, b = Slave(str(controller_dir), controller_md, "a"), Slave(str(controller_dir), controller_md, "b")
    try:
        for s, p in ((a, pa), (b, pb)):
            initialised(s, stop=4.0, **p)
        ua, ub = [], []
        for i in range(400):  # interleaved, in one process
            for s, out in ((a, ua), (b, ub)):
                s.fmu.setReal([s.vr["z_ref"], s.vr["z"]], [20.0, z[i]])
                s.fmu.doStep(i * 0.01, 0.01)
                out.append(s.get("u")[0])
        np.testing.assert_array_equal(ua, alone_a)
        np.testing.assert_array_equal(ub, alone_b)
    finally:
        a.free()
        b.free()


def test_a_step_of_too_many_samples_is_refused_not_a_hang(slave):
    slave.fmu.setupExperiment(startTime=0.0)  # no stop time: nothing else bounds the step
    slave.fmu.enterInitializationMode()
    slave.fmu.exitInitializationMode()
    refused(slave, lambda: slave.fmu.doStep(0.0, 1e300), "fmi2DoStep", "more than the 100000000 one step may take")


def test_log_categories_switch_what_is_logged_but_never_errors(slave):
    f = initialised(slave).fmu
    before = len(slave.messages)
    f.doStep(0.0, 0.01)
    assert len(slave.messages) == before  # logging off: a good call says nothing
    f.setDebugLogging(True, ["logCalls"])
    f.doStep(0.01, 0.01)
    assert slave.messages[-1] == (0, "logCalls", "fmi2DoStep (state: step complete)")
    f.setDebugLogging(False, [])
    refused(slave, lambda: f.doStep(5.0, 0.01), "currentCommunicationPoint")  # errors: always
    assert slave.messages[-1][1] == "logStatusError"
