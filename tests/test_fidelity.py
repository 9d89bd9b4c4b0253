"""vdsiflc.analysis.findings' verdicts on hand-made numbers (their rules, stated in the reproduce report),
its root finder on a function with a known root, and one hypothesis of (a) re-run through
DepthLoop from the gain it reports."""

import math

import pytest

from cosim.base.refusal import Refusal
from vdsiflc.analysis.findings import Finding, Hypothesis, Number, hypothesis_verdict, number_verdict, unexplained
from vdsiflc.baselines import matched_gain, siflc_a_candidate, siflc_a_gain

ABOUT = 0.15
Q = Number("q", -1.4)
TS = Number("t_s", 50.0)
N = Number("windows", 4, count=True)


def finding(*hypotheses: list[float]) -> Finding:
    # the literal reading misses q and the count, and matches t_s
    return Finding("x", "test", [Q, TS, N], [-0.7, 52.0, 1],
                   [Hypothesis(f"h{i}", "", v) for i, v in enumerate(hypotheses)])


def test_number_verdicts():
    assert number_verdict(Q, -0.7, -1.25, ABOUT) == "match"      # 10.7 % off
    assert number_verdict(Q, -0.7, -1.15, ABOUT) == "closer"     # gap 0.25 <= half of 0.7
    assert number_verdict(Q, -0.7, -1.0, ABOUT) == "no"          # gap 0.4 > 0.35
    assert number_verdict(Q, -0.7, +1.4, ABOUT) == "no"          # the sign counts
    assert number_verdict(N, 1, 4, ABOUT) == "match"
    assert number_verdict(N, 1, 3.9, ABOUT) == "closer"          # a count matches only when equal
    assert number_verdict(N, 0, 2, ABOUT) == "closer" and number_verdict(N, 1, 0, ABOUT) == "no"


def test_a_logarithm_is_judged_on_its_quantity():
    """ln ITAE 14.53 (Table 5): a 15 % band on the logarithm (+-2.2) would pass a factor of 9 in
    ITAE; on ITAE itself it is |d ln| <= ln 1.15 = 0.1398."""
    itae = Number("ln ITAE", 14.53, log=True)
    assert number_verdict(itae, 14.0, 14.53 + 0.1397, ABOUT) == "match"   # ITAE 15 % above the paper's
    assert number_verdict(itae, 14.0, 14.53 - 0.1397, ABOUT) == "match"   # 13 % below (1 / 1.15)
    assert number_verdict(itae, 10.0, 14.53 - 1.2, ABOUT) == "closer"     # off by 1.2: no match, half the gap
    assert number_verdict(itae, 14.0, 14.53 - 1.2, ABOUT) == "no"         # off by 1.2: no match
    assert number_verdict(itae, 14.0, 13.35, ABOUT) == "no"               # (c)'s whole-mission reading
    assert number_verdict(Number("ln ITAE as a plain number", 14.53), 14.0, 13.35, ABOUT) == "match"  # the old rule


def test_hypothesis_verdicts():
    f = finding([-1.4, 51.0, 4], [-1.4, 51.0, 2], [-1.4, 30.0, 4], [-0.7, 52.0, 1], [-0.8, 20.0, 1])
    v = [hypothesis_verdict(f, h.values, ABOUT) for h in f.hypotheses]
    assert v[0] == "explains (matches: q, windows)"
    assert v[1] == "partly (matches: q; not: windows)"
    assert v[2] == "partly (matches: q, windows; loses: t_s)"
    assert v[3] == "no"
    assert v[4] == "no (loses: t_s)"


def test_unexplained_names_the_nearest_reading_and_its_price():
    f = finding([-1.4, 30.0, 1], [-1.1, 52.0, 3])
    # q is matched only by h0, which loses t_s; the count by nobody (nearest: h1's 3)
    assert unexplained(f, ABOUT) == ["q (paper -1.4000; nearest ours -1.4000, h0, which loses t_s)",
                                     "windows (paper 4; nearest ours 3, h1)"]
    assert unexplained(finding([-1.4, 50.0, 4]), ABOUT) == []
    fitted = finding([-1.4, 50.0, 4])
    fitted.hypotheses[0].fitted = True  # a match that was chosen to happen explains nothing
    assert unexplained(fitted, ABOUT) == ["q (matched only by readings fitted to the paper: h0)",
                                          "windows (matched only by readings fitted to the paper: h0)"]


class SquareLoop:
    """run() returns g, the measure squares it: the gain with measure = target is sqrt(target)."""

    def __init__(self):
        self.calls = 0

    def run(self, scenario, params):
        self.calls += 1
        return params["g"]


