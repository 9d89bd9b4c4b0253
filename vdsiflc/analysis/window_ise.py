"""Difference (d): Table 7's ISE of q, VD-SIFLC below SIFLC-B in every window, at the paper's
magnitude (docs/paper.md)."""

from __future__ import annotations

import numpy as np

from vdsiflc.analysis.findings import STRONG_X10, Finding, Hypothesis, MissionRuns, Number
from vdsiflc.baselines import baseline_of
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics


def window_ise_finding(loop: DepthLoop, mission, params: dict, paper: dict, known: MissionRuns) -> Finding:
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
        return [float(np.mean(iv)), float(np.mean(ib)), sum(x < y for x, y in zip(iv, ib, strict=True)),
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
    return Finding("d", "Table 7: the ISE of q during the internal waves", numbers, values(vd, b), hypotheses)

