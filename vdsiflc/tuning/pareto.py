"""A tuning run's Pareto set as rows with the columns of the paper's Table 5 (pareto.csv):
the solution's number, its decision variables and its metrics (vdsiflc.objectives). A robust
run's file has, per metric, the value combined over the seas and the worst sea's
(t_s_mean, t_s_worst, ...); read back, its rows also carry the combined values under the
plain names, so that picking a solution reads every run alike."""

from __future__ import annotations

import csv
from pathlib import Path

from cosim.base.refusal import Refusal
from vdsiflc.objectives import PARETO_COLUMNS, pareto_columns, robust_columns, robust_pareto_columns
from vdsiflc.tuning.nsga2 import RunState, front


def columns(state: RunState) -> list[str]:
    seas = state.config.seas
    return ["#", *state.config.names, *(PARETO_COLUMNS if seas is None else robust_columns(seas.tag))]


def pareto_rows(state: RunState) -> list[dict]:
    names = state.config.names
    X, _ = front(state)
    by_values = {tuple(r[n] for n in names): r for r in state.evaluated}
    rows = []
    for i, x in enumerate(X, start=1):
        m = by_values[tuple(map(float, x))]
        seas = state.config.seas
        metrics = pareto_columns(m) if seas is None else robust_pareto_columns(m, seas.tag)
        rows.append({"#": i, **{n: float(v) for n, v in zip(names, x, strict=True)}, **metrics})
    return rows


def read_pareto(run_dir: Path) -> list[dict]:
    path = Path(run_dir) / "pareto.csv"
    if not path.is_file():
        raise Refusal(f"{run_dir} holds no pareto.csv: is it the folder of a finished vdsiflc tune run?")
    try:
        with open(path, newline="") as f:
            rows = [{k: (int(v) if k == "#" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
    except (ValueError, TypeError) as exc:
        raise Refusal(f"{path} is not a pareto.csv that vdsiflc tune wrote ({exc})") from None
    for r in rows:  # a robust run's: its combined values under the plain names
        for c in PARETO_COLUMNS:
            if c not in r:
                tags = [k[len(c) + 1:] for k in r if k.startswith(c + "_") and k[len(c) + 1:] != "worst"]
                r[c] = r[f"{c}_{tags[0]}"] if tags else r.get(f"{c}_worst", float("nan"))
    return rows
