"""The four places where our results and the paper's part (docs/paper.md), each tested against
readings that the paper's own text suggests: (a) SIFLC-A's pitch rate and angle, (b) the
asymmetric third step, (c) alpha3 at its lower bound in NSGA-II, (d) Table 7.

Each difference is a Finding: the numbers it concerns, ours under the literal reading (the
shipped default), ours under each hypothesis, and the paper's. The verdicts are computed from
those numbers, and every number comes from runs of the FMUs made here, so `vdsiflc reproduce`
recomputes all of it on every run. A hypothesis is a change of start values (a parameter set), of
the scenario, or of how a metric is read; none of them changes a default."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics, settling_time
from vdsiflc.paper import pareto_solution
from vdsiflc.scenario import load_scenario
from vdsiflc.simulate import baseline_of
from vdsiflc.tuning.config import load_config
from vdsiflc.tuning.evaluator import candidate_metrics

STRONG_X10 = 50.0  # sigma_w_strong that matches Table 7's magnitude (docs/models.md 1.2)
SIFLC_ORDERS = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.3)  # SIFLC-A's fixed order, swept for (a)
SEA_SEEDS = range(1, 9)  # the other seas of (b)
CURRENTS = (0.01, 0.015)  # m/s: (b)'s bias, below and just past where every step stays off the band
WAVE_OFFSETS = range(10, 105, 5)  # s after step 3: where (b) tries its internal wave
SLACK = 0.01  # (c): a change of alpha3 'betters' a solution when no objective gets worse by more than 1 %


@dataclass(frozen=True)
class Number:
    label: str
    paper: float
    count: bool = False  # a count matches only when equal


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
    notes: list[str] = field(default_factory=list)  # computed facts the verdicts rest on


def matches(number: Number, value: float, about: float) -> bool:
    """Within `about` (relative) of the paper's value; a count only when equal."""
    if number.count:
        return value == number.paper
    return abs(value - number.paper) <= about * abs(number.paper)


def number_verdict(number: Number, before: float, after: float, about: float) -> str:
    """'match'; 'closer' if the gap to the paper is at most half the literal reading's; else 'no'."""
    if matches(number, after, about):
        return "match"
    return "closer" if abs(after - number.paper) <= 0.5 * abs(before - number.paper) else "no"


def _lost(finding: Finding, values: list[float], about: float) -> list[str]:
    """The numbers the literal reading matches and these values do not."""
    return [n.label for n, before, after in zip(finding.numbers, finding.literal, values)
            if matches(n, before, about) and not matches(n, after, about)]


def hypothesis_verdict(finding: Finding, values: list[float], about: float) -> str:
    """'explains' when every number the literal reading misses now matches and none it matched is
    lost; 'partly' when some move to or toward the paper; 'no' otherwise. Each with its reasons."""
    explained, closer, missed = [], [], []
    lost = _lost(finding, values, about)
    for n, before, after in zip(finding.numbers, finding.literal, values):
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
        raise RuntimeError(f"no gain in [{first:g}, {hi:g}] brings the measure to {target:.6g}")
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


# ------------------------------------------------------------------ (a) SIFLC-A

