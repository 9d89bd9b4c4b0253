"""What a loop must do, by kind, each judged on a case's run (cosim.verify.verdicts).

    bound      signal within [min, max] at every point of the window
    settle     after each step of `reference`, signal within the band of it from `within`
               seconds on until the next step (or for `hold` seconds); the band is `band`, or
               `band_rel` times the size of the step
    overshoot  after each step, signal past the new reference by at most max_rel times the step
    integral   IAE, ISE or ITAE of signal - reference over the window at most `max`
    tube       signal inside a tube around a column of a reference CSV (csv-compare style: each
               reference point spans +-time_tol in time and +-max(abs_tol, rel_tol |y|) in value)
    error      the run ends without an error ('none'), or with one ('error', of `component`)
    stl        a temporal-logic `formula` (cosim.verify.stl): its robustness at the window's start >= 0

Steps: the run's start is a step from the signal's first value to the reference's (the first
dive of a mission), and so is every change of the recorded reference inside the window; a
step's test lasts until the next one. Requirements read the values a run recorded: the FMUs'
own ('comp.var'), a system input by name, or what a fault delivered ('delivered:comp.var')."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import cumulative_trapezoid

from cosim.base.refusal import Refusal
from cosim.verify import stl
from cosim.verify.verdicts import SATISFIED, UNDECIDED, VIOLATED, Run, Verdict, Violation, combine, judge, shown


class RequirementError(Refusal):
    """A requirement's values break its kind's rules; `problems` lists every one."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("; ".join(problems))


@dataclass(frozen=True, kw_only=True)
class Requirement:
    id: str
    text: str = ""
    kind: str = ""
    cases: tuple[str, ...] = ("*",)  # glob patterns over case names
    window: tuple[float, float] | None = None
    # statistical (cosim.verify.statistics): judged over the cases, P(satisfied) >= probability
    probability: float | None = None
    confidence: float = 0.95
    sequential: bool = False
    expected: str = SATISFIED  # a statistical requirement's expected verdict (a case's is in its [case.expect])

    def __post_init__(self):
        found = self.statistical_problems() + self.problems()
        if found:
            raise RequirementError(found)

    @property
    def statistical(self) -> bool:
        return self.probability is not None

    def statistical_problems(self) -> list[str]:
        found = []
        if self.probability is not None and not 0 < self.probability < 1:
            found.append(f"probability = {self.probability}: must lie between 0 and 1")
        if not 0.5 <= self.confidence < 1:
            found.append(f"confidence = {self.confidence}: must lie in [0.5, 1)")
        if self.probability is None and (self.sequential or self.confidence != 0.95 or self.expected != SATISFIED):
            found.append("sequential, confidence, expected: only for a statistical requirement (give probability)")
        if self.expected not in (SATISFIED, VIOLATED, UNDECIDED):
            found.append(f"expected = {self.expected!r}: one of {SATISFIED}, {VIOLATED}, {UNDECIDED}")
        return found

    def problems(self) -> list[str]:
        """What is wrong with its values, every finding (a kind's own rules)."""
        return []

    def signals(self) -> list[str]:
        """The recorded signals it reads."""
        return [getattr(self, name) for name in ("signal", "reference") if getattr(self, name, None)]

    def limits(self, run: Run) -> tuple[float, float]:
        t0, t1 = self.window or (run.start_time, run.stop_time)
        return t0, t1

    def evaluate(self, run: Run) -> Verdict:
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True)
class Bound(Requirement):
    signal: str
    min: float | None = None
    max: float | None = None

    def problems(self) -> list[str]:
        if self.min is None and self.max is None:
            return ["min, max: a bound needs at least one"]
        if self.min is not None and self.max is not None and not self.min < self.max:
            return [f"min = {self.min} is not below max = {self.max}"]
        return []

    def evaluate(self, run: Run) -> Verdict:
        t0, t1 = self.limits(run)
        rows = run.span(t0, t1)
        s = run.signal(self.signal)[rows]
        below = s - self.min if self.min is not None else np.full(s.shape, math.inf)
        above = self.max - s if self.max is not None else np.full(s.shape, math.inf)
        bounds = np.where(below < above, self.min if self.min is not None else np.nan,
                          self.max if self.max is not None else np.nan)
        return judge(run.t[rows], s, np.minimum(below, above), bounds, run.covers(t1), self.signal)


