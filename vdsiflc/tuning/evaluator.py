"""One candidate = one co-simulation run of the tuning scenario with the candidate's start
values for the controller FMU, or, for a robust configuration ([seas]), one run per sea, the
same seas for every candidate, each metric then combined over them (and its worst sea kept).
An evaluator is made once per worker: it keeps its FMU instances (cosim resets them between
runs) and never reloads an FMU per candidate.

A candidate whose run fails (an FMU error, a non-finite value) or diverges (|z_ref - z|
beyond the configured bound) scores the configured penalty on every objective and a
constraint violation, with the reason kept."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import CosimError
from cosim.simulation import NATIVE
from vdsiflc.depth_loop import DepthLoop, ParameterRuleError
from vdsiflc.metrics import step_summary
from vdsiflc.objectives import METRIC_KEYS, OBJECTIVES, combined, summary_metrics, worst_key
from vdsiflc.product_fmus import DEFAULT_OUT
from vdsiflc.scenario import load_scenario
from vdsiflc.tuning.config import TuningConfig

RECORD = ["mission.z_ref", "mission.strong", "plant.z", "plant.q", "plant.theta"]  # what the metrics read


@dataclass(frozen=True)
class Evaluation:
    metrics: dict[str, float]      # vdsiflc.objectives.METRIC_KEYS
    objectives: tuple[float, ...]  # OBJECTIVES, penalised where needed
    constraints: tuple[float, ...]  # <= 0 is feasible, one per configured constraint
    reason: str | None = None      # why the candidate was penalised


class CandidateEvaluator:
    def __init__(self, config: TuningConfig, fmu_dir: Path = DEFAULT_OUT, kernel: str = NATIVE):
        self.config = config
        self.scenario = load_scenario(config.scenario)
        self.base = dict(config.fixed)  # over the FMU's defaults
        self.loop = DepthLoop(step=config.step, record=RECORD, fmu_dir=fmu_dir, kernel=kernel)

    def penalised(self, reason: str, metrics: dict | None = None) -> Evaluation:
        c = self.config
        keys = [*METRIC_KEYS, *map(worst_key, METRIC_KEYS)] if c.seas else METRIC_KEYS  # a robust row has both
        return Evaluation(metrics or dict.fromkeys(keys, math.nan),
                          tuple(c.penalty_for(k) for k in OBJECTIVES),
                          tuple(c.penalty_for("constraint") for _ in c.constraints), reason)

    def __call__(self, values: dict[str, float]) -> Evaluation:
        seas = self.config.seas
        if seas is None:
            return self._one_sea(values)
        per_sea = []
        for plant in seas.plant_values():
            e = self._one_sea(values, plant)
            if e.reason:  # one sea that fails or diverges fails the candidate
                sea = ", ".join(f"{k} {v:g}" for k, v in plant.items())
                return self.penalised(f"sea ({sea}): {e.reason}")
            per_sea.append(e.metrics)
        m = {k: combined([p[k] for p in per_sea], seas.combine, seas.quantile) for k in METRIC_KEYS}
        m.update({worst_key(k): max(p[k] for p in per_sea) for k in METRIC_KEYS})
        g = tuple(m[k] - limit for k, limit in self.config.constraints.items())
        return Evaluation(m, tuple(m[k] for k in OBJECTIVES), g)

    def _one_sea(self, values: dict[str, float], plant: dict | None = None) -> Evaluation:
        try:
            result = self.loop.run(self.scenario, {**self.base, **values}, plant, columns=True)
        except ParameterRuleError as exc:  # refused before the run, in the FMU's words
            return self.penalised(f"run refused: {'; '.join(str(exc).splitlines()[1:])}")
        except CosimError as exc:  # its first line says where, and why in the FMU's own words
            return self.penalised(f"run failed: {str(exc).splitlines()[0]}")
        summary = step_summary(result)  # one pass: the divergence check's max |e| and the metrics
        bound = self.config.max_depth_error
        if not math.isfinite(summary.max_error) or summary.max_error > bound:
            return self.penalised(f"diverged: |z_ref - z| reached {summary.max_error:.3g} m (bound {bound:g} m)")
        m = summary_metrics(summary)
        if math.isinf(m["settling_time"]):
            return self.penalised("did not settle within the scenario", m)
        g = tuple(m[k] - limit for k, limit in self.config.constraints.items())
        return Evaluation(m, tuple(m[k] for k in OBJECTIVES), g)

    def close(self) -> None:
        self.loop.close()
