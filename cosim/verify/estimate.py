"""How long a plan will take, known before the rest of it runs: its first case is run here,
judged and its files made (its outcome is the plan's first), and the time a case takes (its
second run), with the time the system took to load, times the cases over the workers is the
estimate. A plan whose estimate is
over --max-time is refused with its estimate and the ways to go on: a campaign of hours is a
decision, not an accident."""

from __future__ import annotations

import argparse
import math
import re
import time
from dataclasses import dataclass

from cosim.base.progress import duration_text
from cosim.base.refusal import Refusal
from cosim.verify.runner import Job, Outcome, release, run_case, simulation

MAX_TIME = 3600.0  # s: the default of --max-time


@dataclass(frozen=True)
class Estimate:
    setup: float  # s to load the system, once a worker
    per_case: float  # s a case takes, judged and its files made (the first, measured here)
    cases: int
    workers: int

    @property
    def seconds(self) -> float:
        return self.setup + self.cases * self.per_case / self.workers

    def text(self) -> str:
        a_case = duration_text(self.per_case) if self.per_case >= 1 else f"{1000 * self.per_case:.0f} ms"
        return f"about {duration_text(self.seconds)} ({a_case} a case here)"


REPEAT_BUDGET = 0.5  # s: a short case is timed again while its runs stay within this
MAX_REPEATS = 5


def first_case(folder: str, job: Job) -> tuple[Outcome, float, float]:
    """The first case run here: (its outcome, seconds to load the system, seconds a case takes).
    The case runs at least twice, and the runs after the first are timed: the first pays for cold
    caches and first calls (twice the time of the others, measured on the UUV loop). A short case
    runs again while its runs take under REPEAT_BUDGET in all (at most MAX_REPEATS times), and the
    fastest is the estimate's: the second run alone was still about 2x a worker's steady case (the
    UUV loop's 120 s case: 11.8 ms against 5.6), which doubled a campaign's estimate. Its instances
    are freed afterwards: pool workers forked from here build their own."""
    started = time.perf_counter()
    simulation(folder, job.settings)
    loaded = time.perf_counter()
    try:
        outcome = run_case(folder, job)
        if outcome.error is not None:  # a case that stopped on an error rebuilt its Simulation: once is enough
            return outcome, loaded - started, time.perf_counter() - loaded
        times: list[float] = []
        while not times or (len(times) < MAX_REPEATS and sum(times) + times[-1] < REPEAT_BUDGET):
            again = time.perf_counter()
            run_case(folder, job)
            times.append(time.perf_counter() - again)
    finally:
        release()
    return outcome, loaded - started, min(times)


def max_time(text: str) -> float:
    """--max-time, an argparse type: seconds, or a number with s, min or h ('90min', '6h')."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]+)?)\s*(s|min|h)?\s*", text)
    if not m or not float(m[1]) > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: give a positive duration in seconds, or with s, min or h "
                                         "(e.g. 90min, 6h)")
    return float(m[1]) * {"s": 1, None: 1, "min": 60, "h": 3600}[m[2]]


def check(estimate: Estimate, limit: float, plan_name: str) -> None:
    if estimate.seconds <= limit:
        return
    hours = math.ceil(estimate.seconds * 1.2 / 3600)
    raise Refusal(f"{plan_name}: {estimate.cases} cases on {estimate.workers} worker(s) would take "
                  f"{estimate.text()}, more than --max-time {duration_text(limit)}; nothing was written. To go "
                  f"on: --max-time {hours}h, fewer cases (--cases GLOB, a smaller [matrix] or [random] count), a "
                  "shorter stop_time or a larger step, or more workers (--dask ADDR)")