def siflc_a_finding(loop: DepthLoop, mission, params: dict, paper: dict,
                    known: MissionRuns) -> tuple[Finding, list[list[str]]]:
    """(a): the pitch rate and angle of SIFLC-A against the order, gain and step of its reading.
    Also returns the sweep of SIFLC-A over its fixed order as table rows."""
    t6 = paper["table6"]
    vd = known.metrics["vdsiflc"]

    def values(a: dict, v: dict = vd) -> list[float]:
        va, vv = a["blocks"][0], v["blocks"][0]
        return [va["q_extremum"], va["theta_extremum_deg"], va["settling_time"],
                abs(vv["q_extremum"]) / abs(va["q_extremum"]), vv["q_extremum"], vv["theta_extremum_deg"]]

    numbers = [Number("SIFLC-A q, step 1 [rad/s]", t6["q_extremum_siflc_a"][0]),
               Number("SIFLC-A theta, step 1 [deg]", t6["theta_extremum_deg_siflc_a"][0]),
               Number("SIFLC-A t_s, step 1 [s]", t6["settling_time_siflc_a"][0]),
               Number("q of VD-SIFLC / SIFLC-A, step 1",
                      abs(t6["q_extremum_vdsiflc"][0]) / abs(t6["q_extremum_siflc_a"][0])),
               Number("VD-SIFLC q, step 1 [rad/s]", t6["q_extremum_vdsiflc"][0]),
               Number("VD-SIFLC theta, step 1 [deg]", t6["theta_extremum_deg_vdsiflc"][0])]
    sweep = {order: (known.k_a, known.metrics["siflc_a"]) if order == 1.0 else
             siflc_a(loop, mission, params, vd["itae"], order) for order in SIFLC_ORDERS}
    sweep_rows = [[f"{o:g}", f"{k:.4f}", *(f"{x:.4f}" for x in values(m)[:3])] for o, (k, m) in sweep.items()]
    # the order below 1 nearest the paper on SIFLC-A's three numbers (largest relative gap)
    best = min((o for o in SIFLC_ORDERS if o < 1), key=lambda o: max(
        abs(x - n.paper) / abs(n.paper) for n, x in zip(numbers[:3], values(sweep[o][1]))))
    alpha3 = params["alpha3"]
    k_3, m_3 = siflc_a(loop, mission, params, vd["itae"], alpha3)
    k_1k, m_1k = siflc_a(loop, mission, params, vd["itae"], 1.0, one_k=True)
    q_paper = abs(t6["q_extremum_siflc_a"][0])
    order_1 = siflc_a_candidate(params)
    k_q, _ = matched_gain(loop, mission, order_1, lambda r: abs(mission_metrics(r)["blocks"][0]["q_extremum"]),
                          q_paper, lo=params["b"] / 2, hi=params["b"])
    m_q = mission_metrics(loop.run(mission, order_1(k_q)))
    # the PWM's low phase first: alpha2 for (1 - D) T, then alpha1 for D T, as start values
    alpha1, alpha2 = (params.get(a, CONTROLLER.variable(a).start) for a in ("alpha1", "alpha2"))
    low_first = {**params, "alpha1": alpha2, "alpha2": alpha1, "D_PWM": 100.0 - params["D_PWM"]}
    vd_low = mission_metrics(loop.run(mission, low_first))
    _, a_low = siflc_a(loop, mission, params, vd_low["itae"])
    with DepthLoop(step=0.005) as fine:  # the whole loop at half the step, the controller with it
        p_fine = {**params, "h": 0.005}
        vd_fine = mission_metrics(fine.run(mission, p_fine))
        _, a_fine = siflc_a(fine, mission, p_fine, vd_fine["itae"])
    hypotheses = [
        Hypothesis(f"order 1.1 (K_s = {sweep[1.1][0]:.4f})", "section 2.1.3 runs its fixed-scale-factor "
                   "experiment (Figures 8-9) with a SIFLC of order 1.1", values(sweep[1.1][1])),
        Hypothesis(f"order alpha3 = {alpha3:g} (K_s = {k_3:.4f})", "the order VD-SIFLC holds outside its "
                   "switching window (section 2.1.2), the natural fixed order of 'the same controller, selectors "
                   "off'", values(m_3)),
        Hypothesis(f"one k: slope k = K_s = {k_1k:.4f}", "the paper names both the slope of d_FD and the scale "
                   "factor 'k' (Table 1: 'k: scale factor'); section 3.2 tunes SIFLC-A 'by adjusting k'",
                   values(m_1k)),
        Hypothesis(f"order {best:g}, below 1 (K_s = {sweep[best][0]:.4f}; fitted over the sweep)", "section 2.1.2: "
                   "'smaller orders will perform better on ITAE', orders above 1 reverse the propeller, and "
                   "0 < alpha1 <= 1: a fixed-order SIFLC tuned for ITAE would sit below 1 (the text does not give "
                   "its order)", values(sweep[best][1]), fitted=True),
        Hypothesis(f"order 1, K_s = {k_q:.4f} for the paper's q", "a larger gain instead of another order: "
                   "K_s root-found to Table 6's q of step 1, ITAE left free", values(m_q), fitted=True),
        Hypothesis("the loop at h = 0.005 s", "VD-SIFLC's theta is short by a third at a matching q; the "
                   "sampling of the first second could do that", values(a_fine, vd_fine)),
        Hypothesis("VD-SIFLC's PWM low phase first (alpha2 before alpha1)", "section 2.1.2 puts alpha1 first; the "
                   "reverse order is the other reading of y_PWM, tried because it acts on the first second",
                   values(a_low, vd_low)),
    ]
    t_peak = _extremum_time(known.results["vdsiflc"], 0.0, mission.times[1])
    lit = values(sweep[1.0][1])

    def ratio(theta: float, q: float) -> str:
        return f"{abs(theta) / abs(q):.1f}"

    notes = [f"Every SIFLC-A here has K_s root-found (scipy's brentq) so that its mission ITAE equals VD-SIFLC's "
             f"(e^{vd['log_itae']:.4f}), as section 3.2 sets SIFLC-A up; only the row 'for the paper's q' does not.",
             f"theta is the integral of q; VD-SIFLC's q peaks {t_peak:.2f} s after the step, on the short-period "
             "oscillation of the plant's pitch (0.89 s period), so theta measures the width of that first swing. "
             "Its ratio to q [deg per rad/s] is the paper's for our SIFLC and not for our VD-SIFLC: SIFLC-A "
             f"{ratio(lit[1], lit[0])} (order 1) against the paper's "
             f"{ratio(t6['theta_extremum_deg_siflc_a'][0], t6['q_extremum_siflc_a'][0])}; VD-SIFLC "
             f"{ratio(lit[5], lit[4])} against "
             f"{ratio(t6['theta_extremum_deg_vdsiflc'][0], t6['q_extremum_vdsiflc'][0])}. The plant's pitch "
             "dynamics are therefore not what differs; the shape of VD-SIFLC's first second "
             "(its order switching) is."]
    return Finding("a", "SIFLC-A's pitch rate and pitch angle", numbers, lit, hypotheses, notes), sweep_rows


