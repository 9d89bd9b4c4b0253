"""Three-valued verdicts, and the run a requirement judges.

A verdict is satisfied, violated or undecided. Violated carries the first violation (the time,
the value there, the bound it broke); undecided means that the part of the run the requirement
speaks of was not reached (the run stopped on an error first) and nothing in what was reached
broke it. Every verdict carries its margin: how far the run stayed from failing, in the
requirement's own unit, >= 0 when nothing broke and < 0 by as much as the worst break (None
where a requirement has no distance, as 'no error')."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.timeline import time_tolerance

SATISFIED, VIOLATED, UNDECIDED = "satisfied", "violated", "undecided"
VERDICTS = (SATISFIED, VIOLATED, UNDECIDED)


@dataclass(frozen=True)
class Violation:
    time: float
    value: float | None  # None where there is no value (an error, or the absence of one)
    bound: float | None = None  # the bound broken there


@dataclass(frozen=True)
class Verdict:
    verdict: str
    first_violation: Violation | None
    margin: float | None
    note: str  # what was found, in a sentence (the report and the JUnit message)


@dataclass(frozen=True)
class RunError:
    """Why a run stopped early: the CosimError's kind, component, variable, time and headline."""

    kind: str
    component: str | None
    variable: str | None
    time: float | None
    message: str


class Run:
    """A case's run as requirements see it: the recorded rows (all of them, or those up to the
    last complete communication point when it stopped on an error) and the error."""

    def __init__(self, result: np.ndarray, start_time: float, stop_time: float, error: RunError | None):
        self.result, self.error = result, error
        self.start_time, self.stop_time = start_time, stop_time
        self.t = result["time"]
        self.tol = float(time_tolerance(stop_time))

    def signal(self, name: str) -> np.ndarray:
        return self.result[name]

    @property
    def reached(self) -> float:
        """The last time the run holds values for (before the start time: nothing)."""
        if self.error is None:
            return self.stop_time
        return float(self.t[-1]) if len(self.t) else -math.inf

    def covers(self, t: float) -> bool:
        return self.reached >= t - self.tol

    def span(self, a: float, b: float, closed: bool = True) -> np.ndarray:
        """The rows with a <= t <= b (or < b), times within the tolerance counting as equal."""
        upper = self.t <= b + self.tol if closed else self.t < b - self.tol
        return np.flatnonzero((self.t >= a - self.tol) & upper)


def judge(t: np.ndarray, values: np.ndarray, slack: np.ndarray, bounds: np.ndarray | None, covered: bool,
          what: str) -> Verdict:
    """The verdict of pointwise slacks (>= 0: satisfied there; NaN counts as broken): violated at
    the first negative one, else satisfied if the rows cover what the requirement speaks of,
    else undecided. `what` names the requirement's test for the note."""
    slack = np.where(np.isnan(slack), -math.inf, slack)
    margin = float(slack.min()) if slack.size else None
    broken = np.flatnonzero(slack < 0)
    if broken.size:
        k = int(broken[0])
        bound = None if bounds is None else float(bounds[k])
        v = Violation(float(t[k]), float(values[k]), bound)
        return Verdict(VIOLATED, v, margin, f"{what}: {shown(v.value)} at t = {shown(v.time)} s"
                       + (f" (bound {shown(bound)})" if bound is not None else ""))
    if not covered or margin is None:
        return Verdict(UNDECIDED, None, margin, f"{what}: not reached (the run stopped before)")
    return Verdict(SATISFIED, None, margin, f"{what}: margin {shown(margin)}")


def combine(verdicts: list[Verdict], what: str, covered: bool = True) -> Verdict:
    """Several tests of one requirement (a settle test per reference step): violated at the
    earliest violation of any, else undecided if any is or if the run did not cover the window
    (steps it never reached were never tested), else satisfied; the smallest margin."""
    if not covered and not any(v.verdict == VIOLATED for v in verdicts):
        margins = [v.margin for v in verdicts if v.margin is not None]
        return Verdict(UNDECIDED, None, min(margins) if margins else None,
                       f"{what}: the run stopped before the window's end (what came after is not tested)")
    if not verdicts:
        return Verdict(UNDECIDED, None, None, f"{what}: nothing to test in the window")
    margins = [v.margin for v in verdicts if v.margin is not None]
    margin = min(margins) if margins else None
    violated = [v for v in verdicts if v.verdict == VIOLATED]
    if violated:
        first = min(violated, key=lambda v: v.first_violation.time)
        return Verdict(VIOLATED, first.first_violation, margin, first.note)
    undecided = [v for v in verdicts if v.verdict == UNDECIDED]
    if undecided:
        return Verdict(UNDECIDED, None, margin, undecided[0].note)
    return Verdict(SATISFIED, None, margin, f"{what}: {len(verdicts)} test{'s' if len(verdicts) > 1 else ''}, "
                   f"smallest margin {shown(margin)}")


def shown(x: float | None) -> str:
    """A number for a person: 6 significant digits."""
    if x is None:
        return "-"
    return f"{x:.6g}"


def json_number(x: float | None) -> float | None:
    """JSON has no NaN or infinity: those are written as null."""
    return None if x is None or not math.isfinite(x) else float(x)
