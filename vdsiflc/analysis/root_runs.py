"""Root-found gains (vdsiflc.baselines.matched_gain, SIFLC-A's K_s) with each gain run once.

matched_gain runs the two ends of its bracket, then scipy's brentq evaluates the same two ends
again before its first step, and the root it returns is one of the gains it evaluated, whose
run vdsiflc.baselines.siflc_a makes once more for the metrics. Here the loop that matched_gain
is given remembers what each set of start values measured, and keeps the run nearest the
target (the root, as brentq returns the end of its last bracket with the smaller residual): the
same runs in the same order, without the repeats, so the same bits. A run for SIFLC-A's K_s
is measured by its ITAE alone (mission_itae, the same bits as mission_metrics' "itae"), and the
metrics are computed once, for the root."""

from __future__ import annotations

import math

from vdsiflc.baselines import matched_gain, siflc_a_candidate
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import itae, mission_metrics


def mission_itae(r) -> float:
    """A run's mission ITAE, computed as mission_metrics computes it."""
    return itae(r["time"], r["mission.z_ref"] - r["plant.z"])


class RememberedRuns:
    """What matched_gain takes for a loop: run(scenario, start values) is measure(the run) of
    `loop` on `scenario`, each set of start values run once; the run whose measure is nearest
    `target` (in its logarithm, as matched_gain compares) is kept, for `result`."""

    def __init__(self, loop: DepthLoop, scenario, measure, target: float):
        self.loop, self.scenario, self.measure, self.target = loop, scenario, measure, target
        self.measured: dict = {}
        self.kept: tuple = (math.inf, None, None)  # (distance to the target, key, run)

    def run(self, scenario, parameters: dict | None = None) -> float:
        if scenario is not self.scenario:
            raise ValueError("RememberedRuns runs the one scenario it was made for")
        key = _key(parameters)
        if key not in self.measured:
            r = self.loop.run(scenario, parameters)
            value = self.measured[key] = self.measure(r)
            distance = abs(math.log(value) - math.log(self.target)) if value > 0 else math.inf
            if distance < self.kept[0] or self.kept[1] is None:
                self.kept = (distance, key, r)
        return self.measured[key]

    def result(self, parameters: dict):
        """The run of `parameters`: the kept one if it is that, else run again (the same bits)."""
        _, key, r = self.kept
        return r if key == _key(parameters) else self.loop.run(self.scenario, parameters)


def _key(parameters: dict | None) -> tuple:
    return tuple(sorted((parameters or {}).items()))


def matched_run(loop: DepthLoop, scenario, candidate, measure, target: float, lo: float = 1.0,
                hi: float = 10.0) -> tuple[float, object, int]:
    """matched_gain(loop, scenario, candidate, measure, target, lo, hi) with the run of the gain
    it finds: (gain, run, how many gains matched_gain measured, remembered ones included)."""
    runs = RememberedRuns(loop, scenario, measure, target)
    gain, n = matched_gain(runs, scenario, candidate, lambda value: value, target, lo=lo, hi=hi)
    return gain, runs.result(candidate(gain)), n


def siflc_a(loop: DepthLoop, mission, params: dict, target_itae: float, order: float = 1.0,
            one_k: bool = False) -> tuple[float, dict]:
    """vdsiflc.baselines.siflc_a, the same numbers: (K_s, SIFLC-A's mission metrics) at that
    order, K_s root-found as baselines.siflc_a_gain finds it."""
    k_s, r, _ = matched_run(loop, mission, siflc_a_candidate(params, order, one_k), mission_itae, target_itae,
                            hi=params["b"])
    return k_s, mission_metrics(r)