def steps(run: Run, signal: np.ndarray, reference: np.ndarray, t0: float, t1: float) -> list[tuple]:
    """The tests of settle and overshoot: (row it starts, the reference before, the reference
    after, the time the next starts (or t1)) for the run's start and each change of the reference."""
    rows = run.span(t0, t1)
    if not rows.size:
        return []
    starts = []
    if rows[0] == 0 and signal[0] != reference[0]:
        starts.append((0, float(signal[0])))
    changed = rows[(rows > 0) & (reference[rows] != reference[np.maximum(rows - 1, 0)])]
    starts += [(int(k), float(reference[k - 1])) for k in changed]
    out = []
    for j, (k, before) in enumerate(starts):
        end = float(run.t[starts[j + 1][0]]) if j + 1 < len(starts) else t1
        out.append((k, before, float(reference[k]), end))
    return out


@dataclass(frozen=True, kw_only=True)
class Settle(Requirement):
    signal: str
    reference: str
    within: float
    band: float | None = None
    band_rel: float | None = None
    hold: float | None = None

    def problems(self) -> list[str]:
        out = [] if (self.band is None) != (self.band_rel is None) else \
            ["band, band_rel: give one of them (absolute, or relative to the step)"]
        values = {name: getattr(self, name) for name in ("within", "band", "band_rel", "hold")}
        return out + [f"{name} = {v}: must be positive" for name, v in values.items() if v is not None and not v > 0]

    def width(self, before: float, after: float) -> float:
        return self.band if self.band is not None else self.band_rel * abs(after - before)

    def evaluate(self, run: Run) -> Verdict:
        t0, t1 = self.limits(run)
        s, r = run.signal(self.signal), run.signal(self.reference)
        tests = []
        for k, before, after, end in steps(run, s, r, t0, t1):
            start = float(run.t[k])
            a = start + self.within
            b = min(end, a + self.hold) if self.hold is not None else end
            what = f"the step at t = {shown(start)} s to {shown(after)}"
            if a >= b - run.tol:
                tests.append(Verdict(UNDECIDED, None, None, f"{what}: the next step comes before {shown(a)} s"))
                continue
            rows = run.span(a, b, closed=b >= t1 - run.tol)
            band = self.width(before, after)
            err = np.abs(s[rows] - r[rows])
            bounds = r[rows] + np.where(s[rows] >= r[rows], band, -band)
            tests.append(judge(run.t[rows], s[rows], band - err, bounds, run.covers(b),
                               f"{what}: {self.signal} outside +-{shown(band)} after {shown(self.within)} s"))
        return combine(tests, f"{self.signal} settles on {self.reference}", run.covers(t1))


@dataclass(frozen=True, kw_only=True)
class Overshoot(Requirement):
    signal: str
    reference: str
    max_rel: float

    def problems(self) -> list[str]:
        return [] if self.max_rel >= 0 else [f"max_rel = {self.max_rel}: must be >= 0"]

    def evaluate(self, run: Run) -> Verdict:
        t0, t1 = self.limits(run)
        s, r = run.signal(self.signal), run.signal(self.reference)
        tests = []
        for k, before, after, end in steps(run, s, r, t0, t1):
            size = after - before
            if size == 0:
                continue
            rows = run.span(float(run.t[k]), end, closed=end >= t1 - run.tol)
            past = (s[rows] - r[rows]) * math.copysign(1.0, size) / abs(size)
            bounds = r[rows] + self.max_rel * size
            tests.append(judge(run.t[rows], s[rows], self.max_rel - past, bounds, run.covers(end),
                               f"the step at t = {shown(float(run.t[k]))} s to {shown(after)}: overshoot above "
                               f"{shown(100 * self.max_rel)} %"))
        return combine(tests, f"{self.signal} overshoots {self.reference}", run.covers(t1))


