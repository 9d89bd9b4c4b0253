"""Choosing one solution of a Pareto set: by its number, by weights on the objectives
normalised over the front, or under upper bounds (what `vdsiflc pick` does)."""

from __future__ import annotations

import numpy as np

from cosim.base.number_text import NumberTextError, parse_number
from cosim.base.refusal import Refusal
from vdsiflc.objectives import LOG_ITAE, PICK_KEYS


def parse_pairs(text: str | None, what: str) -> dict[str, float]:
    pairs: dict[str, float] = {}
    for item in filter(None, (text or "").split(",")):
        key, sep, value = item.partition("=")
        if not sep or key.strip() not in PICK_KEYS:
            raise Refusal(f"--{what} {item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(PICK_KEYS))}")
        try:
            number = float(parse_number(value))
        except NumberTextError as exc:
            raise Refusal(f"--{what} {item!r}: {exc}") from None
        if what == "weights" and number < 0:
            raise Refusal(f"--{what} {item!r}: a weight is a finite number >= 0")
        pairs[PICK_KEYS[key.strip()]] = number
    if what == "weights" and pairs and not any(pairs.values()):
        raise Refusal(f"--{what} {text!r}: at least one weight must be positive")
    return pairs


def choose(rows: list[dict], index: int | None = None, weights: dict | None = None,
           bounds: dict | None = None) -> dict:
    """The row numbered `index`, or the feasible one (under `bounds`) with the least weighted sum
    of normalised objectives (default weights: t_s, ln ITAE and |q|_max alike)."""
    if not rows:
        raise Refusal("the Pareto set holds no solution")
    if index is not None:
        match = [r for r in rows if r["#"] == index]
        if not match:
            raise Refusal(f"no Pareto solution #{index} (there are {len(rows)})")
        return match[0]
    feasible = [r for r in rows if all(r[k] <= v for k, v in (bounds or {}).items())]
    if not feasible:
        raise Refusal(f"no Pareto solution satisfies {bounds}")
    w = weights or {"t_s": 1.0, LOG_ITAE: 1.0, "q_max": 1.0}
    keys = list(w)
    values = np.array([[r[k] for k in keys] for r in rows])
    lo, span = values.min(axis=0), np.ptp(values, axis=0)
    span[span == 0] = 1.0
    score = lambda r: sum(w[k] * (r[k] - lo[j]) / span[j] for j, k in enumerate(keys))
    return min(feasible, key=score)
