"""The paper's published numbers (models/paper/tables.toml), kept as data."""

from __future__ import annotations

import tomllib

from vdsiflc.scenario import MODELS

TABLES = MODELS / "paper" / "tables.toml"


def paper_tables() -> dict:
    return tomllib.loads(TABLES.read_text())


def table5_spans() -> dict[str, tuple[float, float]]:
    """Column -> (min, max) over the paper's Pareto set (Table 5)."""
    t5 = paper_tables()["table5"]
    return {c: (min(r[i] for r in t5["rows"]), max(r[i] for r in t5["rows"])) for i, c in enumerate(t5["columns"])}
