"""The paper's published numbers (models/paper/tables.toml), kept as data."""

from __future__ import annotations

import tomllib

from vdsiflc.paths import MODELS

TABLES = MODELS / "paper" / "tables.toml"


def paper_tables() -> dict:
    return tomllib.loads(TABLES.read_text())


TUNED = ("k", "b", "a1", "a2", "alpha3", "T_PWM", "D_PWM")  # the controller parameters of Table 5


def pareto_solution(number: int = 1) -> dict[str, float]:
    """The controller parameters of the paper's Pareto solution `number` (Table 5, counted from 1):
    the one home of Pareto solution 1, which the controller FMU's defaults are."""
    t5 = paper_tables()["table5"]
    row = t5["rows"][number - 1]
    return {name: float(row[t5["columns"].index(name)]) for name in TUNED}


def table5_spans() -> dict[str, tuple[float, float]]:
    """Column -> (min, max) over the paper's Pareto set (Table 5)."""
    t5 = paper_tables()["table5"]
    return {c: (min(r[i] for r in t5["rows"]), max(r[i] for r in t5["rows"])) for i, c in enumerate(t5["columns"])}
