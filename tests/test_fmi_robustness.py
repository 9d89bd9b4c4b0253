"""Bad input to the FMUs of either FMI version, through fmpy: every case returns an error status
with a log message that names the cause, and the process lives on. An instance that returned
fmi2Error / fmi3Error is in its error state, from which fmi2Reset / fmi3Reset (or setting an FMU
state) recover it. The rules the two versions share are one test each, run on the controller
and the plant of both builds; what only one version has follows in its own section. The C-level
twin is tests/c/fmu_lifecycle.c (test_memory_safety.py)."""

import ctypes
import math
from dataclasses import replace

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation, fmi2ModelExchange
from fmpy.fmi3 import FMU3Slave
from fmu_driver import Slave, refused, run_controller

from vdsiflc.declarations import PLANT
from vdsiflc.fmu.builder import build_fmu
from vdsiflc.product_fmus import build_all

MODELS = ("vdsiflc_controller", "vdsiflc_plant", "uuv_depth_loop")  # the loop as one FMU: conftest.loop_fmus
VERSIONS = ("2.0", "3.0")
FIRST_OUTPUT = 2  # value reference 2 in every build: u of the controller, w of the plant, a parameter of the loop

# The shipped FMUs declare scalars only (OMSimulator reads no FMI 3.0 arrays); the wrapper's
# array support is held by a plant built with A and B as arrays.
PLANT_WITH_ARRAYS = replace(PLANT, arrays=(("A", "state matrix"), ("B", "input matrix")))


class Fmi2(Slave):
    """fmu_driver's FMI 2.0 Slave, with what the version-neutral tests ask of an instance."""

    version, fmi, real = "2.0", "fmi2", "Real"
    good_step = None  # what fmpy's doStep returns for fmi2OK (an error status raises)
    step_state = "step complete"  # the state logCalls names after a good step

    def initialised(self, stop=10.0, **params):
        self.fmu.reset()
        self.set(**params)
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def reals(self, vrs):
        return self.fmu.getReal(vrs)

    def instantiate(self, name=b"c", guid=None, kind="co-simulation"):
        """A second instance, made with the C call and this one's logger; NULL if refused."""
        guid = self.md.guid.encode() if guid is None else guid
        kind = fmi2CoSimulation if kind == "co-simulation" else fmi2ModelExchange
        return self.fmu.fmi2Instantiate(name, kind, guid, b"", ctypes.byref(self.callbacks), 0, 0)


class Fmi3:
    """An FMI 3.0 co-simulation instance through fmpy's FMU3Slave, its messages kept."""

    version, fmi, real = "3.0", "fmi3", "Float64"
    good_step = (False, False, False, 0.01)  # eventHandlingNeeded, terminate, earlyReturn, lastSuccessfulTime
    step_state = "step mode"

    def __init__(self, fmu, tmp):
        self.dir = extract(str(fmu), str(tmp))
        self.md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="hostile")
        self.fmu.instantiate(logMessage=lambda env, status, cat, msg:
                             self.messages.append((status, cat.decode(), msg.decode())))

    def initialised(self, stop=10.0):
        self.fmu.reset()
        self.fmu.enterInitializationMode(startTime=0.0, stopTime=stop)
        self.fmu.exitInitializationMode()
        return self

    def reals(self, vrs):
        return self.fmu.getFloat64(vrs)

    def instantiate(self, name=b"x", guid=None, kind="co-simulation", event_mode=False):
        guid = self.md.guid.encode() if guid is None else guid
        if kind == "model exchange":
            return self.fmu.fmi3InstantiateModelExchange(name, guid, b"", False, False, None, self.fmu.logMessage)
        return self.fmu.fmi3InstantiateCoSimulation(name, guid, b"", False, False, event_mode, False, None, 0, None,
                                                    self.fmu.logMessage, self.fmu.intermediateUpdate)

    def free(self):
        self.fmu.freeInstance()


def instance_id(param) -> str:
    version, model = param
    return f"fmi{version[0]}-{model.removeprefix('vdsiflc_')}"