def _extremum_time(r, a: float, b: float) -> float:
    m = (r["time"] >= a) & (r["time"] < b)
    return float(r["time"][m][np.argmax(np.abs(r["plant.q"][m]))] - a)


# ------------------------------------------------------------------ (b) the third step

def ascent_finding(loop: DepthLoop, mission, params: dict, paper: dict, known: MissionRuns) -> Finding:
    """(b): why the paper's ascent (step 3) settles in 69 s with a larger q, for VD-SIFLC and
    SIFLC-A alike, while its dives do not. SIFLC-A is Table 6's (K_s of the literal reading) in
    every row."""
    t6 = paper["table6"]
    dives = (0, 1, 3)

    def excess(x: list[float]) -> float:
        return abs(x[2]) / float(np.mean([abs(x[i]) for i in dives])) - 1

    def later(ts: list[float]) -> float:
        """How much longer step 3 settles than the dives, on average."""
        return ts[2] - float(np.mean([ts[i] for i in dives]))

    def asymmetry(ts: list[float], q_vd: list[float], q_a: list[float]) -> list[float]:
        """Step 3 against the dives (steps 1, 2, 4), the later dives against the first, step 1."""
        return [later(ts), excess(q_vd), excess(q_a), (ts[1] + ts[3]) / 2 - ts[0], ts[0]]

    numbers = [Number(label, x) for label, x in zip(
        ("t_s of step 3 - the dives' mean [s]", "|q| of step 3 / the dives' mean - 1",
         "the same, SIFLC-A", "t_s of steps 2 and 4 - step 1 [s]", "t_s, step 1 [s]"),
        asymmetry(t6["settling_time_vdsiflc"], t6["q_extremum_vdsiflc"], t6["q_extremum_siflc_a"]))]
    siflc = siflc_a_candidate(params)(known.k_a)

    def runs(scenario=mission, extra: dict | None = None, plant: dict | None = None) -> tuple:
        """(VD-SIFLC's result, SIFLC-A's result) under one reading."""
        return tuple(loop.run(scenario, {**p, **(extra or {})}, plant=plant) for p in (params, siflc))

    def values(pair: tuple, band_of: str = "step", ts: list[float] | None = None) -> list[float]:
        mv, ma = (mission_metrics(r, band_of=band_of) for r in pair)
        return asymmetry(ts or [b["settling_time"] for b in mv["blocks"]],
                         [b["q_extremum"] for b in mv["blocks"]], [b["q_extremum"] for b in ma["blocks"]])

    literal = (known.results["vdsiflc"], known.results["siflc_a"])
    seas = [values(runs(plant={"seed": s, "noise_psd": 0.1})) for s in SEA_SEEDS]
    nearest_sea = [min((v[i] for v in seas), key=lambda x: abs(x - n.paper)) for i, n in enumerate(numbers)]
    t3 = mission.times[2]

    def wave_at(scenario, offset: float):
        """Block 3's internal wave moved to `offset` s after the ascent's step: (scenario, VD-SIFLC's run,
        its settling times with step 3's read to the block's end, past the wave)."""
        windows = list(scenario.windows)
        windows[2] = (t3 + offset, t3 + offset + (windows[2][1] - windows[2][0]))
        moved = replace(scenario, windows=tuple(windows))
        r = loop.run(moved, params)
        ts = [b["settling_time"] for b in mission_metrics(r)["blocks"]]
        ts[2] = settling_time(r["time"], r["mission.z_ref"] - r["plant.z"], t3, scenario.times[3],
                              scenario.depths[2] - scenario.depths[1])
        return moved, r, ts

    def wave_in_ascent(scenario):
        """wave_at the offset of WAVE_OFFSETS that brings step 3's extra settling time nearest the paper's:
        (offset, scenario, both runs, VD-SIFLC's settling times)."""
        best = None
        for offset in WAVE_OFFSETS:
            trial = wave_at(scenario, offset)
            gap = abs(later(trial[2]) - numbers[0].paper)
            if best is None or gap < best[0]:
                best = (gap, float(offset), *trial)
        _, offset, moved, r, ts = best
        return offset, moved, (r, loop.run(moved, siflc)), ts

    def profile(d3: float):
        """The mission with its ascent to d3 and a last dive as long as the first ones."""
        return replace(mission, depths=(*mission.depths[:2], d3, d3 + mission.depths[3] - mission.depths[2]))

    # the ascent's depth root-found to VD-SIFLC's excess |q| of step 3
    d3 = brentq(lambda d: excess([b["q_extremum"] for b in mission_metrics(
        loop.run(profile(d), params))["blocks"]]) - numbers[1].paper, 5.0, mission.depths[2], xtol=1e-4)
    longer = profile(d3)
    offset, moved, moved_runs, ts_moved = wave_in_ascent(mission)
    offset_both, both, both_runs, ts_both = wave_in_ascent(longer)
    longer_values = values(runs(longer))
    hypotheses = [
        Hypothesis("full fractional memory (memory = 0)", "section 2.1.1: the Riemann-Liouville derivative runs "
                   "from its lower terminal, the start of the mission, so the ascent remembers both dives",
                   values(runs(extra={"memory": 0.0}))),
        Hypothesis(f"another sea: of {len(SEA_SEEDS)} seeds at noise_psd = 0.1, the nearest the paper, number by "
                   "number", "Table 6's dives differ by up to 5 s, and both controllers are slowest on step 3: one "
                   "sea could be behind it", nearest_sea),
        Hypothesis("settling band 2 % of the final depth", "the textbook 'within 2 % of the final value': the "
                   "dives to 40 m get a 0.8 m band, the steps to 20 m keep 0.4 m", values(literal, band_of="final")),
        *(Hypothesis(f"a steady vertical current of {c:g} m/s (plant current)", "section 2.3.1: the disturbance acts "
                     "on the depth only; a non-zero mean (a current, a buoyancy mismatch) is the simplest bias: "
                     "the controller has no integral action, so the vehicle settles off the reference on one side",
                     values(runs(plant={"current": c}))) for c in CURRENTS),
        Hypothesis(f"block 3's internal wave {offset:g} s after the step (fitted on a 5 s grid)", "the paper "
                   "does not place its internal waves in time; one during the ascent delays its settling",
                   values(moved_runs, ts=ts_moved), fitted=True),
        Hypothesis(f"a {mission.depths[1] - d3:.1f} m ascent, to {d3:.1f} m, then a 20 m dive (fitted to VD-SIFLC's "
                   "q)", "the paper gives no depth profile; a larger step scales the pitch rate of both controllers, "
                   "as Table 6's step 3 has it", longer_values, fitted=True),
        Hypothesis(f"the two together (the wave {offset_both:g} s after the step)", "a mission that the paper "
                   "does not give, fitted on two numbers", values(both_runs, ts=ts_both), fitted=True),
    ]
    notes = ["Our loop is odd-symmetric: the plant is linear and every part of the controller uses |e|, |x| and "
             "odd fuzzy sets, so an ascent is a dive mirrored. Only something that is not (the sea, a bias, the "
             "metric, the history or the mission itself) can make step 3 differ; the rows test one of each that "
             "the paper's text leaves room for.",
             f"Table 6's step 3 has a pitch rate {numbers[1].paper:.1%} above its dives' for VD-SIFLC and "
             f"{numbers[2].paper:.1%} for SIFLC-A: nearly one excess for two controllers whose q differ by a factor "
             f"of two. A larger step does that (fitted on VD-SIFLC, the longer ascent gives SIFLC-A "
             f"{longer_values[2]:.1%}); a sea, a current or the memory do not.",
             f"SIFLC-A is Table 6's in every row (order 1, K_s = {known.k_a:.4f}). The literal reading's steps "
             "settle in " + ", ".join(f"{blk['settling_time']:.2f}" for blk in known.metrics["vdsiflc"]["blocks"])
             + " s."]
    return Finding("b", "the asymmetric third step (the ascent)", numbers, values(literal), hypotheses, notes)


