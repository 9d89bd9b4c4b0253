"""`vdsiflc tune`: NSGA-II tuning of the controller's start parameters in a run folder
(vdsiflc.commands.tuning_folder); prints each generation, then the Pareto set's spans next to
the paper's Table 5 and the files written."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from vdsiflc.commands.tuning_folder import run_in_folder
from vdsiflc.objectives import LOG_ITAE
from vdsiflc.paper import table5_spans
from vdsiflc.tuning.pareto import pareto_rows


def tune(config: str, pop: int, gens: int, seed: int, workers: int | None, dask: str | None, out: Path,
         resume: Path | None = None, force: bool = False) -> list[dict]:
    state = run_in_folder(config, pop, gens, seed, workers, dask, out, resume, force,
                          progress=lambda line: print(line, file=sys.stderr, flush=True))
    rows = pareto_rows(state)
    print(summary(rows, state.config.names))
    for name in ("pareto.csv", "pareto.png", "hypervolume.csv", "hypervolume.png", "solutions/"):
        print(Path(resume or out) / name)
    return rows


def summary(rows: list[dict], names: list[str]) -> str:
    """The span of each column over the Pareto set, next to the paper's Table 5."""
    spans = table5_spans()
    lines = [f"Pareto set: {len(rows)} solutions", f"{'column':>10} {'min':>10} {'max':>10} | paper Table 5 span"]
    for col in [*names, "t_s", LOG_ITAE, "q_max", "theta_max_deg"]:
        vals = [r[col] for r in rows if not math.isnan(r[col])]
        paper = spans.get(col)
        ptxt = f"{paper[0]:g} .. {paper[1]:g}" if paper else "-"
        if vals:
            lines.append(f"{col:>10} {min(vals):10.4f} {max(vals):10.4f} | {ptxt}")
    return "\n".join(lines)