@pytest.fixture(params=[(v, m) for v in VERSIONS for m in MODELS], ids=instance_id)
def instance(request, tmp_path):
    """A fresh instance of one model in one FMI version (a test may narrow the pairs with on())."""
    version, model = request.param
    short = model.removeprefix("vdsiflc_").removeprefix("uuv_depth_")
    if version == "2.0":
        s = Fmi2(str(request.getfixturevalue(f"{short}_dir")), request.getfixturevalue(f"{short}_md"), "hostile")
    elif short == "loop":
        s = Fmi3(request.getfixturevalue("loop_fmus")[3], tmp_path)
    else:
        s = Fmi3(build_all(fmi_version=3)[model], tmp_path)
    yield s
    s.free()


def on(*params):
    """Run a test on these (FMI version, model) instances only."""
    return pytest.mark.parametrize("instance", params, indirect=True, ids=instance_id)


FMI3_ONLY = on(*[("3.0", m) for m in MODELS])


# ---------------------------------------------------------------- rules of both versions


def test_calls_out_of_sequence_are_refused(instance):
    s, f, fmi = instance, instance.fmu, instance.fmi
    refused(s, lambda: f.doStep(0.0, 0.01), f"{fmi}DoStep", "not allowed", "instantiated")
    f.reset()
    refused(s, f.exitInitializationMode, f"{fmi}ExitInitializationMode", "instantiated")
    f.reset()
    refused(s, lambda: s.reals([FIRST_OUTPUT]), f"{fmi}Get{s.real}", "not allowed")
    f.reset()
    refused(s, f.terminate, f"{fmi}Terminate")
    f.reset()
    f.enterInitializationMode()
    refused(s, f.enterInitializationMode, "initialization mode")


def test_an_error_state_holds_until_reset(instance):
    s = instance.initialised()
    refused(s, lambda: s.fmu.doStep(5.0, 0.01), "currentCommunicationPoint")
    refused(s, lambda: s.fmu.doStep(0.0, 0.01), "state 'error'")
    (x,) = s.reals([FIRST_OUTPUT])  # getters stay allowed in the error state, and answer a number
    assert np.isfinite(x) and s.reals([FIRST_OUTPUT]) == [x]
    s.initialised()  # reset, then a new experiment: its first step is good
    assert s.fmu.doStep(0.0, 0.01) == s.good_step


def null_arguments(s) -> list:
    """The version's C calls with a NULL where a pointer is needed (and FMI 3.0's directional
    derivative, which it does not provide), each with the words of its message."""
    f, c = s.fmu, s.fmu.component
    if s.version == "2.0":
        vr = (ctypes.c_uint * 1)(0)
        return [(lambda: f.fmi2GetReal(c, None, 1, None), "vr is NULL"),
                (lambda: f.fmi2SetReal(c, vr, 1, None), "value is NULL"),
                (lambda: f.fmi2GetFMUstate(c, None), "FMUstate is NULL"),
                (lambda: f.fmi2SerializedFMUstateSize(c, None, None), "NULL"),
                (lambda: f.fmi2SetFMUstate(c, None), "FMUstate is NULL"),
                (lambda: f.fmi2SetDebugLogging(c, 1, 2, None), "categories is NULL")]
    return [(lambda: f.fmi3SetFloat64(c, None, 1, None, 1), "valueReferences is NULL"),
            (lambda: f.fmi3GetFMUState(c, None), "FMUState is NULL"),
            (lambda: f.fmi3SetDebugLogging(c, True, 1, None), "categories is NULL"),
            (lambda: f.fmi3DoStep(c, 0.0, 0.01, True, None, None, None, None), "out-argument"),
            (lambda: f.getDirectionalDerivative([FIRST_OUTPUT], [0], [1.0]), "providesDirectionalDerivatives = false")]


def without_an_instance(s) -> list:
    """The version's calls with no instance at all: NULL where the instance goes."""
    f = s.fmu
    if s.version == "2.0":
        return [lambda: f.fmi2DoStep(None, 0.0, 0.01, 1), lambda: f.fmi2Reset(None),
                lambda: f.fmi2GetReal(None, None, 0, None)]
    return [lambda: f.fmi3DoStep(None, 0.0, 0.01, True, None, None, None, None), lambda: f.fmi3Reset(None),
            lambda: f.fmi3GetFloat64(None, None, 0, None, 0)]