# ------------------------------------------------------------------ (c) alpha3 in NSGA-II

def alpha3_finding(loop: DepthLoop, mission, paper: dict, fronts: dict[str, list[dict]]) -> Finding:
    """(c): does alpha3 at its lower bound better the paper's Pareto solutions under each reading
    (no objective worse by more than SLACK, one better)? Where it does, a front collapses onto the
    bound. `fronts`: label -> the Pareto set (pareto.csv rows) of an NSGA-II run, for the notes."""
    config = load_config("paper")
    bound = config.variables["alpha3"][0]
    short_l = load_config("paper_L20").fixed  # d_range = 20 m
    tuning = load_scenario("tuning")
    t5 = paper["table5"]
    row1 = dict(zip(t5["columns"], t5["rows"][0]))
    numbers = [Number(f"Table 5 solutions that alpha3 = {bound:g} betters (of {len(t5['rows'])})", 0, count=True),
               Number("t_s, solution 1 [s]", row1["t_s"]), Number("ln ITAE, solution 1", row1["log_ITAE"]),
               Number("|q|_max, solution 1 [rad/s]", row1["q_max"])]

    def values(scenario, extra: dict | None = None, plant: dict | None = None) -> list[float]:
        bettered, keys = 0, ("settling_time", "itae", "q_max")
        for i in range(len(t5["rows"])):
            p = {**pareto_solution(i + 1), **(extra or {})}
            own = candidate_metrics(loop.run(scenario, p, plant=plant))
            low = candidate_metrics(loop.run(scenario, {**p, "alpha3": bound}, plant=plant))
            if all(low[k] <= (1 + SLACK) * own[k] for k in keys) and any(low[k] < own[k] for k in keys):
                bettered += 1
            if i == 0:
                first = own
        return [bettered, first["settling_time"], math.log(first["itae"]), first["q_max"]]

    hypotheses = [
        Hypothesis("objectives over the whole mission", "Table 5's ITAE and |q|_max of solution 1 are Table 6's "
                   "mission values (e^14.5256 against e^14.5276; 0.7244 = step 3's q)", values(mission)),
        Hypothesis(f"range of the fractional distance L = {short_l['d_range']:g} m", "L is not stated "
                   "(docs/models.md 2.3)", values(tuning, short_l)),
        Hypothesis("L = 100 m", "the same, the other way", values(tuning, {"d_range": 100.0})),
        Hypothesis("full fractional memory", "the Riemann-Liouville derivative from t = 0 (section 2.1.1)",
                   values(tuning, {"memory": 0.0})),
        Hypothesis("memory 2 s", "a short window, as a real-time controller would keep",
                   values(tuning, {"memory": 2.0})),
        Hypothesis("a 10 x stronger sea (noise_psd = 1)", "the noise scaling is not stated (docs/models.md 1.2)",
                   values(tuning, plant={"noise_psd": 1.0})),
        Hypothesis("the mission with 10 x internal waves (sigma_w_strong = 50)", "the strength Table 7's magnitude "
                   "asks for, so that the internal waves count in the objectives",
                   values(mission, plant={"sigma_w_strong": STRONG_X10})),
    ]
    t_peak = _extremum_time(loop.run(tuning, pareto_solution(1)), 0.0, tuning.stop_time)
    notes = [f"alpha3 acts only outside the order selector's window [t_c, t_c + tau], tau = 1 s (section 2.1.2). "
             f"The pitch-rate extremum comes {t_peak:.2f} s after the step, inside it, so alpha3 cannot change "
             "|q|_max, while a lower alpha3 lowers t_s and ITAE ('smaller orders will perform better on ITAE', "
             "the paper's own section 2.1.2). A lower bound that betters every solution makes NSGA-II's front "
             "collapse onto it.",
             *(f"{label} has alpha3 in [{min(r['alpha3'] for r in front):.4f}, "
               f"{max(r['alpha3'] for r in front):.4f}], {sum(r['alpha3'] <= 2 * bound for r in front)} of its "
               f"{len(front)} solutions at the bound (alpha3 <= {2 * bound:g})." for label, front in fronts.items()),
             "In a full reproduce the Table 5 run is 100 x 100 at L = 50 m, and a second one at L = 20 m follows; "
             "a --quick one has a 12 x 4 run only, too short to find the bound."]
    return Finding("c", "alpha3 at its lower bound in NSGA-II", numbers,
                   values(tuning), hypotheses, notes)


