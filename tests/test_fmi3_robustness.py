"""Bad input to the FMI 3.0 FMUs, through fmpy's FMU3Slave: every case returns fmi3Error with
a log message that names the cause, the instance enters the error state (fmi3Reset or
fmi3SetFMUState recover it) and the process lives on. The C-level twin is
tests/c/fmu3_lifecycle.c (test_memory_safety.py)."""

import ctypes
import math
from dataclasses import replace

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmu_driver import refused

from vdsiflc.declarations import PLANT
from vdsiflc.fmu.builder import build_fmu
from vdsiflc.fmus import build_all

# The shipped FMUs declare scalars only (OMSimulator reads no FMI 3.0 arrays); the wrapper's
# array support is held by a plant built with A and B as arrays.
PLANT_WITH_ARRAYS = replace(PLANT, arrays=(("A", "state matrix"), ("B", "input matrix")))


class Slave3:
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


@pytest.fixture(params=["vdsiflc_controller", "vdsiflc_plant"])
def slave(request, tmp_path):
    s = Slave3(build_all(fmi_version=3)[request.param], tmp_path)
    yield s
    s.fmu.freeInstance()


@pytest.fixture
def plant(tmp_path):
    s = Slave3(build_all(fmi_version=3)["vdsiflc_plant"], tmp_path)
    yield s
    s.fmu.freeInstance()


def test_calls_out_of_sequence_are_refused(slave):
    f = slave.fmu
    refused(slave, lambda: f.doStep(0.0, 0.01), "fmi3DoStep", "not allowed", "instantiated")
    f.reset()
    refused(slave, lambda: f.exitInitializationMode(), "fmi3ExitInitializationMode", "instantiated")
    f.reset()
    refused(slave, lambda: f.getFloat64([2]), "fmi3GetFloat64", "not allowed")
    f.reset()
    refused(slave, lambda: f.terminate(), "fmi3Terminate")
    f.reset()
    f.enterInitializationMode()
    refused(slave, lambda: f.enterInitializationMode(), "initialization mode")
    f.reset()
    slave.initialised()
    refused(slave, lambda: f.enterStepMode(), "hasEventMode = false")  # already in step mode
    slave.initialised()
    refused(slave, lambda: f.enterEventMode(), "hasEventMode = false")
    slave.initialised()
    f.terminate()
    refused(slave, lambda: f.doStep(0.0, 0.01), "terminated")


def test_an_error_state_holds_until_reset(slave):
    f = slave.initialised().fmu
    refused(slave, lambda: f.doStep(5.0, 0.01), "currentCommunicationPoint")
    refused(slave, lambda: f.doStep(0.0, 0.01), "state 'error'")
    assert len(f.getFloat64([2])) == 1  # getters stay allowed in the error state
    slave.initialised()
    assert f.doStep(0.0, 0.01) == (False, False, False, 0.01)  # eventHandlingNeeded, terminate, early, last


def test_values_are_checked_against_type_domain_and_permission(plant):
    f, vr = plant.fmu, plant.vr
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
    plant = Slave3(array_plant_fmu, tmp_path)
    f, vr = plant.fmu, plant.vr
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


def test_booleans_and_integers(plant):
    f, vr = plant.fmu, plant.vr
    f.reset()
    f.setBoolean([vr["waves"]], [False])
    f.setInt32([vr["seed"]], [7])
    f.enterInitializationMode()
    assert f.getBoolean([vr["waves"]]) == [False] and f.getInt32([vr["seed"]]) == [7]


def test_null_and_bad_arguments(slave):
    f, lib, c = slave.fmu, slave.fmu.dll, ctypes.c_void_p(slave.fmu.component)
    f.reset()
    assert lib.fmi3SetFloat64(c, None, ctypes.c_size_t(1), None, ctypes.c_size_t(1)) == 3
    assert "valueReferences is NULL" in slave.messages[-1][2]
    f.reset()
    assert lib.fmi3GetFMUState(c, None) == 3
    f.reset()
    assert lib.fmi3SetDebugLogging(c, ctypes.c_bool(True), ctypes.c_size_t(1), None) == 3
    f.reset()
    refused(slave, lambda: f.setDebugLogging(True, ["logNothing"]), "unknown log category 'logNothing'")
    slave.initialised()
    t = ctypes.c_double(0.0)
    assert lib.fmi3DoStep(c, t, ctypes.c_double(0.01), ctypes.c_bool(True), None, None, None, None) == 3
    assert "out-argument" in slave.messages[-1][2]
    assert lib.fmi3DoStep(None, t, ctypes.c_double(0.01), ctypes.c_bool(True), None, None, None, None) == 3
    f.reset()
    refused(slave, lambda: f.getDirectionalDerivative([2], [0], [1.0]), "providesDirectionalDerivatives = false")


def test_instantiation_refusals_are_logged(slave):
    log = []
    cb = type(slave.fmu.logMessage)(lambda env, status, cat, msg: log.append(msg.decode()))
    cosim, model_exchange = slave.fmu.dll["fmi3InstantiateCoSimulation"], slave.fmu.dll["fmi3InstantiateModelExchange"]
    cosim.restype = model_exchange.restype = ctypes.c_void_p  # fresh function pointers: no argtypes

    def instantiate(token, event_mode=False):
        return cosim(b"x", token, b"", ctypes.c_bool(False), ctypes.c_bool(False),
                                               ctypes.c_bool(event_mode), ctypes.c_bool(False), None,
                                               ctypes.c_size_t(0), None, cb, None)

    assert instantiate(b"{not-it}") is None and "does not match" in log[-1]
    assert instantiate(slave.md.guid.encode(), event_mode=True) is None and "no event mode" in log[-1]
    assert model_exchange(b"x", slave.md.guid.encode(), b"", ctypes.c_bool(False),
                                            ctypes.c_bool(False), None, cb) is None
    assert "co-simulation only" in log[-1]


def test_a_state_of_the_fmi2_build_or_a_corrupt_one_is_refused(tmp_path):
    s3 = Slave3(build_all(fmi_version=3)["vdsiflc_controller"], tmp_path / "3")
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
        s3.fmu.freeInstance()


def test_log_categories_switch_what_is_logged_but_never_errors(slave):
    f = slave.initialised().fmu
    before = len(slave.messages)
    f.doStep(0.0, 0.01)
    assert len(slave.messages) == before  # logging off: a good call says nothing
    f.setDebugLogging(True, ["logCalls"])
    f.doStep(0.01, 0.01)
    assert slave.messages[-1] == (0, "logCalls", "fmi3DoStep (state: step mode)")
    f.setDebugLogging(False, [])
    refused(slave, lambda: f.doStep(5.0, 0.01), "currentCommunicationPoint")  # errors: always
