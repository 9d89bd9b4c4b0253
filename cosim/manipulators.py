"""Faults: what a run delivers instead of a signal, between the FMU that gives it and the one that
takes it (libcosim calls them manipulators). The FMUs' own values are untouched, and recorded:
a fault on an output changes what its connections carry, a fault on an input what that input
receives.

A fault is evaluated at every communication point n (the outputs after the step that ends at
t_n; n = 0 after initialisation) from the clean value c_n, and is active while start <= t_n < end:

    override  value                  stuck    c at the first active point, held
    bias      c_n + value            gain     c_n * value
    noise     c_n + value * z_n      delay    c_(n - value), c_0 before there is one
    dropout   the value delivered at n - 1 where d_n, else c_n
    nan       NaN (what the FMU that takes it then does is the test)

z_n are standard normal draws and d_n draws with probability `value`, from numpy's generator
seeded with `seed`; they are drawn here, before the run, so that the compiled kernel and the
Python loop deliver the same bits (both apply `deliver`'s arithmetic to the same numbers).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np

from cosim import kernel as native
from cosim.base.refusal import Refusal
from cosim.timeline import time_tolerance

KINDS = ("override", "stuck", "bias", "gain", "noise", "delay", "dropout", "nan")
OVERRIDE, STUCK, BIAS, GAIN, NOISE, DELAY, DROPOUT, NAN = range(len(KINDS))  # _kernel.c's FAULT_*
MAX_DELAY = 1_000_000  # steps


@dataclass(frozen=True)
class Fault:
    variable: str  # 'component.variable': an output (what its connections carry) or a connected input
    kind: str
    value: float = 0.0
    seed: int = 0
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise Refusal(f"fault on {self.variable}: kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if not (math.isfinite(self.start) and self.end > self.start):
            raise Refusal(f"fault on {self.variable}: its window [{self.start}, {self.end}] is empty")
        if not math.isfinite(self.value):
            raise Refusal(f"fault on {self.variable}: value {self.value} is not finite")
        if self.kind == "delay" and not (self.value >= 1 and float(self.value).is_integer() and
                                         self.value <= MAX_DELAY):
            raise Refusal(f"fault on {self.variable}: a delay is a whole number of steps from 1 to {MAX_DELAY}")
        if self.kind == "dropout" and not 0 <= self.value <= 1:
            raise Refusal(f"fault on {self.variable}: a dropout's value is a probability, in [0, 1]")
        if self.kind == "noise" and self.value < 0:
            raise Refusal(f"fault on {self.variable}: a noise's value is its standard deviation, >= 0")


class Armed:
    """One fault made ready for a run on the communication points `times`: its window in points,
    its draws and its state, written into `struct` (a cosim.kernel.Fault, an element of the
    array the compiled kernel reads), which both loops and the initialisation advance.
    source_col: the clean value's column in the frame; col: the delivered value's; check: the
    clean value is an FMU's own (the first fault of a chain), to be refused when not finite."""

    def __init__(self, fault: Fault, source_col: int, col: int, check: bool, times: np.ndarray, struct):
        self.fault, self.check, self.c = fault, check, struct
        tol = time_tolerance(times)
        on = np.flatnonzero((times >= fault.start - tol) & (times < fault.end - tol))
        first, last = (int(on[0]), int(on[-1]) + 1) if on.size else (0, 0)
        rng = np.random.default_rng(fault.seed)
        n = len(times)
        self.noise = np.ascontiguousarray(rng.standard_normal(n) if fault.kind == "noise" else np.zeros(1))
        self.drop = np.ascontiguousarray(rng.random(n) < fault.value if fault.kind == "dropout" else np.zeros(1),
                                         dtype=np.uint8)
        delay = int(fault.value) if fault.kind == "delay" else 0
        self.ring = np.zeros(delay + 1)
        for name, value in (("kind", KINDS.index(fault.kind)), ("source_col", source_col), ("col", col),
                            ("first", first), ("last", last), ("value", float(fault.value)), ("delay", delay),
                            ("check", int(check))):
            setattr(struct, name, value)
        struct.noise = self.noise.ctypes.data_as(native.P_DOUBLE)
        struct.drop = self.drop.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8))
        struct.ring = self.ring.ctypes.data_as(native.P_DOUBLE)
        self.reset()

    def reset(self) -> None:
        """The state of a fault that has delivered nothing yet."""
        self.c.held, self.c.have_held = 0.0, 0
        self.ring[:] = 0.0

    def deliver(self, n: int, clean: float) -> float:
        return deliver(self.c, n, clean, self.ring, self.noise, self.drop)


def deliver(f, n: int, clean: float, ring: np.ndarray, noise: np.ndarray, drop: np.ndarray) -> float:
    """What fault f (a cosim.kernel.Fault) delivers at communication point n for the clean value;
    its state (f.held, f.have_held, ring) advanced. The Python reference of _kernel.c's deliver():
    the same operations in the same order."""
    if f.kind == DELAY:
        ring[n % (f.delay + 1)] = clean
    active = f.first <= n < f.last
    if not active:
        if f.kind == DROPOUT:
            f.held = clean
        return clean
    kind = f.kind
    if kind == OVERRIDE:
        return f.value
    if kind == STUCK:
        if not f.have_held:
            f.held, f.have_held = clean, 1
        return f.held
    if kind == BIAS:
        return clean + f.value
    if kind == GAIN:
        return clean * f.value
    if kind == NOISE:
        return clean + f.value * float(noise[n])
    if kind == DELAY:
        return float(ring[(n - f.delay) % (f.delay + 1)]) if n >= f.delay else float(ring[0])
    if kind == DROPOUT:
        if not (drop[n] and n > 0):
            f.held = clean
        return f.held
    return math.nan
