"""The paper's experiments on the FMUs, as runs and numbers: Figures 5-6 (fixed orders), 8-9
(fixed scale factors) on a calm 20 m dive, and the mission of Figure 12 and Tables 6-7
(VD-SIFLC, SIFLC-A, SIFLC-B; the stated and the 10 x internal wave; the literal and the lagged
scale factor). The figures are vdsiflc.plots', the report vdsiflc.documents'."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from vdsiflc.analysis.findings import STRONG_X10, MissionRuns
from vdsiflc.baselines import baseline_of, siflc_a_candidate, siflc_a_gain
from vdsiflc.depth_loop import RECORD
from vdsiflc.metrics import mission_metrics
from vdsiflc.scenario import load_scenario

ORDERS = (0.5, 0.8, 1.0, 1.1, 1.3, 1.6)
SCALES = (5.0, 10.0, 15.0, 20.0, 25.0)
REPRO_RECORD = [*RECORD, "plant.d_wave", "plant.d_strong"]
LAG = 1.0  # s: the lagged scale factor's time constant (scale_tau), docs/models.md 2.5


def calm_dive():
    """The tuning scenario's 20 m dive without waves."""
    return replace(load_scenario("tuning"), plant={"waves": False})


def fixed_orders(loop, params: dict) -> dict:
    """Figures 5-6: SIFLC-B at each fixed order of ORDERS on the calm dive, by label."""
    return {f"alpha = {a}": loop.run(calm_dive(), {**baseline_of(params), "alpha_siflc": a}) for a in ORDERS}


def fixed_scales(loop, params: dict) -> dict:
    """Figures 8-9: SIFLC of order 1.1 at each fixed scale factor of SCALES on the calm dive."""
    return {f"K_s = {s:g}": loop.run(calm_dive(), {**baseline_of(params), "alpha_siflc": 1.1, "K_s": s})
            for s in SCALES}


def step_summary(r) -> dict:
    """A dive's settling time, pitch-rate extremum, whether the command reverses early (after
    the first command, for 2 s) and the error left at the end."""
    metrics = mission_metrics(r)
    m = metrics["blocks"][0]
    early = (r["time"] > 0.015) & (r["time"] < 2.0)
    return {"settling_time": m["settling_time"], "q_extremum": m["q_extremum"], "itae": metrics["itae"],
            "reverses": bool(np.min(r["controller.u"][early]) < 0),
            "final_error": float(r["mission.z_ref"][-1] - r["plant.z"][-1])}


def mission_runs(loop, params: dict, mission) -> tuple[MissionRuns, dict]:
    """Figure 12 and Tables 6-7: VD-SIFLC, SIFLC-A (K_s root-found to VD-SIFLC's ITAE) and SIFLC-B
    on the mission, at the stated internal-wave strength and at STRONG_X10, literal and lagged
    scale factor; the runs (handed on to the findings) and what the report states of them."""
    t0 = time.perf_counter()
    vd = loop.run(mission, params)
    wall = time.perf_counter() - t0
    m_vd = mission_metrics(vd)
    k_a, n_root = siflc_a_gain(loop, mission, params, m_vd["itae"])
    strong = {"sigma_w_strong": STRONG_X10}
    lagged = {**params, "scale_tau": LAG}  # docs/models.md 2.5: the factor 'should change gently'
    runs = {"vdsiflc": vd, "siflc_a": loop.run(mission, siflc_a_candidate(params)(k_a)),
            "siflc_b": loop.run(mission, baseline_of(params)),
            "vdsiflc_strong50": loop.run(mission, params, plant=strong),
            "siflc_b_strong50": loop.run(mission, baseline_of(params), plant=strong),
            "vdsiflc_lag": loop.run(mission, lagged), "vdsiflc_lag_strong50": loop.run(mission, lagged, plant=strong)}
    data = {"siflc_a_K_s": k_a, "siflc_a_root_runs": n_root, "mission_wall_time": wall,
            "real_time_factor": mission.stop_time / wall,
            "metrics": {name: mission_metrics(r) for name, r in runs.items()}}
    return MissionRuns(runs, data["metrics"], k_a), data
