"""The compiled stepping kernel (cosim/_kernel.c) as ctypes sees it.

The extension is built when the package is installed (`pip install -e .` or a wheel), never
at first use. `load()` finds it next to this file; `Plan`, `Component` and `State` mirror the
C structs field for field.
"""

from __future__ import annotations

import ctypes
import importlib.util
from functools import cache

from cosim.base.refusal import Refusal

c_u64, c_i64, c_double, c_void_p = ctypes.c_uint64, ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
P_U32, P_I64, P_DOUBLE = ctypes.POINTER(ctypes.c_uint32), ctypes.POINTER(c_i64), ctypes.POINTER(c_double)

OK, SET, STEP, GET, CONNECTION, TERMINATE, FAULT = range(7)  # _kernel.c's KERNEL_* return codes
ROLES = {SET: "set", STEP: "step", GET: "get"}  # the FMI call that failed, by its role (cosim.slave)


class Fault(ctypes.Structure):
    _fields_ = [("kind", c_i64), ("source_col", c_u64), ("col", c_u64), ("first", c_u64), ("last", c_u64),
                ("value", c_double), ("noise", P_DOUBLE), ("drop", ctypes.POINTER(ctypes.c_uint8)),
                ("ring", P_DOUBLE), ("delay", c_u64), ("held", c_double), ("have_held", c_i64),
                ("check", c_i64)]


class Component(ctypes.Structure):
    _fields_ = [("version", c_i64), ("instance", c_void_p),
                ("set2", c_void_p), ("step2", c_void_p), ("get2", c_void_p),
                ("set3", c_void_p), ("step3", c_void_p), ("get3", c_void_p),
                ("n_in", c_u64), ("in_vr", P_U32), ("in_buf", P_DOUBLE),
                ("n_feeds", c_u64), ("feed_slot", P_I64), ("feed_col", P_I64), ("feed_fresh", P_I64),
                ("feed_check", P_I64), ("n_out", c_u64), ("out_vr", P_U32), ("col0", c_u64),
                ("n_faults", c_u64), ("faults", ctypes.POINTER(Fault))]


class Plan(ctypes.Structure):
    # frame and times (double * in C) are given as addresses: a run's arrays' ctypes.data, which
    # costs half of numpy's data_as pointer
    _fields_ = [("n_components", c_u64), ("components", ctypes.POINTER(Component)),
                ("frame", c_void_p), ("ncols", c_u64), ("scratch0", c_u64), ("scratch1", c_u64),
                ("times", c_void_p), ("h", c_double), ("every", c_u64), ("check_finite", c_i64)]


class State(ctypes.Structure):
    _fields_ = [("i", c_u64), ("prev_row", c_u64), ("what", c_i64), ("status", c_i64),
                ("component", c_i64), ("slot", c_i64), ("time", c_double), ("value", c_double)]


class KernelMissing(Refusal, RuntimeError):
    """The compiled kernel is not there: the package was not installed with pip."""


@cache
def load():
    """cosim_kernel_run from the installed extension cosim._kernel."""
    spec = importlib.util.find_spec("cosim._kernel")
    if spec is None or not spec.origin:
        raise KernelMissing("cosim's compiled kernel (cosim/_kernel.c) is not built: install the package with "
                            "pip (pip install -e . or a wheel), or run with kernel='python'")
    lib = ctypes.CDLL(spec.origin)
    sizes = (c_u64 * 4)()
    lib.cosim_kernel_sizes(sizes)
    mirrors = (Component, Plan, State, Fault)
    if list(sizes) != [ctypes.sizeof(m) for m in mirrors]:
        raise KernelMissing(f"cosim's compiled kernel ({spec.origin}) does not match cosim/kernel.py: struct sizes "
                            f"{list(sizes)} against {[ctypes.sizeof(m) for m in mirrors]}; reinstall the package")
    run = lib.cosim_kernel_run
    run.argtypes = [ctypes.POINTER(Plan), ctypes.POINTER(State), c_u64]
    run.restype = c_i64
    return run


def available() -> bool:
    try:
        load()
    except (KernelMissing, OSError):
        return False
    return True
