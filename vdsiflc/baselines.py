"""The paper's SIFLC baselines, defined once: SIFLC-B (K_s = b) and SIFLC-A (K_s chosen so that
its mission ITAE equals VD-SIFLC's, docs/models.md 2.6), as start values of the controller FMU."""

from __future__ import annotations

import math

from scipy.optimize import brentq

from cosim.base.refusal import Refusal
from vdsiflc.declarations.controller import baseline_of  # noqa: F401 (SIFLC-B is defined beside the defaults)
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics


def matched_gain(loop: DepthLoop, scenario, candidate, measure, target: float, lo: float = 1.0,
                 hi: float = 10.0) -> tuple[float, int]:
    """The gain g with measure(run of candidate(g)) = target (scipy's brentq on the logarithms,
    the bracket doubled upwards until it holds a root). Returns (g, runs)."""
    runs, first = 0, lo

    def gap(g: float) -> float:
        nonlocal runs
        runs += 1
        return math.log(measure(loop.run(scenario, candidate(g)))) - math.log(target)

    g_lo, g_hi = gap(lo), gap(hi)
    while g_lo * g_hi > 0 and hi < 100:
        lo, g_lo = hi, g_hi
        hi *= 2
        g_hi = gap(hi)
    if g_lo * g_hi > 0:
        raise Refusal(f"no gain in [{first:g}, {hi:g}] brings the measure to {target:.6g}")
    return brentq(gap, lo, hi, xtol=1e-6, rtol=1e-10), runs


def siflc_a_candidate(params: dict, order: float = 1.0, one_k: bool = False):
    """K_s -> the start values of a SIFLC of `params` at fixed `order` with gain K_s (with one_k,
    the slope k of the fractional distance is that same gain)."""
    base = {**baseline_of(params), "alpha_siflc": order}
    return lambda g: {**base, "K_s": g, **({"k": g} if one_k else {})}


def siflc_a_gain(loop: DepthLoop, mission, params: dict, target_itae: float, order: float = 1.0,
                 one_k: bool = False) -> tuple[float, int]:
    """SIFLC-A of the paper (section 3.2): the K_s whose mission ITAE equals target_itae, VD-SIFLC's.
    Returns (K_s, runs)."""
    return matched_gain(loop, mission, siflc_a_candidate(params, order, one_k),
                        lambda r: mission_metrics(r)["itae"], target_itae, hi=params["b"])


def siflc_a(loop: DepthLoop, mission, params: dict, target_itae: float, order: float = 1.0,
            one_k: bool = False) -> tuple[float, dict]:
    """(K_s, mission metrics) of SIFLC-A at that order."""
    k_s, _ = siflc_a_gain(loop, mission, params, target_itae, order, one_k)
    return k_s, mission_metrics(loop.run(mission, siflc_a_candidate(params, order, one_k)(k_s)))
