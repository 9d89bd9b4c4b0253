"""Results of a run: a numpy structured array with a 'time' column. CSV through fmpy's own
helpers, so files read back with fmpy.util.read_csv and compare with FMI cross-check tools;
plots with matplotlib (fmpy's plot_result needs plotly)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy.util import read_csv, write_csv


def save_csv(result: np.ndarray, path: str | Path) -> Path:
    write_csv(str(path), result)
    return Path(path)


def load_csv(path: str | Path) -> np.ndarray:
    return read_csv(str(path))


def save_plot(result: np.ndarray, path: str | Path, names: list[str] | None = None) -> Path:
    """One panel per column (default: all) against time, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = names or [n for n in result.dtype.names if n != "time"]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(result["time"], result[name], lw=0.9)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)
