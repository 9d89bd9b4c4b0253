"""A tuning run's Pareto set as rows with the columns of the paper's Table 5 (pareto.csv):
the solution's number, its decision variables and its metrics (vdsiflc.objectives)."""

from __future__ import annotations

import csv
from pathlib import Path

from vdsiflc.objectives import PARETO_COLUMNS, pareto_columns
from vdsiflc.tuning.nsga2 import RunState, front


def columns(state: RunState) -> list[str]:
    return ["#", *state.config.names, *PARETO_COLUMNS]


def pareto_rows(state: RunState) -> list[dict]:
    names = state.config.names
    X, _ = front(state)
    by_values = {tuple(r[n] for n in names): r for r in state.evaluated}
    rows = []
    for i, x in enumerate(X, start=1):
        m = by_values[tuple(map(float, x))]
        rows.append({"#": i, **{n: float(v) for n, v in zip(names, x)}, **pareto_columns(m)})
    return rows


def read_pareto(run_dir: Path) -> list[dict]:
    path = Path(run_dir) / "pareto.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} holds no pareto.csv: is it the folder of a finished vdsiflc tune run?")
    try:
        with open(path, newline="") as f:
            return [{k: (int(v) if k == "#" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path} is not a pareto.csv that vdsiflc tune wrote ({exc})") from None
