"""Difference (c): does alpha3 at its lower bound better the paper's Pareto solutions under each
reading (no objective worse by more than SLACK, one better)? Where it does, NSGA-II's front
collapses onto the bound (docs/paper.md)."""

from __future__ import annotations

import math

import numpy as np

from vdsiflc.analysis.experiments import calm_dive, fixed_orders, step_summary
from vdsiflc.analysis.findings import STRONG_X10, Finding, Hypothesis, Number, extremum_time, within_log
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics
from vdsiflc.objectives import OBJECTIVES, candidate_metrics
from vdsiflc.paper import pareto_solution
from vdsiflc.scenario import load_scenario
from vdsiflc.tuning.config import load_config

SLACK = 0.01  # a change of alpha3 'betters' a solution when no objective gets worse by more than 1 %


def order_statements(orders: dict[float, dict]) -> list[tuple[str, str]]:
    """The paper's statements on the order (section 2.1.2 and its Figures 5-6) judged on the fixed
    orders' calm dives ({alpha: step_summary}): (statement, verdict with the numbers). The same
    bullet says both that smaller orders do better on ITAE and that t_s falls as alpha grows: the
    trade-off that would keep alpha3 off its lower bound."""
    alphas = sorted(orders)
    itae, ts = [orders[a]["itae"] for a in alphas], [orders[a]["settling_time"] for a in alphas]
    q = {a: abs(orders[a]["q_extremum"]) for a in alphas}
    rising = all(x < y for x, y in zip(itae, itae[1:], strict=False))
    falling = all(x > y for x, y in zip(ts, ts[1:], strict=False))
    smallest = min(q, key=q.get)
    span = lambda xs: f"{min(xs):.4g}-{max(xs):.4g}"
    return [("smaller orders will perform better on ITAE",
             f"{'yes' if rising else 'no'} (ITAE {span(itae)} over alpha = {alphas[0]:g}-{alphas[-1]:g}, "
             f"{'rising' if rising else 'not rising'} with alpha)"),
            ("with the increase of alpha, the adjustment time of the depth gradually decreases",
             f"{'yes' if falling else 'no'} (t_s {span(ts)} s, {'falling' if falling else 'not falling'} with alpha: "
             "our model lacks the trade-off)"),
            ("alpha = 1.1 gives the smallest pitch rate (Figure 6)",
             f"{'yes' if smallest == 1.1 else 'no'} (the smallest |q| at alpha = {smallest:g}: "
             f"{q[smallest]:.4f} rad/s)")]


def theta_peak_time(r) -> float:
    """When the pitch angle's extremum of a run comes."""
    return float(r["time"][int(np.argmax(np.abs(r["plant.theta"])))])


def _calm_facts(loop: DepthLoop, bound: float) -> dict:
    """On the calm 20 m dive: the paper's statements on the order judged (order_statements), and
    what alpha3 at its bound does to VD-SIFLC's pitch angle, against solution 1's own alpha3."""
    calm, p1 = calm_dive(), pareto_solution(1)

    def dive(params: dict) -> dict:
        r = loop.run(calm, params)
        m = mission_metrics(r)["blocks"][0]
        return {"q": m["q_extremum"], "theta_deg": m["theta_extremum_deg"], "t_s": m["settling_time"],
                "theta_peak_time": theta_peak_time(r)}

    orders = {float(k.split("= ")[1]): step_summary(r) for k, r in fixed_orders(loop, p1).items()}
    return {"order_statements": order_statements(orders), "calm_low": dive({**p1, "alpha3": bound}),
            "calm_own": dive(p1)}


def order_bound_finding(loop: DepthLoop, mission, paper: dict, fronts: dict[str, list[dict]]) -> Finding:
    """(c): does alpha3 at its lower bound better the paper's Pareto solutions under each reading
    (no objective worse by more than SLACK, one better)? Where it does, a front collapses onto the
    bound. `fronts`: label -> the Pareto set (pareto.csv rows) of an NSGA-II run, for the notes."""
    config = load_config("paper")
    bound = config.variables["alpha3"][0]
    short_l = load_config("paper_L20").fixed  # d_range = 20 m
    tuning = load_scenario("tuning")
    t5, t6 = paper["table5"], paper["table6"]
    row1 = dict(zip(t5["columns"], t5["rows"][0], strict=True))
    numbers = [Number(f"Table 5 solutions that alpha3 = {bound:g} betters (of {len(t5['rows'])})", 0, count=True),
               Number("t_s, solution 1 [s]", row1["t_s"]), Number("ln ITAE, solution 1", row1["log_ITAE"], log=True),
               Number("|q|_max, solution 1 [rad/s]", row1["q_max"])]

    def values(scenario, extra: dict | None = None, plant: dict | None = None) -> list[float]:
        bettered, keys = 0, OBJECTIVES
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
                   f"mission values (e^{row1['log_ITAE']} against e^{t6['log_itae_vdsiflc']}; {row1['q_max']} = "
                   f"step {1 + max(range(4), key=lambda i: abs(t6['q_extremum_vdsiflc'][i]))}'s q)", values(mission)),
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
    whole_mission = hypotheses[0].values[2]  # ln ITAE of solution 1 over the mission
    facts = {"q_peak_time": extremum_time(loop.run(tuning, pareto_solution(1)), 0.0, tuning.stop_time),
             **_calm_facts(loop, bound),
             # the mission ITAE gap as a number of its own: ours over the paper's, and whether it is within
             "mission_log_itae": whole_mission, "paper_log_itae": row1["log_ITAE"],
             "mission_itae_ratio": math.exp(whole_mission - row1["log_ITAE"]),
             "mission_itae_matches": within_log(whole_mission, row1["log_ITAE"], paper["claims"]["about"]),
             "about": paper["claims"]["about"],
             "bound": bound, "fronts": {label: [r["alpha3"] for r in front] for label, front in fronts.items()}}
    return Finding("c", "alpha3 at its lower bound in NSGA-II", numbers, values(tuning), hypotheses, facts)

