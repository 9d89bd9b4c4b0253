"""FMU state of the controller: get/set and serialise/deserialise round-trip exactly, and a
corrupt or foreign blob is refused with a message, never used."""

import struct

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import Slave

HEADER = 4 + 4 + 40 + 8 + 8  # magic, version, GUID, payload length, checksum


def fnv1a(data: bytes) -> int:
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def reseal(blob: bytearray) -> bytes:
    """Recompute the checksum of an edited blob: a forgery the checksum cannot catch."""
    blob[HEADER - 8:HEADER] = struct.pack("<Q", fnv1a(bytes(blob[HEADER:])))
    return bytes(blob)


Z = 20 * (1 - np.exp(-0.08 * np.arange(600) * 0.01)) + 0.3 * np.sin(np.arange(600) * 0.05)


def start(s, memory=2.0, fd_input=0):
    s.set(memory=memory, fd_input=fd_input)
    s.fmu.setupExperiment(startTime=0.0, stopTime=6.0)
    s.fmu.enterInitializationMode()
    s.fmu.exitInitializationMode()


def steps(s, first, last):
    out = []
    for i in range(first, last):
        s.fmu.setReal([s.vr["z_ref"], s.vr["z"]], [20.0, Z[i]])
        s.fmu.doStep(i * 0.01, 0.01)
        out.append(s.get("u", "frac_derivative", "alpha", "pwm", "scale"))
    return np.array(out)


@pytest.fixture
def pair(controller_dir, controller_md):
    a, b = Slave(str(controller_dir), controller_md, "a"), Slave(str(controller_dir), controller_md, "b")
    yield a, b
    a.free()
    b.free()


@pytest.mark.parametrize("memory", [2.0, 0.0])
def test_get_and_set_state_round_trip_exactly(pair, memory):
    a, _ = pair
    start(a, memory)
    steps(a, 0, 250)  # past the 2 s window: the ring buffer has wrapped
    state = a.fmu.getFMUstate()
    first = steps(a, 250, 450)
    a.fmu.setFMUstate(state)
    again = steps(a, 250, 450)
    np.testing.assert_array_equal(first, again)
    a.fmu.freeFMUstate(state)


@pytest.mark.parametrize("fd_input,memory", [(0, 2.0), (1, 2.0), (0, 10.0), (1, 10.0)])
def test_serialised_state_continues_bit_identically_in_another_instance(pair, fd_input, memory):
    """With fd_input = 1 the blob also carries the history of -z; with a 10 s window (1000
    samples) the states of the sum's exponential tail (gl_tail.h)."""
    a, b = pair
    start(a, memory, fd_input)
    steps(a, 0, 300)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    reference = steps(a, 300, 600)
    start(b, memory, fd_input)  # another instance, its own history
    steps(b, 0, 17)
    state = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(state)
    np.testing.assert_array_equal(steps(b, 300, 600), reference)


def test_a_state_saved_before_initialisation_restores_that_phase(pair):
    a, _ = pair
    a.set(k=2.5)
    early = a.fmu.getFMUstate()
    start(a)
    steps(a, 0, 10)
    a.fmu.setFMUstate(early)
    a.fmu.setupExperiment(startTime=0.0, stopTime=1.0)  # allowed again: back in 'instantiated'
    a.fmu.enterInitializationMode()
    a.set(z_ref=1.0)
    a.fmu.exitInitializationMode()
    # first sample of a unit step, order alpha1 = 1: D e = 1 / h, and k = 2.5 was restored
    assert a.get("d_fd")[0] == pytest.approx((1 / 0.01 + 2.5) / np.sqrt(1 + 2.5**2), rel=1e-12)


def corrupt_variants(blob: bytes):
    b = bytearray(blob)
    flipped = bytearray(blob)
    flipped[HEADER + 100] ^= 0x01
    wrong_magic = bytearray(blob)
    wrong_magic[0] ^= 0xFF
    wrong_version = bytearray(blob)
    wrong_version[4] = 99
    foreign = bytearray(blob)
    foreign[9:45] = b"00000000-0000-0000-0000-000000000000"
    return {
        "flipped byte": (bytes(flipped), "checksum mismatch"),
        "truncated": (bytes(b[:-8]), "header says"),
        "too short": (bytes(b[:20]), "too short"),
        "wrong magic": (bytes(wrong_magic), "bad magic"),
        "wrong version": (bytes(wrong_version), "format version 99"),
        "foreign GUID": (bytes(foreign), "belongs to another FMU"),
        "empty": (b"\0" * 64, "bad magic"),
    }


