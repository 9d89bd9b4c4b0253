"""A difference between our results and the paper's, as data: the numbers it concerns (the
paper's value each), ours under the literal reading (the shipped default) and under each
hypothesis (a reading the paper's text allows), and the rules that turn them into verdicts.
Every number comes from runs of the FMUs, so each verdict is recomputed on every reproduce."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

STRONG_X10 = 50.0  # sigma_w_strong that matches Table 7's magnitude (docs/models.md 1.2)
# what the findings read of a run: the columns of vdsiflc.metrics.mission_metrics, and the command
# (whether it reverses); a loop recording only these steps the same and costs less per run
MEASURED = ["mission.z_ref", "mission.strong", "plant.z", "plant.q", "plant.theta", "controller.u"]


@dataclass(frozen=True)
class Number:
    label: str
    paper: float
    count: bool = False  # a count matches only when equal
    log: bool = False  # the value is the natural logarithm of the quantity (ln ITAE): matched on the quantity


def within(value: float, paper: float, about: float) -> bool:
    """A quantity within `about` (relative) of the paper's."""
    return abs(value - paper) <= about * abs(paper)


def within_log(ln_value: float, ln_paper: float, about: float) -> bool:
    """A quantity given by its logarithm within `about` of the paper's: |ln ratio| <= ln(1 + about).
    The band on the logarithm itself (15 % of 14.5, a factor of 9 in ITAE) could barely fail."""
    return abs(ln_value - ln_paper) <= math.log1p(about)


@dataclass
class Hypothesis:
    label: str
    why: str  # what in the paper suggests it
    values: list[float]
    fitted: bool = False  # a value of it was chosen to meet one of the paper's numbers


@dataclass(frozen=True)
class MissionRuns:
    """The literal reading on the paper mission as `vdsiflc reproduce` ran it for Tables 6-7: the
    results and their metrics by name (vdsiflc, siflc_a, siflc_b, vdsiflc_strong50 and
    siflc_b_strong50 at sigma_w_strong = STRONG_X10, vdsiflc_lag and vdsiflc_lag_strong50 at
    scale_tau = 1), and SIFLC-A's K_s. The findings start from these instead of running them again."""
    results: dict
    metrics: dict
    k_a: float


@dataclass
class Finding:
    key: str
    title: str
    numbers: list[Number]
    literal: list[float]
    hypotheses: list[Hypothesis]
    facts: dict = field(default_factory=dict)  # computed numbers its notes state (vdsiflc.documents.differences)


def matches(number: Number, value: float, about: float) -> bool:
    """Within `about` (relative) of the paper's value, for a logarithm the quantity's; a count only
    when equal."""
    if number.count:
        return value == number.paper
    return within_log(value, number.paper, about) if number.log else within(value, number.paper, about)


def number_verdict(number: Number, before: float, after: float, about: float) -> str:
    """'match'; 'closer' if the gap to the paper is at most half the literal reading's; else 'no'."""
    if matches(number, after, about):
        return "match"
    return "closer" if abs(after - number.paper) <= 0.5 * abs(before - number.paper) else "no"


def _lost(finding: Finding, values: list[float], about: float) -> list[str]:
    """The numbers the literal reading matches and these values do not."""
    return [n.label for n, before, after in zip(finding.numbers, finding.literal, values, strict=True)
            if matches(n, before, about) and not matches(n, after, about)]


def hypothesis_verdict(finding: Finding, values: list[float], about: float) -> str:
    """'explains' when every number the literal reading misses now matches and none it matched is
    lost; 'partly' when some move to or toward the paper; 'no' otherwise. Each with its reasons."""
    explained, closer, missed = [], [], []
    lost = _lost(finding, values, about)
    for n, before, after in zip(finding.numbers, finding.literal, values, strict=True):
        v = number_verdict(n, before, after, about)
        if matches(n, before, about):
            continue
        if v == "match":
            explained.append(n.label)
        else:
            (closer if v == "closer" else missed).append(n.label)
    head = "explains" if explained and not (closer or missed or lost) else (
        "partly" if explained or closer else "no")
    shown = (("matches", explained), ("closer", closer), ("not", missed), ("loses", lost))
    parts = [f"{what}: {', '.join(labels)}" for what, labels in shown if labels and (head != "no" or what == "loses")]
    return head + (f" ({'; '.join(parts)})" if parts else "")


def unexplained(finding: Finding, about: float) -> list[str]:
    """The numbers that neither the literal reading nor any hypothesis that was not fitted brings
    to the paper's without losing another: each with the nearest value we reached, under which
    reading and at what price, or with the fitted readings that alone match it."""
    out = []
    for i, n in enumerate(finding.numbers):
        tried = [Hypothesis("the literal reading", "", finding.literal)] + finding.hypotheses
        clean = [h for h in tried if matches(n, h.values[i], about) and not _lost(finding, h.values, about)]
        if any(not h.fitted for h in clean):
            continue
        if clean:
            out.append(f"{n.label} (matched only by readings fitted to the paper: {', '.join(h.label for h in clean)})")
            continue
        h = min(tried, key=lambda h: abs(h.values[i] - n.paper))
        lost = _lost(finding, h.values, about)
        out.append(f"{n.label} (paper {fmt(n, n.paper)}; nearest ours {fmt(n, h.values[i])}, {h.label}"
                   + (f", which loses {', '.join(lost)})" if lost else ")"))
    return out


def fmt(number: Number, value: float) -> str:
    if number.count:
        return f"{value:.0f}"
    return "inf" if math.isinf(value) else f"{value:.4f}"


def extremum_time(r, a: float, b: float) -> float:
    """When, after a, the pitch rate's extremum over [a, b) comes."""
    m = (r["time"] >= a) & (r["time"] < b)
    return float(r["time"][m][np.argmax(np.abs(r["plant.q"][m]))] - a)
