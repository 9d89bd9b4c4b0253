"""Difference (a): SIFLC-A's pitch rate and pitch angle, against the order, the gain and the
step of its reading (docs/paper.md). SIFLC-A is the paper's baseline whose K_s gives VD-SIFLC's
mission ITAE (vdsiflc.baselines)."""

from __future__ import annotations

from vdsiflc.analysis.findings import Finding, Hypothesis, MissionRuns, Number, extremum_time
from vdsiflc.analysis.root_runs import matched_run, siflc_a
from vdsiflc.analysis.theta_readings import theta_readings
from vdsiflc.baselines import siflc_a_candidate
from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics

SIFLC_ORDERS = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.3)  # SIFLC-A's fixed order, swept


def _numbers(t6: dict) -> list[Number]:
    return [Number("SIFLC-A q, step 1 [rad/s]", t6["q_extremum_siflc_a"][0]),
            Number("SIFLC-A theta, step 1 [deg]", t6["theta_extremum_deg_siflc_a"][0]),
            Number("SIFLC-A t_s, step 1 [s]", t6["settling_time_siflc_a"][0]),
            Number("q of VD-SIFLC / SIFLC-A, step 1",
                   abs(t6["q_extremum_vdsiflc"][0]) / abs(t6["q_extremum_siflc_a"][0])),
            Number("VD-SIFLC q, step 1 [rad/s]", t6["q_extremum_vdsiflc"][0]),
            Number("VD-SIFLC theta, step 1 [deg]", t6["theta_extremum_deg_vdsiflc"][0]),
            # the diagnostic of VD-SIFLC's theta: how much pitch angle a pitch-rate peak brings
            # (a clean step of the command 15.5 deg per rad/s, ramped over 0.2 s 16.5, the paper's)
            Number("VD-SIFLC |theta| / |q|, step 1 [deg per rad/s]",
                   abs(t6["theta_extremum_deg_vdsiflc"][0]) / abs(t6["q_extremum_vdsiflc"][0]))]


def _values(a: dict, v: dict) -> list[float]:
    """The numbers of (a) from SIFLC-A's mission metrics `a` and VD-SIFLC's `v`."""
    va, vv = a["blocks"][0], v["blocks"][0]
    return [va["q_extremum"], va["theta_extremum_deg"], va["settling_time"],
            abs(vv["q_extremum"]) / abs(va["q_extremum"]), vv["q_extremum"], vv["theta_extremum_deg"],
            abs(vv["theta_extremum_deg"]) / abs(vv["q_extremum"])]


def _low_first(loop: DepthLoop, mission, params: dict) -> tuple[dict, dict]:
    """The reading that changes VD-SIFLC's PWM, with its own SIFLC-A: the low phase first (alpha2
    for (1 - D) T, then alpha1 for D T)."""
    alpha1, alpha2 = (params.get(a, CONTROLLER.variable(a).start) for a in ("alpha1", "alpha2"))
    low_first = {**params, "alpha1": alpha2, "alpha2": alpha1, "D_PWM": 100.0 - params["D_PWM"]}
    vd_low = mission_metrics(loop.run(mission, low_first))
    _, a_low = siflc_a(loop, mission, params, vd_low["itae"])
    return a_low, vd_low


def baseline_pitch_finding(loop: DepthLoop, mission, params: dict, paper: dict, known: MissionRuns,
                    progress=lambda line: None) -> tuple[Finding, list[list[str]]]:
    """(a), and the sweep of SIFLC-A over its fixed order as table rows; progress(line) hears of
    each group of runs as it starts."""
    t6, vd = paper["table6"], known.metrics["vdsiflc"]
    numbers = _numbers(t6)
    values = lambda a, v=vd: _values(a, v)
    progress(f"(a) SIFLC-A at the fixed orders {', '.join(f'{o:g}' for o in SIFLC_ORDERS if o != 1.0)}, "
             "each K_s root-found to VD-SIFLC's mission ITAE")
    sweep = {order: (known.k_a, known.metrics["siflc_a"]) if order == 1.0 else
             siflc_a(loop, mission, params, vd["itae"], order) for order in SIFLC_ORDERS}
    sweep_rows = [[f"{o:g}", f"{k:.4f}", *(f"{x:.4f}" for x in values(m)[:3])] for o, (k, m) in sweep.items()]
    # the order below 1 nearest the paper on SIFLC-A's three numbers (largest relative gap)
    best = min((o for o in SIFLC_ORDERS if o < 1), key=lambda o: max(
        abs(x - n.paper) / abs(n.paper) for n, x in zip(numbers[:3], values(sweep[o][1])[:3], strict=True)))
    alpha3 = params["alpha3"]
    progress("(a) SIFLC-A at order alpha3, with one k, and for the paper's q; VD-SIFLC's PWM low phase first")
    k_3, m_3 = siflc_a(loop, mission, params, vd["itae"], alpha3)
    k_1k, m_1k = siflc_a(loop, mission, params, vd["itae"], 1.0, one_k=True)
    order_1 = siflc_a_candidate(params)
    k_q, r_q, _ = matched_run(loop, mission, order_1, lambda r: abs(mission_metrics(r)["blocks"][0]["q_extremum"]),
                              abs(t6["q_extremum_siflc_a"][0]), lo=params["b"] / 2, hi=params["b"])
    m_q = mission_metrics(r_q)
    low_first = values(*_low_first(loop, mission, params))
    readings, reading_facts = theta_readings(loop, mission, params, values, known.results["vdsiflc"], progress)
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
        Hypothesis("VD-SIFLC's PWM low phase first (alpha2 before alpha1)", "section 2.1.2 puts alpha1 first; the "
                   "reverse order is the other reading of y_PWM, tried because it acts on the first second",
                   low_first),
        *readings,
    ]
    facts = {"log_itae_vdsiflc": vd["log_itae"], **reading_facts, "about": paper["claims"]["about"],
             "q_peak_time": extremum_time(known.results["vdsiflc"], 0.0, mission.times[1])}
    return Finding("a", "SIFLC-A's pitch rate and pitch angle", numbers, values(sweep[1.0][1]), hypotheses,
                   facts), sweep_rows