INTEGRALS = ("IAE", "ISE", "ITAE")


@dataclass(frozen=True, kw_only=True)
class Integral(Requirement):
    signal: str
    reference: str
    of: str
    max: float

    def problems(self) -> list[str]:
        return ([] if self.of in INTEGRALS else [f"of = {self.of!r}: one of {', '.join(INTEGRALS)}"]) + \
            ([] if self.max > 0 else [f"max = {self.max}: must be positive"])

    def running(self, run: Run) -> tuple[np.ndarray, np.ndarray]:
        """(times, the integral from the window's start to each): trapezoids between the
        recorded points; ITAE weighs by the time since the window's start."""
        t0, t1 = self.limits(run)
        rows = run.span(t0, t1)
        t, e = run.t[rows], run.signal(self.signal)[rows] - run.signal(self.reference)[rows]
        f = {"IAE": np.abs(e), "ISE": e * e, "ITAE": (t - t0) * np.abs(e)}[self.of]
        return t, (cumulative_trapezoid(f, t, initial=0.0) if t.size else t)

    def evaluate(self, run: Run) -> Verdict:
        t, j = self.running(run)
        # the integral only grows: a partial run that exceeds max already broke it
        return judge(t, j, self.max - j, np.full(j.shape, self.max), run.covers(self.limits(run)[1]),
                     f"{self.of} of {self.signal} - {self.reference}")


