"""Statistical requirements: a requirement with `probability = p` (and `confidence = c`, default
0.95) is judged over the cases it applies to, not on each: with k of n runs satisfied,

    satisfied   when the lower Clopper-Pearson bound of P(satisfied) is at least p
    violated    when the upper bound is below p
    undecided   otherwise (more runs are needed to tell)

from the exact two-sided interval at level c (scipy's beta quantiles), so a decision is wrong with
probability at most (1 - c) / 2. A run that stopped before it could be judged (undecided) counts
as not satisfied: the estimate is of P(satisfied), never flattered by what was not seen.

With `sequential = true` the campaign looks at the first n_j cases (in case order) for
n_j = LOOKS[0], twice that, ... and stops when every sequential requirement is decided. Look j
uses the level 1 - (1 - c) 2^-(j+1) (alpha spending): the chance that any look decides wrongly
is at most (1 - c) / 2 summed over all looks, the fixed test's, whatever the number of looks
(tests/test_campaigns.py measures it by simulation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import beta

from cosim.verify.verdicts import SATISFIED, UNDECIDED, VIOLATED

FIRST_LOOK = 10  # cases at the first look of a sequential test


@dataclass(frozen=True)
class Judgement:
    """A statistical requirement's verdict over n runs."""

    verdict: str
    runs: int
    satisfied: int
    estimate: float  # k / n
    low: float  # the interval at the level used
    high: float
    level: float


def interval(k: int, n: int, level: float) -> tuple[float, float]:
    """The exact (Clopper-Pearson) two-sided interval of a binomial proportion, k of n, by its
    closed form in beta quantiles (what scipy's binomtest(k, n).proportion_ci(method="exact")
    finds by root-finding, a hundred times slower)."""
    a = (1.0 - level) / 2.0
    low = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1.0 - a, k + 1, n - k))
    return low, high


def judge(k: int, n: int, probability: float, level: float) -> Judgement:
    if n == 0:
        return Judgement(UNDECIDED, 0, 0, float("nan"), 0.0, 1.0, level)
    low, high = interval(k, n, level)
    verdict = SATISFIED if low >= probability else VIOLATED if high < probability else UNDECIDED
    return Judgement(verdict, n, k, k / n, low, high, level)


def look_sizes(count: int) -> list[int]:
    """The numbers of cases a sequential test looks at: FIRST_LOOK, doubling, and count."""
    sizes, n = [], FIRST_LOOK
    while n < count:
        sizes.append(n)
        n *= 2
    return [*sizes, count]


def look_level(confidence: float, look: int) -> float:
    """The level of look j (from 0): its share of the error 1 - confidence is 2^-(j+1)."""
    return 1.0 - (1.0 - confidence) * 2.0 ** -(look + 1)


def sequential(outcomes: list[bool], total: int, probability: float, confidence: float) -> Judgement | None:
    """The sequential test of a campaign of `total` runs, over the first of them in order (True:
    satisfied): its judgement at the first look that decides, or at the last look if that is
    reached; None while undecided with looks to come. A decision stands: later runs are not seen."""
    k = np.cumsum(np.asarray(outcomes, dtype=int))
    verdict = None
    for j, n in enumerate(look_sizes(total)):
        if n > len(outcomes):
            return None
        verdict = judge(int(k[n - 1]), n, probability, look_level(confidence, j))
        if verdict.verdict != UNDECIDED:
            return verdict
    return verdict
