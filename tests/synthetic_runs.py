"""Test support: a Run (cosim.verify.verdicts) of given signals, for judging requirements without
a simulation."""

from __future__ import annotations

import numpy as np

from cosim.verify.verdicts import Run


def run_of(t, stop, error=None, **signals) -> Run:
    """A Run of signals on the grid t; `error` stops it early (its rows end where t ends)."""
    result = np.zeros(len(t), dtype=[("time", "f8")] + [(n, "f8") for n in signals])
    result["time"] = t
    for name, values in signals.items():
        result[name] = values
    return Run(result, 0.0, stop, error)


def grid(stop: float, h: float) -> np.ndarray:
    """0, h, 2h, ..., stop."""
    return h * np.arange(round(stop / h) + 1)
