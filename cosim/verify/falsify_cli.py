"""`cosim falsify PLAN.toml --requirement ID`: search the ranges of the plan's [search] for the
smallest margin of one requirement (cosim.verify.falsify, docs/verify.md), stopping at the first
violation or at --budget runs; write falsify.json, worst_case.toml (the worst case found as a
[[case]] block) and report.md. Exit 1 when a violation was found (the requirement is falsified),
0 when none was within the budget, 2 for a plan or an option that cannot be used."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from cosim.base import command_line
from cosim.base.number_text import option_number
from cosim.base.refusal import Refusal
from cosim.base.result_folders import written_whole
from cosim.verify.campaign_report import case_block
from cosim.verify.falsify import DEFAULT, OPTIMIZERS, Search, Trial, falsify, population
from cosim.verify.reader import PlanError
from cosim.verify.search import Space, read_search
from cosim.verify.testplan import TestPlan, read_plan
from cosim.verify.verdicts import json_number, shown

WRITER = "cosim falsify"
MAX_BUDGET = 1_000_000


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim falsify", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("plan", help="the test plan (TOML) with a [search] table")
    p.add_argument("--requirement", required=True, metavar="ID", help="the id of the requirement to falsify")
    p.add_argument("--budget", type=option_number("Integer", minimum=1), default=200,
                   help=f"the most runs (default 200, at most {MAX_BUDGET:,})")
    p.add_argument("--seed", type=option_number("Integer", minimum=0), default=1,
                   help="the optimizer's seed (default 1): the same seed, the same runs")
    p.add_argument("--optimizer", choices=tuple(OPTIMIZERS), default=DEFAULT,
                   help=f"how candidates are chosen (default {DEFAULT}, the fewest runs to a violation in "
                   "tests/benchmarks/bench_falsify.py)")
    p.add_argument("--population", type=option_number("Integer", minimum=4),
                   help="candidates run per batch (default: 8, or twice the ranges if more)")
    p.add_argument("--workers", type=option_number("Integer", minimum=1),
                   help="processes to run a batch in (default: the machine's cores; 1: in this process)")
    p.add_argument("--expect", choices=("falsified", "not-falsified"),
                   help="the outcome expected: exit 0 when the search ends so, 1 when not (without it: exit 1 "
                   "when a violation is found, 0 when none is)")
    p.add_argument("--out", help="the folder for falsify.json, worst_case.toml and report.md "
                   "(default: <plan stem>_falsify in this folder)")
    command_line.debug_option(p)
    return p


def main(argv: list[str]) -> int:
    return command_line.run("cosim falsify", parser(), argv, _falsify, lambda args: WRITER)


def read(path: str | Path) -> tuple[TestPlan, Space]:
    """The plan and its [search], read and checked together (PlanError with every problem)."""
    found: list[Space | None] = []
    plan = read_plan(path, lambda r, system, data, plan: found.append(
        read_search(r, system, data, (plan.start_time, plan.stop_time))))
    assert found and found[0] is not None  # else read_plan raised PlanError with its problems
    return plan, found[0]


def _falsify(args: argparse.Namespace) -> int:
    if args.budget > MAX_BUDGET:
        raise Refusal(f"--budget {args.budget}: at most {MAX_BUDGET:,} runs")
    plan, space = read(args.plan)
    ids = [q.id for q in plan.requirements]
    if args.requirement not in ids:
        raise PlanError([f"--requirement {args.requirement!r}: the plan has no such requirement "
                         f"(its ids: {', '.join(ids)})"])
    out = Path(args.out or f"{Path(args.plan).stem}_falsify")
    size = args.population or population(len(space.dimensions))
    print(f"{plan.path.name}: searching {len(space.dimensions)} range(s) for the smallest margin of "
          f"{args.requirement} with {args.optimizer} (seed {args.seed}), at most {args.budget} runs, "
          f"{size} a batch")
    with written_whole(out, WRITER) as stage:
        search = falsify(plan, space, args.requirement, args.budget, args.seed, args.optimizer, args.workers,
                         size, _heard)
        _write(stage, plan, space, search)
    _print_summary(search, out)
    falsified = search.first_violation is not None
    if args.expect is None:
        return 1 if falsified else 0
    as_expected = falsified == (args.expect == "falsified")
    print(f"{'as expected' if as_expected else 'NOT AS EXPECTED'}: expected {args.expect}")
    return 0 if as_expected else 1


def _heard(trial: Trial, improved: bool) -> None:
    if improved:
        print(f"run {trial.number}: {trial.verdict}, margin {shown(trial.margin)}: {_values_text(trial.values)}")


def _values_text(values: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in values.items())


def _print_summary(search: Search, out: Path) -> None:
    v = search.first_violation
    best = search.best
    if v is not None:
        print(f"{search.requirement}: FALSIFIED: violated at run {v.number} of {len(search.trials)}; the smallest "
              f"margin {shown(best.margin)} (run {best.number})")
    else:
        print(f"{search.requirement}: no violation found in {len(search.trials)} runs; the smallest margin "
              f"{shown(best.margin)} (run {best.number}, {best.verdict})")
    for name in ("report.md", "worst_case.toml", "falsify.json"):
        print(out / name)


def _trial_data(t: Trial) -> dict:
    return {"run": t.number, "values": t.values, "verdict": t.verdict, "margin": json_number(t.margin),
            "note": t.note, "error": t.error}


def summary_data(plan: TestPlan, space: Space, search: Search) -> dict:
    """What falsify.json holds: no timing, so the same search gives the same file."""
    v = search.first_violation
    return {"plan": plan.path.name, "requirement": search.requirement, "optimizer": search.optimizer,
            "seed": search.seed, "budget": search.budget, "population": search.population,
            "search": [{"name": d.name, "range": [d.lo, d.hi], "whole": d.whole} for d in space.dimensions],
            "violation_found": v is not None, "first_violation": None if v is None else v.number,
            "runs_used": len(search.trials), "best": _trial_data(search.best),
            "runs": [_trial_data(t) for t in search.trials]}


def _write(stage: Path, plan: TestPlan, space: Space, search: Search) -> None:
    best = search.best
    block = case_block(space.case(best.values, ""), f"falsify: {search.requirement} worst")
    (stage / "falsify.json").write_text(json.dumps(summary_data(plan, space, search), indent=2,
                                                   allow_nan=False) + "\n")
    (stage / "worst_case.toml").write_text(
        f"# cosim falsify {plan.path.name} --requirement {search.requirement}: the smallest margin found, "
        f"{shown(best.margin)} ({best.verdict}, run {best.number} of {len(search.trials)}, {search.optimizer}, "
        f"seed {search.seed}).\n# Add it to a plan whose requirement {search.requirement} applies to it to run "
        f"it again with cosim verify.\n{block}\n")
    (stage / "report.md").write_text(_report(plan, space, search, block))


def _report(plan: TestPlan, space: Space, search: Search, block: str) -> str:
    q = next(q for q in plan.requirements if q.id == search.requirement)
    best, v = search.best, search.first_violation
    outcome = (f"**Falsified**: run {v.number} violated it ({v.note})." if v is not None else
               f"**No violation found** in {len(search.trials)} runs (the budget: {search.budget}).")
    faults = {f"fault[{i}]": f" ({f['kind']} on {f['variable']})" for i, f in enumerate(space.faults)}
    ranges = "\n".join(f"| {d.name}{faults.get(d.name.split('.')[0], '')} | {d.lo!r} | {d.hi!r} | "
                       f"{'whole numbers' if d.whole else 'real'} |" for d in space.dimensions)
    lowered, low = [], math.inf
    for t in search.trials:
        if t.cost < low:
            low = t.cost
            lowered.append(f"| {t.number} | {t.verdict} | {shown(t.margin)} | {_values_text(t.values)} |")
    return f"""# cosim falsify: {q.id}

{q.text or q.id}

Plan `{plan.path.name}`, system `{plan.system_path.name}`, {shown(plan.start_time)} to {shown(plan.stop_time)} s
at {shown(plan.step)} s. Optimizer `{search.optimizer}`, seed {search.seed}, {search.population} candidates
a batch, budget {search.budget} runs; {len(search.trials)} runs made.

{outcome} The smallest margin: {shown(best.margin)} ({best.verdict}, run {best.number}).

## The ranges searched

| range | lo | hi | values |
|---|---|---|---|
{ranges}

## The runs that lowered the smallest margin

| run | verdict | margin | values |
|---|---|---|---|
{chr(10).join(lowered)}

Every run is in `falsify.json`.

## The worst case (`worst_case.toml`)

```toml
{block}
```
"""
