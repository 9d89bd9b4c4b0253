"""The strict reader under the test plan's parts: every problem is 'file: key: why', all of them
are collected, and the plan is refused with the whole list (PlanError)."""

from __future__ import annotations

import math
from pathlib import Path

from cosim.base.refusal import Refusal

MAX_TEXT = 1_000  # characters of a name, an id or a requirement's text


class PlanError(Refusal):
    """A plan that cannot run; `problems` lists every finding as 'file: key: why'."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("the test plan cannot be used:\n  " + "\n  ".join(problems))


class Reader:
    def __init__(self, path: Path):
        self.path, self.folder = path, path.parent
        self.problems: list[str] = []
        self.files: list[Path] = [path]  # every file the plan reads: what no output may replace

    def problem(self, where: str, why: str) -> None:
        self.problems.append(f"{self.path}: {where}: {why}")

    def keys(self, table, known: set[str], where: str) -> dict:
        if not isinstance(table, dict):
            self.problem(where, "must be a table")
            return {}
        for key in sorted(set(table) - known):
            self.problem(f"{where}.{key}" if where else key, f"unknown key (known: {', '.join(sorted(known))})")
        return table

    def number(self, value, where: str, positive: bool = False):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.problem(where, f"{shown_value(value)} is not a finite number")
            return None
        if positive and not value > 0:
            self.problem(where, f"{value!r} must be positive")
            return None
        return value

    def text(self, value, where: str, limit: int = MAX_TEXT):
        if not isinstance(value, str) or not value.strip():
            self.problem(where, f"{shown_value(value)} is not a non-empty string")
            return None
        if len(value) > limit:  # it is copied into every report, figure title and JUnit file
            self.problem(where, f"{len(value)} characters long; at most {limit}")
            return None
        return value

    def file(self, value, where: str, suffixes: tuple[str, ...]) -> Path | None:
        if self.text(value, where) is None:
            return None
        path = (self.folder / value).resolve()
        if path.suffix.lower() not in suffixes:
            self.problem(where, f"{value!r}: expected a {' or '.join(suffixes)} file")
        elif not path.is_file():
            self.problem(where, f"{value!r}: no such file ({path})")
        else:
            self.files.append(path)
            return path
        return None


def shown_value(value, limit: int = 60) -> str:
    """A value in a message: its repr, cut short (a plan may hold a list of a million numbers)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + " ..."


def flatten(table: dict, prefix: str = "") -> dict:
    """TOML reads `plant.seed = 1` as {'plant': {'seed': 1}}: back to {'plant.seed': 1}."""
    out = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


