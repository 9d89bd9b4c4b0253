"""One candidate = one co-simulation run of the tuning scenario with the candidate's start
values for the controller FMU. An evaluator is made once per worker: it keeps its FMU
instances (cosim resets them between runs) and never reloads an FMU per candidate.

A candidate whose run fails (an FMU error, a non-finite value) or diverges (|z_ref - z|
beyond the configured bound) scores the configured penalty on every objective and a
constraint violation, with the reason kept."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.master import CosimError
from cosim.master import NATIVE
from vdsiflc.builder import DEFAULT_OUT
from vdsiflc.depth_loop import DepthLoop, ParameterRuleError
from vdsiflc.metrics import mission_metrics
from vdsiflc.scenario import load_scenario
from vdsiflc.tuning.config import OBJECTIVES, TuningConfig

RECORD = ["mission.z_ref", "mission.strong", "plant.z", "plant.q", "plant.theta"]  # what the metrics read


@dataclass(frozen=True)
class Evaluation:
    metrics: dict[str, float]      # settling_time, itae, q_max, theta_max_deg
    objectives: tuple[float, ...]  # OBJECTIVES, penalised where needed
    constraints: tuple[float, ...]  # <= 0 is feasible, one per configured constraint
    reason: str | None = None      # why the candidate was penalised


def candidate_metrics(result) -> dict[str, float]:
    """docs/models.md 4 objectives from the mission metrics of a run: t_s (2 %, the slowest step),
    ITAE (from the start; for a single-step scenario, t is measured from the step), |q|_max; and
    |theta|_max in degrees for constraints. A one-step scenario is the paper's set-up; a
    mission (several steps) works the same way."""
    m = mission_metrics(result)
    return {"settling_time": max(b["settling_time"] for b in m["blocks"]),
            "itae": m["itae"],
            "q_max": max(abs(b["q_extremum"]) for b in m["blocks"]),
            "theta_max_deg": max(abs(b["theta_extremum_deg"]) for b in m["blocks"])}


class CandidateEvaluator:
    def __init__(self, config: TuningConfig, fmu_dir: Path = DEFAULT_OUT, kernel: str = NATIVE):
        self.config = config
        self.scenario = load_scenario(config.scenario)
        self.base = dict(config.fixed)  # over the FMU's defaults
        self.loop = DepthLoop(step=config.step, record=RECORD, fmu_dir=fmu_dir, kernel=kernel)

    def penalised(self, reason: str, metrics: dict | None = None) -> Evaluation:
        c = self.config
        return Evaluation(metrics or {k: math.nan for k in (*OBJECTIVES, "theta_max_deg")},
                          tuple(c.penalty_for(k) for k in OBJECTIVES),
                          tuple(c.penalty_for("constraint") for _ in c.constraints), reason)

    def __call__(self, values: dict[str, float]) -> Evaluation:
        try:
            result = self.loop.run(self.scenario, {**self.base, **values})
        except ParameterRuleError as exc:  # refused before the run, in the FMU's words
            return self.penalised(f"run refused: {'; '.join(str(exc).splitlines()[1:])}")
        except CosimError as exc:  # its first line says where, and why in the FMU's own words
            return self.penalised(f"run failed: {str(exc).splitlines()[0]}")
        error = result["mission.z_ref"] - result["plant.z"]
        bound = self.config.max_depth_error
        if not np.all(np.isfinite(error)) or np.max(np.abs(error)) > bound:
            return self.penalised(f"diverged: |z_ref - z| reached {np.max(np.abs(error)):.3g} m (bound {bound:g} m)")
        m = candidate_metrics(result)
        if math.isinf(m["settling_time"]):
            return self.penalised("did not settle within the scenario", m)
        g = tuple(m[k] - limit for k, limit in self.config.constraints.items())
        return Evaluation(m, tuple(m[k] for k in OBJECTIVES), g)

    def close(self) -> None:
        self.loop.close()