def test_null_and_bad_arguments_are_errors_with_a_message(instance):
    s = instance
    for call, words in null_arguments(s):
        s.initialised()  # each on a clean, initialised instance: the refusal is the argument's
        refused(s, call, words)
    s.initialised()
    refused(s, lambda: s.fmu.setDebugLogging(True, ["logNoSuchThing"]), "unknown log category 'logNoSuchThing'")
    for call in without_an_instance(s):
        with pytest.raises(FMICallException) as info:  # an error, no crash
            call()
        assert info.value.status == 3
    getattr(s.fmu, f"{s.fmi}FreeInstance")(None)  # a no-op


REFUSED_INSTANTIATIONS = [  # (FMI version, case, how the call differs from a good one, words of the message)
    ("2.0", "wrong-guid", {"guid": b"{bad}"}, "GUID {bad} does not match"),
    ("2.0", "model-exchange", {"kind": "model exchange"}, "co-simulation only"),  # the plant has it (FMI 2.0)
    ("2.0", "empty-name", {"name": b""}, "instanceName is missing or empty"),
    ("2.0", "no-name", {"name": None}, "instanceName is missing"),
    ("2.0", "empty-guid", {"guid": b""}, "GUID  does not match"),
    ("3.0", "wrong-token", {"guid": b"{not-it}"}, "does not match"),
    ("3.0", "event-mode", {"event_mode": True}, "no event mode"),
    ("3.0", "model-exchange", {"kind": "model exchange"}, "co-simulation only"),
]


@pytest.mark.parametrize("instance,change,words", [
    pytest.param((v, m), change, words, id=f"{instance_id((v, m))}-{case}")
    for v, case, change, words in REFUSED_INSTANTIATIONS for m in MODELS
    if not (v == "2.0" and case == "model-exchange" and m == "vdsiflc_plant")], indirect=["instance"])
def test_instantiation_refusals_are_logged(instance, change, words):
    assert not instance.instantiate(**change)
    assert any(words in m for status, _, m in instance.messages if status == 3), instance.messages


def test_log_categories_switch_what_is_logged_but_never_errors(instance):
    s = instance.initialised()
    f = s.fmu
    before = len(s.messages)
    f.doStep(0.0, 0.01)
    assert len(s.messages) == before  # logging off: a good call says nothing
    f.setDebugLogging(True, ["logCalls"])
    f.doStep(0.01, 0.01)
    assert s.messages[-1] == (0, "logCalls", f"{s.fmi}DoStep (state: {s.step_state})")
    f.setDebugLogging(False, [])
    refused(s, lambda: f.doStep(5.0, 0.01), "currentCommunicationPoint")  # errors: always
    assert s.messages[-1][1] == "logStatusError"


# ---------------------------------------------------------------- FMI 2.0 only: the controller


@pytest.fixture
def slave(controller_dir, controller_md):
    s = Fmi2(str(controller_dir), controller_md)
    yield s
    s.free()


def test_setup_experiment_is_refused_in_initialisation_mode(slave):
    slave.fmu.enterInitializationMode()
    refused(slave, lambda: slave.fmu.setupExperiment(startTime=0.0), "fmi2SetupExperiment")


def test_reset_after_an_error_gives_what_a_fresh_instance_gives(slave, controller_dir, controller_md):
    slave.initialised()
    refused(slave, lambda: slave.fmu.doStep(5.0, 0.01), "currentCommunicationPoint")
    slave.initialised(stop=1.0)  # fmi2Reset, then the experiment of a fresh run
    z = np.linspace(0, 3, 100)
    vrs = [slave.vr["z_ref"], slave.vr["z"]]
    out = []
    for i in range(100):
        slave.fmu.setReal(vrs, [20.0, z[i]])
        slave.fmu.doStep(i * 0.01, 0.01)
        out.append(slave.get("u")[0])
    fresh = run_controller(controller_dir, controller_md, 20.0, z, stop=1.0)
    np.testing.assert_array_equal(out, fresh["u"])


