"""Figures of depth-loop runs (matplotlib, written as PNG)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # the backend is the caller's choice (the CLI picks Agg)
import numpy as np

from cosim.files import replaced


DISPLAY_BUCKETS = 2000  # per line: more than the figure's 1,210 pixel columns


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = DISPLAY_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """y(t) decimated for display only: in each of `buckets` runs of consecutive samples, the
    smallest and the largest sample, in time order, so that every extremum is drawn where it
    is. Short signals are returned as they are."""
    n = len(y)
    if n <= 2 * buckets:
        return t, y
    size = -(-n // buckets)  # samples per bucket, rounded up
    pad = size * buckets - n
    idx = np.arange(n + pad).clip(max=n - 1).reshape(buckets, size)
    values = y[idx]
    lo, hi = idx[np.arange(buckets), values.argmin(1)], idx[np.arange(buckets), values.argmax(1)]
    keep = np.unique(np.concatenate([lo, hi, [0, n - 1]]))
    return t[keep], y[keep]


def mission_figure(runs: dict[str, np.ndarray], path: str | Path, title: str = "") -> Path:
    """The layout of the paper's Figure 12 (depth and reference, heave velocity, pitch angle,
    pitch rate), with the order and the scale factor in the lowest panels; one line per run.
    Lines are drawn from their envelope (`envelope`): the figure shows what the full run shows."""
    fig, axes = plt.subplots(6, 1, figsize=(11, 14), sharex=True)
    first = next(iter(runs.values()))
    axes[0].plot(*envelope(first["time"], first["mission.z_ref"]), "k--", lw=1, label="reference")
    for label, r in runs.items():
        t = r["time"]
        axes[0].plot(*envelope(t, r["plant.z"]), lw=1, label=label)
        axes[1].plot(*envelope(t, r["plant.w"]), lw=0.8, label=label)
        axes[2].plot(*envelope(t, np.degrees(r["plant.theta"])), lw=0.8, label=label)
        axes[3].plot(*envelope(t, r["plant.q"]), lw=0.8, label=label)
        axes[4].plot(*envelope(t, r["controller.alpha"]), lw=0.8, label=label)
        axes[5].plot(*envelope(t, r["controller.scale"]), lw=0.8, label=label)
    for a, b in _windows(first):
        for ax in axes:
            ax.axvspan(a, b, color="tab:red", alpha=0.08, lw=0)
    labels = ["depth z [m]", "heave w [m/s]", "pitch theta [deg]", "pitch rate q [rad/s]", "order alpha",
              "scale factor"]
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].invert_yaxis()  # depth positive down
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time [s] (shaded: internal waves)")
    if title:
        axes[0].set_title(title)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.04, top=0.97, hspace=0.12)  # fixed: no layout pass
    with replaced(path) as tmp:  # a complete figure or none
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return Path(path)


def _windows(r: np.ndarray) -> list[tuple[float, float]]:
    if "mission.strong" not in r.dtype.names:
        return []
    on = r["mission.strong"] > 0
    edges = np.flatnonzero(np.diff(on.astype(int)))
    t = r["time"]
    starts = [t[i + 1] for i in edges if not on[i]]
    ends = [t[i + 1] for i in edges if on[i]]
    return list(zip(starts, ends + [t[-1]] * (len(starts) - len(ends))))
