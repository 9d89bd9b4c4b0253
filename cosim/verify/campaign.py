"""A campaign: the statistical requirements of a plan judged over its cases (cosim.verify.statistics),
and a sequential campaign's stop.

Runs come back in any order; the tests see them in case order. A sequential campaign stops
after the first m cases, m the smallest prefix at which every statistical requirement has
decided, so the verdicts, the files and the point of stopping depend on the plan alone, never
on which worker was quicker: cases past m that happened to run are left out of everything."""

from __future__ import annotations

import numpy as np

from cosim.verify.runner import Outcome
from cosim.verify.statistics import Judgement, judge, sequential
from cosim.verify.testplan import TestPlan
from cosim.verify.verdicts import SATISFIED, Verdict

WORST = 5  # the worst cases shown per statistical requirement


class Stop(Exception):  # noqa: N818 - control flow, not an error: the campaign has decided
    """Raised by the writer when a sequential campaign has decided after `cases` cases."""

    def __init__(self, cases: int):
        self.cases = cases
        super().__init__(f"decided after {cases} cases")


def _applies(plan: TestPlan, rid: str) -> list[int]:
    q = next(q for q in plan.requirements if q.id == rid)
    return [i for i, c in enumerate(plan.cases) if plan.applies(q, c)]


class Tracker:
    """Follows a sequential campaign as its runs come back: stop() says after how many cases
    every statistical requirement has decided (None: not yet)."""

    def __init__(self, plan: TestPlan):
        self.plan = plan
        self.tests = [q for q in plan.requirements if q.statistical]
        self.active = bool(self.tests) and all(q.sequential for q in self.tests)
        self.cases = {q.id: _applies(plan, q.id) for q in self.tests}
        self.seen: dict[int, dict[str, bool]] = {}
        self.prefix = 0  # cases 0..prefix-1 have all come back

    def add(self, outcome: Outcome) -> None:
        self.seen[outcome.index] = {rid: v.verdict == SATISFIED for rid, v in outcome.verdicts}
        while self.prefix in self.seen:
            self.prefix += 1

    def stop(self) -> int | None:
        if not self.active:
            return None
        ends = []
        for q in self.tests:
            ran = [i for i in self.cases[q.id] if i < self.prefix]
            decided = sequential([self.seen[i][q.id] for i in ran], len(self.cases[q.id]), q.probability,
                                 q.confidence)
            if decided is None:
                return None
            ends.append(self.cases[q.id][decided.runs - 1] + 1)  # the case of its deciding run
        return max(ends)


def judgement(plan: TestPlan, q, outcomes: list[Outcome]) -> Judgement:
    """The requirement's verdict over the runs of the cases it applies to, in case order."""
    by_index = {o.index: dict(o.verdicts) for o in outcomes}
    indices = _applies(plan, q.id)
    runs = [by_index[i][q.id].verdict == SATISFIED for i in indices if i in by_index]
    if q.sequential:
        found = sequential(runs, len(indices), q.probability, q.confidence)
        if found is not None:
            return found
    return judge(sum(runs), len(runs), q.probability, q.confidence)


def margins(q, outcomes: list[Outcome]) -> list[tuple[float, Outcome]]:
    """(margin, outcome) of each run the requirement judged with a margin, smallest first."""
    found = []
    for o in outcomes:
        v: Verdict | None = dict(o.verdicts).get(q.id)
        if v is not None and v.margin is not None and np.isfinite(v.margin):
            found.append((float(v.margin), o))
    return sorted(found, key=lambda m: (m[0], m[1].index))


def statistical_results(plan: TestPlan, outcomes: list[Outcome], total: int) -> list[dict]:
    """What verdicts.json says of each statistical requirement; total: the cases the plan has."""
    out = []
    for q in (q for q in plan.requirements if q.statistical):
        j = judgement(plan, q, outcomes)
        found = margins(q, outcomes)
        out.append({"requirement": q.id, "probability": q.probability, "confidence": q.confidence,
                    "sequential": q.sequential, "runs": j.runs, "satisfied": j.satisfied,
                    "estimate": None if j.runs == 0 else j.estimate, "interval": [j.low, j.high], "level": j.level,
                    "verdict": j.verdict, "expected": q.expected, "passed": j.verdict == q.expected,
                    "cases_planned": len(_applies(plan, q.id)),
                    "worst": [{"case": o.case, "margin": m} for m, o in found[:WORST]]})
    return out