@dataclass(frozen=True, kw_only=True)
class Tube(Requirement):
    signal: str
    file: str  # a CSV with a time column first, relative to the plan
    column: str
    abs_tol: float = 0.0
    rel_tol: float = 0.0
    time_tol: float = 0.0
    reference_data: tuple = field(default=(), compare=False, repr=False)  # (times, values), read by the plan

    def problems(self) -> list[str]:
        return [f"{name} = {getattr(self, name)}: must be >= 0" for name in ("abs_tol", "rel_tol", "time_tol")
                if not getattr(self, name) >= 0]

    def envelope(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the tube at times t (inside the reference's time span): over the
        reference's values in [t - time_tol, t + time_tol] (its points there and the line
        between them at both ends), the least y - d and the greatest y + d, d = max(abs_tol,
        rel_tol |y|) (both increase with y, so the points and the ends are where they peak)."""
        tr, yr = self.reference_data
        lo_y = yr - np.maximum(self.abs_tol, self.rel_tol * np.abs(yr))
        hi_y = yr + np.maximum(self.abs_tol, self.rel_tol * np.abs(yr))
        lower, upper = np.interp(t, tr, lo_y), np.interp(t, tr, hi_y)
        if self.time_tol > 0:
            for end in (t - self.time_tol, t + self.time_tol):
                lower = np.minimum(lower, np.interp(end, tr, lo_y))
                upper = np.maximum(upper, np.interp(end, tr, hi_y))
            first = np.searchsorted(tr, t - self.time_tol, side="left")
            last = np.searchsorted(tr, t + self.time_tol, side="right")
            lower = np.minimum(lower, range_extreme(lo_y, first, last, np.minimum))
            upper = np.maximum(upper, range_extreme(hi_y, first, last, np.maximum))
        return lower, upper

    def evaluate(self, run: Run) -> Verdict:
        t0, t1 = self.limits(run)
        tr = self.reference_data[0]
        rows = run.span(max(t0, float(tr[0])), min(t1, float(tr[-1])))
        t, s = run.t[rows], run.signal(self.signal)[rows]
        lower, upper = self.envelope(t)
        slack = np.minimum(upper - s, s - lower)
        bounds = np.where(s > upper, upper, lower)
        verdict = judge(t, s, slack, bounds, run.covers(t1), f"{self.signal} in the tube of {self.file}:{self.column}")
        if verdict.verdict == SATISFIED and (tr[0] > t0 + run.tol or tr[-1] < t1 - run.tol):
            return Verdict(UNDECIDED, None, verdict.margin, f"{self.file} covers [{shown(float(tr[0]))}, "
                           f"{shown(float(tr[-1]))}] s only, not the window [{shown(t0)}, {shown(t1)}] s")
        return verdict


def range_extreme(values: np.ndarray, first: np.ndarray, last: np.ndarray, op) -> np.ndarray:
    """op (np.minimum or np.maximum) over values[first[i]:last[i]] for each i (inf-filled where
    empty): a sparse table of power-of-two runs, two lookups per range."""
    fill = math.inf if op is np.minimum else -math.inf
    table = [values]  # table[k][i]: op over values[i:i + 2**k]
    while (1 << len(table)) <= len(values):
        half = 1 << (len(table) - 1)
        table.append(op(table[-1][:-half], table[-1][half:]))
    length = last - first
    out = np.full(first.shape, fill)
    ok = length > 0
    level = np.zeros(first.shape, dtype=int)
    level[ok] = np.floor(np.log2(length[ok])).astype(int)
    for k in np.unique(level[ok]):
        sel = ok & (level == k)
        row = table[k]
        out[sel] = op(row[first[sel]], row[last[sel] - (1 << k)])
    return out


@dataclass(frozen=True, kw_only=True)
class Error(Requirement):
    expect: str = "none"  # 'none' or 'error'
    component: str | None = None  # with 'error': the component that must report it

    def problems(self) -> list[str]:
        return ([] if self.expect in ("none", "error") else [f"expect = {self.expect!r}: 'none' or 'error'"]) + \
            (["component: only with expect = 'error'"] if self.component is not None and self.expect != "error" else [])

    def evaluate(self, run: Run) -> Verdict:
        t0, t1 = self.limits(run)
        e = run.error
        at = None if e is None or e.time is None else float(e.time)
        if self.expect == "none":
            if e is None or (at is not None and at > t1 + run.tol):
                return Verdict(SATISFIED, None, None, "no error")
            if at is not None and at < t0 - run.tol:
                return Verdict(UNDECIDED, None, None, f"the run stopped at t = {shown(at)} s, before the window")
            return Verdict(VIOLATED, Violation(at if at is not None else t0, None), None, e.message)
        if e is None:
            return Verdict(VIOLATED, Violation(run.stop_time, None), None, "the run ended without an error")
        inside = at is None or t0 - run.tol <= at <= t1 + run.tol
        if inside and self.component in (None, e.component):
            return Verdict(SATISFIED, None, None, f"expected error: {e.message}")
        why = (f"the error came from {e.component}, not {self.component}" if inside else
               f"the error came at t = {shown(at)} s, outside the window")
        return Verdict(VIOLATED, Violation(at if at is not None else t0, None), None, f"{why}: {e.message}")


@dataclass(frozen=True, kw_only=True)
class Stl(Requirement):
    formula: str  # always[0,10](abs(plant.z - mission.z_ref) <= 0.5), ... (docs/verify.md)

    def problems(self) -> list[str]:
        return stl.problems(self.formula)

    def signals(self) -> list[str]:
        return stl.parse(self.formula).signals()

    def evaluate(self, run: Run) -> Verdict:
        return stl.verdict(stl.parse(self.formula), run, *self.limits(run))


KINDS: dict[str, type[Requirement]] = {"bound": Bound, "settle": Settle, "overshoot": Overshoot,
                                        "integral": Integral, "tube": Tube, "error": Error, "stl": Stl}
__all__ = ["KINDS", "Requirement", "SATISFIED", "VIOLATED", "UNDECIDED", *(c.__name__ for c in KINDS.values())]
