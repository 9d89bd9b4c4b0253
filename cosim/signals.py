"""Piecewise-constant signals for system inputs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Timeline:
    """value[k] holds from times[k] until times[k + 1]; before times[0], value[0]."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise ValueError("a timeline needs as many times as values, and at least one")
        if any(b < a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"timeline times must not decrease: {self.times}")
        if not np.all(np.isfinite(self.values)) or not np.all(np.isfinite(self.times)):
            raise ValueError("timeline times and values must be finite")

    @classmethod
    def constant(cls, value: float) -> "Timeline":
        return cls((0.0,), (float(value),))

    @classmethod
    def of(cls, pairs) -> "Timeline":
        """From [(time, value), ...] or a constant."""
        if isinstance(pairs, (int, float)):
            return cls.constant(pairs)
        times, values = zip(*pairs)
        return cls(tuple(map(float, times)), tuple(map(float, values)))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The values at the times t. A change at time tau is seen at every t >= tau (with a
        tolerance of 1e-9 s, so that a change on a communication point is taken there)."""
        idx = np.searchsorted(np.asarray(self.times), np.asarray(t) + 1e-9, side="right") - 1
        return np.asarray(self.values)[np.clip(idx, 0, None)]
