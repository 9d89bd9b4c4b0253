"""One vocabulary for what a run is judged by: the metrics of a candidate (docs/models.md 4),
which of them NSGA-II minimises, and how each is named where it appears (the metric key of
the evaluator and checkpoints, the column of pareto.csv and of the paper's Table 5, the key
`vdsiflc pick` takes, its unit, its label in figures and reports, what a failed candidate scores).
Tuning, pick, the reproduce report and the fidelity findings all read it here."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vdsiflc.metrics import StepSummary, step_summary


@dataclass(frozen=True)
class Metric:
    key: str  # in Evaluation.metrics, checkpoints and tuning configurations ([constraints], [penalty])
    column: str  # in pareto.csv, which has the paper's Table 5 columns
    pick: tuple[str, ...]  # what `vdsiflc pick --weights/--max` accepts for it
    unit: str
    label: str  # in figures and reports
    penalty: float | None  # what a failed or diverged candidate scores, if it is an objective
    objective: bool  # minimised by NSGA-II


METRICS = (
    Metric("settling_time", "t_s", ("ts", "t_s"), "s", "t_s [s]", 240.0, True),
    Metric("itae", "ITAE", (), "m s^2", "ITAE", 1e7, True),
    Metric("q_max", "q_max", ("q",), "rad/s", "|q|_max [rad/s]", 10.0, True),
    Metric("theta_max_deg", "theta_max_deg", ("theta",), "deg", "|theta|_max [deg]", None, False),
)
OBJECTIVES = tuple(m.key for m in METRICS if m.objective)  # all minimised, in this order everywhere
METRIC_KEYS = tuple(m.key for m in METRICS)
LOG_ITAE = "log_ITAE"  # pareto.csv's and Table 5's ln ITAE, beside ITAE itself
PARETO_COLUMNS = ("t_s", "ITAE", LOG_ITAE, "q_max", "theta_max_deg")  # the metric columns of pareto.csv
PICK_KEYS = {**{k: m.column for m in METRICS for k in m.pick}, "itae": LOG_ITAE}  # `pick`: the normalised ln ITAE
PENALTIES = {**{m.key: m.penalty for m in METRICS if m.penalty is not None}, "constraint": 1e3}


def candidate_metrics(result) -> dict[str, float]:
    """The metrics of a run (keys METRIC_KEYS) from its mission metrics: t_s (2 %, the slowest
    step), ITAE (from the start; for a single-step scenario, t is measured from the step),
    |q|_max, and |theta|_max in degrees (for constraints). A one-step scenario is the paper's
    set-up; a mission (several steps) works the same way. The same numbers as
    vdsiflc.metrics.mission_metrics, without its other readings."""
    return summary_metrics(step_summary(result))


def summary_metrics(summary: StepSummary) -> dict[str, float]:
    """candidate_metrics of a run from its StepSummary (vdsiflc.metrics.step_summary)."""
    return {"settling_time": summary.settling_time, "itae": summary.itae, "q_max": summary.q_max,
            "theta_max_deg": summary.theta_max_deg}


def pareto_columns(metrics: dict[str, float]) -> dict[str, float]:
    """A candidate's metrics (METRIC_KEYS of `metrics`) as the columns of pareto.csv (and of Table 5)."""
    row = {m.column: metrics[m.key] for m in METRICS}
    row[LOG_ITAE] = math.log(metrics["itae"])
    return {c: row[c] for c in PARETO_COLUMNS}


def combined(values: list[float], how: str, quantile: float = 0.9) -> float:
    """One metric of a robust run over its seas: their mean, the worst (largest: every metric is
    minimised or bounded from above) or a quantile (linear between the seas' values)."""
    if how == "mean":
        return float(np.mean(values))
    if how == "worst":
        return float(np.max(values))
    return float(np.quantile(values, quantile))


def worst_key(key: str) -> str:
    """Where a robust run keeps a metric's worst sea (Evaluation.metrics, checkpoints)."""
    return f"{key}_worst"


def robust_columns(tag: str) -> list[str]:
    """pareto.csv's metric columns of a robust run: per column the combined value (suffix tag:
    mean, worst, q90) and the worst sea's."""
    return [f"{c}_{t}" for c in PARETO_COLUMNS for t in dict.fromkeys((tag, "worst"))]


def robust_pareto_columns(metrics: dict[str, float], tag: str) -> dict[str, float]:
    """A robust candidate's metrics as robust_columns(tag), and under the plain column names the
    combined values (what NSGA-II minimised, what `vdsiflc pick` weighs)."""
    plain = pareto_columns(metrics)
    worst = pareto_columns({k: metrics[worst_key(k)] for k in METRIC_KEYS})
    return {**plain, **{f"{c}_{tag}": plain[c] for c in PARETO_COLUMNS},
            **{f"{c}_worst": worst[c] for c in PARETO_COLUMNS}}