# ------------------------------------------------------------------ (d) Table 7

def table7_finding(loop: DepthLoop, mission, params: dict, paper: dict, known: MissionRuns) -> Finding:
    """(d): Table 7's ISE of q, VD-SIFLC below SIFLC-B in every window, at the paper's magnitude."""
    t6, t7 = paper["table6"], paper["table7"]
    numbers = [Number("ISE of q, VD-SIFLC (mean of 4)", float(np.mean(t7["ise_q_vdsiflc"]))),
               Number("ISE of q, SIFLC-B (mean of 4)", float(np.mean(t7["ise_q_siflc_b"]))),
               Number("windows where VD-SIFLC's is lower", len(t7["ise_q_vdsiflc"]), count=True),
               Number("VD-SIFLC q, step 1 [rad/s]", t6["q_extremum_vdsiflc"][0]),
               Number("VD-SIFLC t_s, step 1 [s]", t6["settling_time_vdsiflc"][0])]

    def values(vd: dict, b: dict, over: str = "ise_q") -> list[float]:
        iv, ib = [w["ise"] for w in vd[over]], [w["ise"] for w in b[over]]
        first = vd["blocks"][0]
        return [float(np.mean(iv)), float(np.mean(ib)), sum(x < y for x, y in zip(iv, ib)),
                first["q_extremum"], first["settling_time"]]

    def run(p: dict, plant: dict | None = None) -> dict:
        return mission_metrics(loop.run(mission, p, plant=plant))

    strong, sea = {"sigma_w_strong": STRONG_X10}, {"noise_psd": 1.0}
    fixed_b = {**params, "a1": params["b"], "a2": params["b"]}  # r_c = b for every x: no scale-factor selector
    vd, b, vd50, b50, lag, lag50 = (known.metrics[name] for name in (
        "vdsiflc", "siflc_b", "vdsiflc_strong50", "siflc_b_strong50", "vdsiflc_lag", "vdsiflc_lag_strong50"))
    hypotheses = [
        Hypothesis(f"internal waves 10 x (sigma_w_strong = {STRONG_X10:g})", "the noise scaling is not stated; "
                   "this strength gives Table 7's magnitude (docs/models.md 1.2)", values(vd50, b50)),
        Hypothesis("a 1 s lag on the scale factor (scale_tau = 1)", "section 2.1.3: 'the change in the scale factor "
                   "should preferably be gentle'", values(lag, b)),
        Hypothesis("both", "the two above together", values(lag50, b50)),
        Hypothesis("a 10 x stronger sea (noise_psd = 1)", "the noise scaling again, for both wave processes",
                   values(run(params, sea), run(baseline_of(params), sea))),
        Hypothesis("ISE over each whole block", "Table 7's rows are labelled 0-360, 360-720, ... s, the blocks, "
                   "while its formula integrates over the disturbance only", values(vd, b, "ise_q_blocks")),
        Hypothesis("SIFLC-B = VD-SIFLC with r_c fixed at b (a1 = a2 = b)", "section 4 reads Table 7 as the effect "
                   "of the scale-factor selector, which only this comparison isolates", values(vd, run(fixed_b))),
        Hypothesis("the same with internal waves 10 x", "the two readings of the magnitude and the comparison "
                   "together", values(vd50, run(fixed_b, strong))),
    ]
    notes = ["VD-SIFLC and SIFLC-B use the same gain, b, once the step has settled (x <= x_e); they differ in the "
             "windows only where the internal wave pushes x past x_e = 0.3 % and the selector lowers r_c, in jumps "
             "at x_e and x_p (docs/models.md 2.5)."]
    return Finding("d", "Table 7: the ISE of q during the internal waves", numbers, values(vd, b), hypotheses, notes)


def findings(loop: DepthLoop, params: dict, paper: dict, fronts: dict[str, list[dict]], known: MissionRuns,
             progress=print) -> tuple[list[Finding], list[list[str]]]:
    """All four, on the paper mission, from the literal runs `known`; with (a)'s sweep of SIFLC-A
    over its order."""
    mission = load_scenario("paper_mission")
    progress("differences from the paper: (a) SIFLC-A")
    a, sweep = siflc_a_finding(loop, mission, params, paper, known)
    progress("differences from the paper: (b) the ascent, (c) alpha3, (d) Table 7")
    return [a, ascent_finding(loop, mission, params, paper, known), alpha3_finding(loop, mission, paper, fronts),
            table7_finding(loop, mission, params, paper, known)], sweep
