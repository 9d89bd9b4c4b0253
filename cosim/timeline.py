"""Piecewise-constant signals for system inputs, and when two times are one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.base.refusal import Refusal

TIME_TOLERANCE = 1e-9  # relative, and at least this many seconds: the FMUs' rule too (fmu_src/fmi/wrapper_core.c)


def time_tolerance(t):
    """How far apart two times near t may be and still be one time (a breakpoint on a
    communication point that the master reached by adding up steps)."""
    return TIME_TOLERANCE * np.maximum(1.0, np.abs(t))


@dataclass(frozen=True)
class Timeline:
    """value[k] holds from times[k] until times[k + 1]; before times[0], value[0]."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise Refusal("a timeline needs as many times as values, and at least one")
        if any(b < a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise Refusal(f"timeline times must not decrease: {self.times}")
        if not np.all(np.isfinite(self.values)) or not np.all(np.isfinite(self.times)):
            raise Refusal("timeline times and values must be finite")

    @classmethod
    def constant(cls, value: float) -> Timeline:
        return cls((0.0,), (float(value),))

    @classmethod
    def of(cls, pairs) -> Timeline:
        """From [(time, value), ...] or a constant."""
        if isinstance(pairs, (int, float)):
            return cls.constant(pairs)
        times, values = zip(*pairs, strict=True)
        return cls(tuple(map(float, times)), tuple(map(float, values)))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The values at the times t. A change at time tau is seen at every t >= tau (within
        time_tolerance, so that a change on a communication point is taken there)."""
        t = np.asarray(t)
        idx = np.searchsorted(np.asarray(self.times), t + time_tolerance(t), side="right") - 1
        return np.asarray(self.values)[np.clip(idx, 0, None)]