def test_unknown_references_types_and_causalities(slave):
    refused(slave, lambda: slave.fmu.setReal([999], [1.0]), "unknown value reference 999")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.setInteger([slave.vr["k"]], [1]), "'k'", "Real", "not a Integer")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.setReal([slave.vr["u"]], [1.0]), "'u' is an output")
    slave.fmu.reset()
    refused(slave, lambda: slave.fmu.setString([0], ["x"]), "no String variables")
    slave.initialised()
    refused(slave, lambda: slave.fmu.setReal([slave.vr["alpha3"]], [0.9]), "'alpha3' is a fixed parameter", "fmi2Reset")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_are_refused_and_change_nothing(slave, bad):
    slave.initialised()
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
    slave.initialised(stop=1.0)
    refused(slave, lambda: slave.fmu.doStep(0.0, 0.0), "communicationStepSize = 0 must be > 0")
    slave.initialised(stop=1.0)
    refused(slave, lambda: slave.fmu.doStep(0.0, -0.01), "must be > 0")
    slave.initialised(stop=1.0)
    refused(slave, lambda: slave.fmu.doStep(math.nan, 0.01), "currentCommunicationPoint")
    slave.initialised(stop=0.015)
    slave.fmu.doStep(0.0, 0.01)
    refused(slave, lambda: slave.fmu.doStep(0.01, 0.01), "past the stop time")


def test_a_pwm_too_fast_for_the_sample_period_is_a_warning(slave):
    slave.set(h=0.1)  # the high phase is 0.2 s * 33.32 % = 0.067 s
    slave.fmu.setupExperiment(startTime=0.0, stopTime=10.0)
    slave.fmu.enterInitializationMode()
    assert slave.fmu.fmi2ExitInitializationMode(slave.fmu.component) == 1  # fmi2Warning
    assert any("PWM high phase" in m for _, _, m in slave.messages)


def test_instantiate_without_callbacks_returns_null(slave):
    assert not slave.fmu.fmi2Instantiate(b"c", fmi2CoSimulation, slave.md.guid.encode(), b"", None, 0, 0)


def test_two_instances_with_different_parameters_step_independently(controller_dir, controller_md):
    z = 20 * (1 - np.exp(-0.1 * np.arange(400) * 0.01))
    pa = {"k": 1.5124, "b": 10.1324}
    pb = {"k": 3.0, "b": 14.0, "alpha3": 0.6}
    alone_a = run_controller(controller_dir, controller_md, 20.0, z, params=pa)["u"]
    alone_b = run_controller(controller_dir, controller_md, 20.0, z, params=pb)["u"]
    assert not np.array_equal(alone_a, alone_b)
    a, b = Fmi2(str(controller_dir), controller_md, "a"), Fmi2(str(controller_dir), controller_md, "b")
    try:
        for s, p in ((a, pa), (b, pb)):
            s.initialised(stop=4.0, **p)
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


# ---------------------------------------------------------------- FMI 3.0 only


@FMI3_ONLY
def test_modes_a_co_simulation_fmu_lacks_and_steps_after_terminate_are_refused(instance):
    s, f = instance, instance.fmu
    s.initialised()
    refused(s, f.enterStepMode, "hasEventMode = false")  # already in step mode
    s.initialised()
    refused(s, f.enterEventMode, "hasEventMode = false")
    s.initialised()
    f.terminate()
    refused(s, lambda: f.doStep(0.0, 0.01), "terminated")


@on(("3.0", "vdsiflc_plant"))
def test_values_are_checked_against_type_domain_and_permission(instance):
    plant, f, vr = instance, instance.fmu, instance.vr
    f.reset()
    refused(plant, lambda: f.setFloat64([vr["strong"]], [math.nan]), "'strong'", "not a finite number")
    f.reset()
    refused(plant, lambda: f.setFloat64([vr["strong"]], [1.5]), "'strong' = 1.5", "outside its domain [0, 1]")
    f.reset()
    refused(plant, lambda: f.setFloat64([vr["h_int"]], [math.inf]), "'h_int'")
    f.reset()
    refused(plant, lambda: f.setFloat64([vr["z"]], [1.0]), "'z' is an output")
    f.reset()
    refused(plant, lambda: f.setInt32([vr["u"]], [1]), "'u', a Float64, not a Int32")
    f.reset()
    refused(plant, lambda: f.setFloat32([vr["u"]], [1.0]), "not a Float32")
    f.reset()
    refused(plant, lambda: f.setInt32([vr["seed"]], [-1]), "'seed' = -1")
    f.reset()
    refused(plant, lambda: f.setFloat64([999], [1.0]), "unknown value reference 999")
    plant.initialised()
    refused(plant, lambda: f.setFloat64([vr["h_int"]], [0.01]), "fixed parameter", "fmi3Reset")
    plant.initialised()
    refused(plant, lambda: f.setFloat64([vr["time"]], [1.0]), "'time' is the independent variable")
    plant.initialised()
    f.doStep(0.0, 0.25)
    assert f.getFloat64([vr["time"]]) == [0.25]


