"""The project's figures (matplotlib, written as PNG): depth-loop runs (the mission layout of the
paper's Figure 12, comparisons of runs, the waves) and tuning runs (the Pareto front, the
hypervolume over the generations)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt  # the backend is the caller's choice (the CLI picks Agg)
import numpy as np

from cosim.base.result_folders import replaced
from vdsiflc.metrics import gate_windows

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
    for a, b in gate_windows(first) if "mission.strong" in first.dtype.names else []:
        for ax in axes:
            ax.axvspan(a, b, color="tab:red", alpha=0.08, lw=0)
    labels = ["depth z [m]", "heave w [m/s]", "pitch theta [deg]", "pitch rate q [rad/s]", "order alpha",
              "scale factor"]
    for ax, label in zip(axes, labels, strict=True):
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


def comparison_figure(runs: dict, columns: list[tuple[str, str, float]], path: Path, title: str) -> Path:
    """One panel per (column, label, t_max); one line per run."""
    fig, axes = plt.subplots(len(columns), 1, figsize=(9, 3.2 * len(columns)))
    for ax, (col, label, t_max) in zip(np.atleast_1d(axes), columns, strict=True):
        for name, r in runs.items():
            m = r["time"] <= t_max
            ax.plot(r["time"][m], r[col][m], lw=1, label=name)
        ax.set_ylabel(label)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    if columns[0][0] == "plant.z":
        axes[0].invert_yaxis()
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def wave_figure(r, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    axes[0].plot(r["time"], r["plant.d_wave"], lw=0.6)
    axes[0].set_ylabel("conventional wave [m/s]")
    axes[1].plot(r["time"], r["mission.strong"] * r["plant.d_strong"], lw=0.6, color="tab:red")
    axes[1].set_ylabel("internal wave (gated) [m/s]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Figure 11: the disturbances on dz/dt over the mission")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _labels(ax, rows: list[dict], x, y) -> None:
    """Each point's solution number beside it, skipping a label that would overlap one already
    placed (in the axes' display coordinates, final once the figure is drawn): every point stays
    readable, crowded ones by the nearest label."""
    placed: list[tuple[float, float]] = []
    for r, xi, yi in sorted(zip(rows, x, y, strict=True), key=lambda item: item[0]["#"]):
        px, py = ax.transData.transform((xi, yi))
        if all(abs(px - qx) > 14 or abs(py - qy) > 9 for qx, qy in placed):
            ax.annotate(str(r["#"]), (xi, yi), xytext=(3, 3), textcoords="offset points", fontsize=7, alpha=0.8)
            placed.append((px, py))


def front_figure(rows: list[dict], path: Path) -> None:
    fig = plt.figure(figsize=(11, 9))
    if rows:
        ts, li, q = (np.array([r[k] for r in rows]) for k in ("t_s", "log_ITAE", "q_max"))
        ax = fig.add_subplot(2, 2, 1, projection="3d")
        points = ax.scatter(ts, li, q, c=q, cmap="viridis")
        fig.colorbar(points, ax=ax, shrink=0.6, pad=0.2, label="|q|_max [rad/s]")
        ax.set_xlabel("t_s [s]")
        ax.set_ylabel("ln ITAE")
        ax.set_zlabel("|q|_max [rad/s]")
        panels = []
        robust = "t_s_worst" in rows[0]  # a robust run: each solution's worst sea too
        value = {"t_s": ts, "log_ITAE": li, "q_max": q}
        label = {"t_s": "t_s [s]", "log_ITAE": "ln ITAE", "q_max": "|q|_max [rad/s]"}
        for k, (kx, ky) in enumerate([("t_s", "log_ITAE"), ("t_s", "q_max"), ("log_ITAE", "q_max")], start=2):
            a = fig.add_subplot(2, 2, k)
            x, y, xl, yl = value[kx], value[ky], label[kx], label[ky]
            if robust:  # from the combined value to the worst sea's: the spread over the seas
                xw, yw = (np.array([r[f"{key}_worst"] for r in rows]) for key in (kx, ky))
                a.plot(np.vstack([x, xw]), np.vstack([y, yw]), color="0.65", lw=0.8, zorder=1)
                a.scatter(xw, yw, s=8, marker="x", color="0.45", zorder=2)
            a.scatter(x, y, s=14, c=q, cmap="viridis", zorder=3)
            a.set_xlabel(xl)
            a.set_ylabel(yl)
            a.grid(alpha=0.3)
            panels.append((a, x, y))
    spread = "; x and grey line: each solution's worst sea" if rows and "t_s_worst" in rows[0] else ""
    fig.suptitle(f"Pareto front: {len(rows)} solutions (colour: |q|_max; numbers: pareto.csv's #{spread})")
    fig.tight_layout()
    if rows:
        fig.canvas.draw()  # the final limits and layout, so that display coordinates hold
        for a, x, y in panels:
            _labels(a, rows, x, y)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def hypervolume_figure(history: list[dict], path: Path) -> None:
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot([h["generation"] for h in history], [h["hypervolume"] for h in history], marker=".")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations are whole numbers
    ax.set_xlabel("generation")
    ax.set_ylabel("hypervolume")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
