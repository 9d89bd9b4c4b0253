"""What a tuning run leaves in its folder: pareto.csv (the columns of the paper's Table 5),
pareto.png (the front in 3-D and its pairwise projections), hypervolume.csv and .png,
failures.csv, and solutions/solution_NN.ssv, one full controller parameter set per Pareto
solution (what `vdsiflc simulate --params` takes)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from cosim.files import listed, register, replaced
from cosim.ssp import write_ssv
from vdsiflc.depth_loop import default_parameters
from vdsiflc.tuning.nsga2 import RunState, front

METRIC_COLUMNS = ("t_s", "ITAE", "log_ITAE", "q_max", "theta_max_deg")


def pareto_rows(state: RunState) -> list[dict]:
    names = state.config.names
    X, _ = front(state)
    by_values = {tuple(r[n] for n in names): r for r in state.evaluated}
    rows = []
    for i, x in enumerate(X, start=1):
        m = by_values[tuple(map(float, x))]
        rows.append({"#": i, **{n: float(v) for n, v in zip(names, x)}, "t_s": m["settling_time"],
                     "ITAE": m["itae"], "log_ITAE": math.log(m["itae"]), "q_max": m["q_max"],
                     "theta_max_deg": m["theta_max_deg"]})
    return rows


def write_outputs(state: RunState, out: Path) -> list[dict]:
    """The outputs of the run in `out`, each registered in the folder's marker (cosim.files)
    before it is written; the .ssv files of an earlier front that are no longer on it are
    removed (only those the marker lists)."""
    rows = pareto_rows(state)
    ssv = [f"solutions/solution_{row['#']:02d}.ssv" for row in rows]
    earlier = {f for f in listed(out) if f.startswith("solutions/solution_")}
    register(out, "pareto.csv", "hypervolume.csv", "failures.csv", "pareto.png", "hypervolume.png", *ssv)
    columns = ["#", *state.config.names, *METRIC_COLUMNS]
    _write_csv(out / "pareto.csv", columns, rows)
    _write_csv(out / "hypervolume.csv", list(state.history[0]) if state.history else ["generation"], state.history)
    _write_csv(out / "failures.csv", ["generation", "reason", *state.config.names], state.failures)
    solutions = out / "solutions"
    solutions.mkdir(exist_ok=True)
    for old in earlier - set(ssv):
        (out / old).unlink(missing_ok=True)
    base = {**default_parameters(), **state.config.fixed}
    for row in rows:
        values = {**base, **{n: row[n] for n in state.config.names}}
        write_ssv(solutions / f"solution_{row['#']:02d}.ssv", values, name=f"pareto_{row['#']:02d}",
                  description=(f"{state.config.name} tuning, Pareto solution {row['#']}: t_s = {row['t_s']:.4g} s, "
                               f"ITAE = e^{row['log_ITAE']:.4f}, |q|_max = {row['q_max']:.4g} rad/s"))
    _front_figure(rows, out / "pareto.png")
    _hypervolume_figure(state.history, out / "hypervolume.png")
    return rows


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    with replaced(path) as tmp, open(tmp, "w", newline="") as f:  # a complete file or the old one
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})


def read_pareto(run_dir: Path) -> list[dict]:
    path = Path(run_dir) / "pareto.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} holds no pareto.csv: is it the folder of a finished vdsiflc tune run?")
    try:
        with open(path, newline="") as f:
            return [{k: (int(v) if k == "#" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path} is not a pareto.csv that vdsiflc tune wrote ({exc})") from None


def _labels(ax, rows: list[dict], x, y) -> None:
    """Each point's solution number beside it, skipping a label that would overlap one already
    placed (in the axes' display coordinates, final once the figure is drawn): every point stays
    readable, crowded ones by the nearest label."""
    placed: list[tuple[float, float]] = []
    for r, xi, yi in sorted(zip(rows, x, y), key=lambda item: item[0]["#"]):
        px, py = ax.transData.transform((xi, yi))
        if all(abs(px - qx) > 14 or abs(py - qy) > 9 for qx, qy in placed):
            ax.annotate(str(r["#"]), (xi, yi), xytext=(3, 3), textcoords="offset points", fontsize=7, alpha=0.8)
            placed.append((px, py))


def _front_figure(rows: list[dict], path: Path) -> None:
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
        for k, (x, y, xl, yl) in enumerate([(ts, li, "t_s [s]", "ln ITAE"), (ts, q, "t_s [s]", "|q|_max [rad/s]"),
                                            (li, q, "ln ITAE", "|q|_max [rad/s]")], start=2):
            a = fig.add_subplot(2, 2, k)
            a.scatter(x, y, s=14, c=q, cmap="viridis")
            a.set_xlabel(xl)
            a.set_ylabel(yl)
            a.grid(alpha=0.3)
            panels.append((a, x, y))
    fig.suptitle(f"Pareto front: {len(rows)} solutions (colour: |q|_max; numbers: pareto.csv's #)")
    fig.tight_layout()
    if rows:
        fig.canvas.draw()  # the final limits and layout, so that display coordinates hold
        for a, x, y in panels:
            _labels(a, rows, x, y)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _hypervolume_figure(history: list[dict], path: Path) -> None:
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
