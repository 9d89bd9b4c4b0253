"""`vdsiflc pick`: one solution from a run's Pareto set (vdsiflc.tuning.selection), written as an
.ssv; into the run folder, it joins the files its marker lists."""

from __future__ import annotations

import shutil
from pathlib import Path

from cosim.files import listed, register, replaced
from vdsiflc.tuning.pareto import read_pareto
from vdsiflc.tuning.selection import choose, parse_pairs

__all__ = ["parse_pairs", "pick", "write_pick"]


def pick(run_dir: Path, index: int | None = None, weights: dict | None = None, bounds: dict | None = None) -> dict:
    rows = read_pareto(run_dir)
    if not rows:
        raise ValueError(f"{run_dir}/pareto.csv holds no solution")
    return choose(rows, index, weights, bounds)


def write_pick(run_dir: Path, row: dict, out: Path) -> Path:
    """The picked solution's .ssv at out; written into the run folder, it joins the files its
    marker lists (so that the run can still be replaced or resumed)."""
    source = Path(run_dir) / "solutions" / f"solution_{row['#']:02d}.ssv"
    if Path(out).resolve().parent == Path(run_dir).resolve() and listed(run_dir):
        register(run_dir, Path(out).name)
    with replaced(out) as tmp:
        shutil.copyfile(source, tmp)
    return out