def test_matched_gain_widens_its_bracket_and_finds_the_root():
    loop = SquareLoop()
    g, runs = matched_gain(loop, None, lambda g: {"g": g}, lambda r: r * r, 45.0**2)  # beyond hi = 10
    assert g == pytest.approx(45.0, abs=1e-6) and runs == loop.calls  # brentq: xtol = 1e-6
    with pytest.raises(Refusal, match="no gain in"):
        matched_gain(SquareLoop(), None, lambda g: {"g": g}, lambda r: r * r, 1e6)  # sqrt = 1000 > 100


@pytest.mark.slow
def test_siflc_a_below_order_1_has_vd_siflcs_itae():
    """The gain (a) reports for a SIFLC of order 0.6 gives, run again, VD-SIFLC's mission ITAE."""
    from vdsiflc.depth_loop import DepthLoop, default_parameters
    from vdsiflc.metrics import mission_metrics
    from vdsiflc.scenario import load_scenario

    mission, params = load_scenario("paper_mission"), default_parameters()
    with DepthLoop() as loop:
        vd = mission_metrics(loop.run(mission, params))
        k_s, runs = siflc_a_gain(loop, mission, params, vd["itae"], order=0.6)
        p = siflc_a_candidate(params, 0.6)(k_s)
        assert p["mode"] == 1 and p["alpha_siflc"] == 0.6 and p["K_s"] == k_s
        a = mission_metrics(loop.run(mission, p))
    assert math.log(a["itae"]) == pytest.approx(vd["log_itae"], abs=1e-6) and runs < 30
    assert 5.0 < k_s < 6.0 and abs(a["blocks"][0]["q_extremum"]) > 2 * abs(vd["blocks"][0]["q_extremum"])


def test_a_ratio_claim_judges_its_two_parts():
    """'about 70 %: yes (68 %)' from VD-SIFLC's theta 30 % low and SIFLC-A's 49 % low is two misses
    cancelling: the parts are judged against Table 6 too."""
    from vdsiflc.analysis.claims import parts_verdict, ratio_verdict

    vd, a = [-7.44], [-10.9]  # ours: 30 % and 49 % below the paper's -10.63 and -21.36
    assert ratio_verdict([abs(vd[0] / a[0])], 0.70, ABOUT).startswith("smaller: yes; about 70%: yes")
    assert parts_verdict({"VD-SIFLC": (vd, [-10.63]), "SIFLC-A": (a, [-21.36])}, ABOUT) == \
        "parts within 15% of Table 6: no (VD-SIFLC -30%, SIFLC-A -49%)"
    assert parts_verdict({"VD-SIFLC": ([-10.0, -11.5], [-10.63, -10.63]), "SIFLC-A": ([-21.0], [-21.36])}, ABOUT) \
        == "parts within 15% of Table 6: yes (VD-SIFLC -6% to +8%, SIFLC-A -2%)"


def test_the_papers_statements_on_the_order_are_judged_on_the_numbers():
    from vdsiflc.analysis.order_bound import order_statements

    trade_off = {0.5: dict(itae=900.0, settling_time=40.0, q_extremum=-1.4), 1.1: dict(itae=1000.0, settling_time=35.0,
                 q_extremum=-1.2), 1.6: dict(itae=1200.0, settling_time=30.0, q_extremum=-1.3)}
    assert [v.split(" ")[0] for _, v in order_statements(trade_off)] == ["yes", "yes", "yes"]
    ours = {0.5: dict(itae=964.3, settling_time=27.75, q_extremum=-2.69), 1.0: dict(itae=900.0, settling_time=29.72,
            q_extremum=-1.21), 1.1: dict(itae=1000.0, settling_time=29.69, q_extremum=-1.30)}
    verdicts = dict(order_statements(ours))
    assert verdicts["smaller orders will perform better on ITAE"].startswith("no")
    assert verdicts["with the increase of alpha, the adjustment time of the depth gradually decreases"].startswith(
        "no (t_s 27.75-29.72 s, not falling")
    assert verdicts["alpha = 1.1 gives the smallest pitch rate (Figure 6)"] == \
        "no (the smallest |q| at alpha = 1: 1.2100 rad/s)"


def test_difference_a_carries_vdsiflcs_theta_per_q():
    """(a)'s last column: |theta| / |q| of VD-SIFLC's step 1, the paper's 10.6345 / 0.6452 = 16.48."""
    from vdsiflc.analysis.baseline_pitch import _numbers, _values
    from vdsiflc.paper import paper_tables

    numbers = _numbers(paper_tables()["table6"])
    assert numbers[-1].label.startswith("VD-SIFLC |theta| / |q|") and numbers[-1].paper == pytest.approx(16.4825, 1e-4)
    block = lambda q, theta, ts: {"blocks": [{"q_extremum": q, "theta_extremum_deg": theta, "settling_time": ts}]}
    values = _values(block(-1.4, -21.0, 52.0), block(-0.641, -7.41, 37.8))
    assert values[-1] == pytest.approx(7.41 / 0.641) and len(values) == len(numbers)
