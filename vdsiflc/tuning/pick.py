"""`vdsiflc pick`: one solution from a run's Pareto set, by index, by weights on the
objectives (normalised over the front), or under upper bounds; written as an .ssv."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from cosim.files import listed, register, replaced
from cosim.numbers import NumberTextError, parse_number
from vdsiflc.tuning.outputs import read_pareto

KEYS = {"ts": "t_s", "t_s": "t_s", "itae": "log_ITAE", "q": "q_max", "theta": "theta_max_deg"}


def parse_pairs(text: str | None, what: str) -> dict[str, float]:
    pairs: dict[str, float] = {}
    for item in filter(None, (text or "").split(",")):
        key, sep, value = item.partition("=")
        if not sep or key.strip() not in KEYS:
            raise ValueError(f"--{what} {item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(KEYS))}")
        try:
            number = float(parse_number(value))
        except NumberTextError as exc:
            raise ValueError(f"--{what} {item!r}: {exc}") from None
        if what == "weights" and number < 0:
            raise ValueError(f"--{what} {item!r}: a weight is a finite number >= 0")
        pairs[KEYS[key.strip()]] = number
    if what == "weights" and pairs and not any(pairs.values()):
        raise ValueError(f"--{what} {text!r}: at least one weight must be positive")
    return pairs


def pick(run_dir: Path, index: int | None = None, weights: dict | None = None, bounds: dict | None = None) -> dict:
    rows = read_pareto(run_dir)
    if not rows:
        raise ValueError(f"{run_dir}/pareto.csv holds no solution")
    if index is not None:
        match = [r for r in rows if r["#"] == index]
        if not match:
            raise ValueError(f"no Pareto solution #{index} (there are {len(rows)})")
        return match[0]
    feasible = [r for r in rows if all(r[k] <= v for k, v in (bounds or {}).items())]
    if not feasible:
        raise ValueError(f"no Pareto solution satisfies {bounds}")
    w = weights or {"t_s": 1.0, "log_ITAE": 1.0, "q_max": 1.0}
    keys = list(w)
    values = np.array([[r[k] for k in keys] for r in rows])
    lo, span = values.min(axis=0), np.ptp(values, axis=0)
    span[span == 0] = 1.0
    score = lambda r: sum(w[k] * (r[k] - lo[j]) / span[j] for j, k in enumerate(keys))
    return min(feasible, key=score)


def write_pick(run_dir: Path, row: dict, out: Path) -> Path:
    """The picked solution's .ssv at out; written into the run folder, it joins the files its
    marker lists (so that the run can still be replaced or resumed)."""
    source = Path(run_dir) / "solutions" / f"solution_{row['#']:02d}.ssv"
    if Path(out).resolve().parent == Path(run_dir).resolve() and listed(run_dir):
        register(run_dir, Path(out).name)
    with replaced(out) as tmp:
        shutil.copyfile(source, tmp)
    return out
