"""The analysis of the paper against our FMUs: the experiments behind its figures and tables
(experiments.py), its headline claims judged (claims.py), and the four differences, one module
each, named by its subject: (a) SIFLC-A's pitch (baseline_pitch.py), (b) the ascent's settling
(ascent_settling.py), (c) alpha3 at its lower bound (order_bound.py), (d) Table 7's ISE of q per
window (window_ise.py), over the shared rules of findings.py; (a)'s readings of the pitch angle
(theta_readings.py) with the Python loop model they need (loop_model.py), and root-finding without
repeated runs (root_runs.py). Computation only: the report that shows it is vdsiflc.documents."""

from __future__ import annotations

from vdsiflc.analysis.ascent_settling import ascent_settling_finding
from vdsiflc.analysis.baseline_pitch import baseline_pitch_finding
from vdsiflc.analysis.findings import Finding, MissionRuns
from vdsiflc.analysis.order_bound import order_bound_finding
from vdsiflc.analysis.window_ise import window_ise_finding
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.scenario import load_scenario


def findings(loop: DepthLoop, params: dict, paper: dict, fronts: dict[str, list[dict]], known: MissionRuns,
             progress=lambda line: None) -> tuple[list[Finding], list[list[str]]]:
    """All four, on the paper mission, from the literal runs `known`; with (a)'s sweep of SIFLC-A
    over its order."""
    mission = load_scenario("paper_mission")
    progress("differences from the paper: (a) SIFLC-A")
    a, sweep = baseline_pitch_finding(loop, mission, params, paper, known, progress)
    progress("differences from the paper: (b) the ascent")
    b = ascent_settling_finding(loop, mission, params, paper, known, progress)
    progress("differences from the paper: (c) alpha3")
    c = order_bound_finding(loop, mission, paper, fronts)
    progress("differences from the paper: (d) Table 7")
    return [a, b, c, window_ise_finding(loop, mission, params, paper, known)], sweep