@pytest.fixture(scope="module")
def array_plant_fmu(tmp_path_factory):
    return build_fmu(PLANT_WITH_ARRAYS, tmp_path_factory.mktemp("array-plant"), fmi_version=3)


def test_arrays_are_read_and_written_whole(array_plant_fmu, tmp_path):
    plant = Fmi3(array_plant_fmu, tmp_path)
    f, vr = plant.fmu, plant.vr
    try:
        assert [d for v in plant.md.modelVariables if v.name == "A" for d in v.dimensions]  # an array variable
        f.reset()
        a = [float(k) for k in range(16)]
        f.setFloat64([vr["A"], vr["B"]], a + [1.0, 2.0, 3.0, 4.0])
        f.enterInitializationMode(startTime=0.0, stopTime=1.0)
        assert f.getFloat64([vr["A"]], nValues=16) == a
        assert f.getFloat64([vr["B"], vr["u"]], nValues=5) == [1.0, 2.0, 3.0, 4.0, 0.0]
        f.reset()
        refused(plant, lambda: f.setFloat64([vr["A"]], a[:15]), "nValues = 15", "address 16 values")
        f.reset()
        refused(plant, lambda: f.setFloat64([vr["A"] + 1], [1.0]), f"unknown value reference {vr['A'] + 1}")
        f.reset()
        f.setFloat64([vr["A"]], a)
        refused(plant, lambda: f.setFloat64([vr["A"]], [-1.0] * 15 + [math.nan]), "'A[4,4]'", "not a finite number")
        assert f.getFloat64([vr["A"]], nValues=16) == a  # (in the error state) a refused call changed nothing
    finally:
        plant.free()


@on(("3.0", "vdsiflc_plant"))
def test_booleans_and_integers(instance):
    f, vr = instance.fmu, instance.vr
    f.reset()
    f.setBoolean([vr["waves"]], [False])
    f.setInt32([vr["seed"]], [7])
    f.enterInitializationMode()
    assert f.getBoolean([vr["waves"]]) == [False] and f.getInt32([vr["seed"]]) == [7]


def test_a_state_of_the_fmi2_build_or_a_corrupt_one_is_refused(tmp_path):
    s3 = Fmi3(build_all(fmi_version=3)["vdsiflc_controller"], tmp_path / "3")
    d2 = extract(str(build_all()["vdsiflc_controller"]), str(tmp_path / "2"))
    md2 = read_model_description(d2)
    s2 = FMU2Slave(guid=md2.guid, unzipDirectory=d2, modelIdentifier=md2.coSimulation.modelIdentifier,
                   instanceName="fmi2")
    s2.instantiate()
    try:
        s2.setupExperiment(startTime=0.0, stopTime=10.0)
        s2.enterInitializationMode()
        s2.exitInitializationMode()
        blob2 = s2.serializeFMUstate(s2.getFMUstate())
        s3.initialised()
        refused(s3, lambda: s3.fmu.deserializeFMUState(blob2), "belongs to another FMU")
        s3.initialised()
        for _ in range(10):
            s3.fmu.doStep(s3.fmu.getFloat64([s3.vr["time"]])[0], 0.01)
        good = s3.fmu.serializeFMUState(s3.fmu.getFMUState())
        bad = bytearray(good)
        bad[-3] ^= 0x40
        refused(s3, lambda: s3.fmu.deserializeFMUState(bytes(bad)), "checksum")
        state = s3.fmu.deserializeFMUState(good)
        s3.fmu.setFMUState(state)  # recovers the error state
        assert s3.fmu.getFloat64([s3.vr["time"]]) == [pytest.approx(0.1)]
        s3.fmu.freeFMUState(state)
    finally:
        s2.freeInstance()
        s3.free()
