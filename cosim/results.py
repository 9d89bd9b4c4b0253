"""Results of a run: a numpy structured array with a 'time' column. CSV and plots through
fmpy's own helpers, so files read back with fmpy.util.read_csv and compare with FMI
cross-check tools."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.util import plot_result, read_csv, write_csv


def save_csv(result: np.ndarray, path: str | Path) -> Path:
    write_csv(str(path), result)
    return Path(path)


def load_csv(path: str | Path) -> np.ndarray:
    return read_csv(str(path))


def save_plot(result: np.ndarray, path: str | Path, names: list[str] | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    plot_result(result, names=names, filename=str(path))
    return Path(path)