def test_corrupt_or_foreign_blobs_are_refused_and_lose_nothing(pair):
    a, b = pair
    start(a)
    steps(a, 0, 300)
    good_state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(good_state)
    reference = steps(a, 300, 400)
    for name, (bad, words) in corrupt_variants(blob).items():
        a.fmu.setFMUstate(good_state)
        n = len(a.messages)
        with pytest.raises(FMICallException):
            a.fmu.deSerializeFMUstate(bad)
        assert any(words in m for _, _, m in a.messages[n:]), (name, a.messages[n:])
        # the refused blob changed nothing: restoring the saved state goes on exactly
        a.fmu.setFMUstate(good_state)
        np.testing.assert_array_equal(steps(a, 300, 400), reference, err_msg=name)


def locate_plan(blob: bytes, ring_len: int) -> int:
    """Offset of the controller's (n_mem, ring_len, n_tau) triple, found by its known values."""
    needle = struct.pack("<QQQ", 200, ring_len, 100)
    at = blob.find(needle, HEADER)
    assert at > 0
    return at


@pytest.mark.parametrize("edit,words", [
    ("ring_len", "does not follow from its parameters"),
    ("nan_history", "non-finite"),
    ("bad_parameter", "invalid value"),
    ("state", "invalid instance state"),
])
def test_forged_blobs_with_a_valid_checksum_are_refused(pair, edit, words):
    a, _ = pair
    start(a)  # memory 2 s: n_mem = 200, tau 1 s: n_tau = 100, ring_len = 201
    steps(a, 0, 50)
    good = a.fmu.getFMUstate()
    blob = bytearray(a.fmu.serializeFMUstate(good))
    at = locate_plan(bytes(blob), 201)
    if edit == "ring_len":
        blob[at + 8:at + 16] = struct.pack("<Q", 10**12)
    elif edit == "nan_history":  # the history's last value: the blob ends with the tail's state count,
        assert blob[-8:] == struct.pack("<Q", 0)  # 0 here (a window of 200 samples is summed directly)
        blob[-16:-8] = struct.pack("<d", float("nan"))
    elif edit == "bad_parameter":
        # alpha1 = 1.0 and alpha2 = 1.3 stand side by side in ModelVariables: found by value
        alpha1 = struct.pack("<d", 1.0) + struct.pack("<d", 1.3)
        i = blob.find(alpha1, HEADER)
        assert i > 0
        blob[i:i + 8] = struct.pack("<d", 2.5)
    elif edit == "state":
        blob[HEADER:HEADER + 8] = struct.pack("<Q", 3)  # two states at once
    n = len(a.messages)
    with pytest.raises(FMICallException):
        a.fmu.deSerializeFMUstate(reseal(blob))
    assert any(words in m for _, _, m in a.messages[n:]), a.messages[n:]
    a.fmu.setFMUstate(good)
    steps(a, 50, 60)


@pytest.mark.parametrize("edit,words", [("count", "tail state count does not follow"),
                                        ("nan_tail", "tail states are truncated or hold a non-finite value")])
def test_forged_tail_states_are_refused(pair, edit, words):
    """A 10 s window keeps 48 exponential states, last in the blob: a forged count or a NaN among
    them is refused, and the instance goes on as it was."""
    a, _ = pair
    start(a, memory=10.0)
    steps(a, 0, 50)
    good = a.fmu.getFMUstate()
    blob = bytearray(a.fmu.serializeFMUstate(good))
    at = len(blob) - 48 * 8 - 8
    assert blob[at:at + 8] == struct.pack("<Q", 48)
    if edit == "count":
        blob[at:at + 8] = struct.pack("<Q", 32)
    else:
        blob[-8:] = struct.pack("<d", float("nan"))
    n = len(a.messages)
    with pytest.raises(FMICallException):
        a.fmu.deSerializeFMUstate(reseal(blob))
    assert any(words in m for _, _, m in a.messages[n:]), a.messages[n:]
    a.fmu.setFMUstate(good)
    np.testing.assert_array_equal(steps(a, 50, 60), (a.fmu.setFMUstate(good), steps(a, 50, 60))[1])


def test_a_state_handle_is_checked_before_use(pair):
    a, _ = pair
    start(a)
    state = a.fmu.getFMUstate()
    a.fmu.freeFMUstate(state)
    assert not state.value  # set to NULL
    with pytest.raises(FMICallException):
        a.fmu.setFMUstate(state)
