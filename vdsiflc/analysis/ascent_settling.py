"""Difference (b): why the paper's ascent (step 3) settles in 69 s with a larger q, for VD-SIFLC
and SIFLC-A alike, while its dives do not (docs/paper.md). SIFLC-A is Table 6's (K_s of the
literal reading) in every row."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

from vdsiflc.analysis.findings import Finding, Hypothesis, MissionRuns, Number
from vdsiflc.baselines import siflc_a_candidate
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics, settling_time

CURRENTS = (0.01, 0.015)  # m/s: the bias, below and just past where every step stays off the band
WAVE_OFFSETS = range(10, 105, 5)  # s after step 3: where the internal wave is tried
DIVES = (0, 1, 3)
LABELS = ("t_s of step 3 - the dives' mean [s]", "|q| of step 3 / the dives' mean - 1",
          "SIFLC-A's |q| of step 3 / its dives' - 1", "|theta| of step 3 / the dives' mean - 1",
          "SIFLC-A's |theta| of step 3 / its dives' - 1", "t_s of steps 2 and 4 - step 1 [s]", "t_s, step 1 [s]")


def excess(x: list[float]) -> float:
    """How much larger step 3's |x| is than the dives', relative."""
    return abs(x[2]) / float(np.mean([abs(x[i]) for i in DIVES])) - 1


def later(ts: list[float]) -> float:
    """How much longer step 3 settles than the dives, on average."""
    return ts[2] - float(np.mean([ts[i] for i in DIVES]))


def asymmetry(ts: list[float], q_vd: list[float], q_a: list[float], th_vd: list[float], th_a: list[float]
              ) -> list[float]:
    """Step 3 against the dives (steps 1, 2, 4) in t_s, |q| and |theta| (VD-SIFLC's, SIFLC-A's), the
    later dives against the first, step 1. The thetas are the numbers a reading must also meet:
    Table 6's ascent has VD-SIFLC's theta 30.5 % above the dives' but SIFLC-A's only 13.5 %."""
    return [later(ts), excess(q_vd), excess(q_a), excess(th_vd), excess(th_a), (ts[1] + ts[3]) / 2 - ts[0], ts[0]]


class _Readings:
    """The runs of (b): VD-SIFLC and SIFLC-A on the mission under a reading, and their numbers."""

    def __init__(self, loop: DepthLoop, mission, params: dict, k_a: float, paper_later: float):
        self.loop, self.mission, self.params, self.paper_later = loop, mission, params, paper_later
        self.siflc = siflc_a_candidate(params)(k_a)

    def runs(self, scenario=None, extra: dict | None = None, plant: dict | None = None) -> tuple:
        """(VD-SIFLC's result, SIFLC-A's result) under one reading."""
        return tuple(self.loop.run(scenario or self.mission, {**p, **(extra or {})}, plant=plant)
                     for p in (self.params, self.siflc))

    @staticmethod
    def values(pair: tuple, band_of: str = "step", ts: list[float] | None = None) -> list[float]:
        mv, ma = (mission_metrics(r, band_of=band_of) for r in pair)
        per_step = lambda m, key: [b[key] for b in m["blocks"]]
        return asymmetry(ts or per_step(mv, "settling_time"), per_step(mv, "q_extremum"), per_step(ma, "q_extremum"),
                         per_step(mv, "theta_extremum_deg"), per_step(ma, "theta_extremum_deg"))

    def wave_at(self, scenario, offset: float):
        """Block 3's internal wave moved to `offset` s after the ascent's step: (scenario, VD-SIFLC's
        run, its settling times with step 3's read to the block's end, past the wave)."""
        t3 = scenario.times[2]
        windows = list(scenario.windows)
        windows[2] = (t3 + offset, t3 + offset + (windows[2][1] - windows[2][0]))
        moved = replace(scenario, windows=tuple(windows))
        r = self.loop.run(moved, self.params)
        ts = [b["settling_time"] for b in mission_metrics(r)["blocks"]]
        ts[2] = settling_time(r["time"], r["mission.z_ref"] - r["plant.z"], t3, scenario.times[3],
                              scenario.depths[2] - scenario.depths[1])
        return moved, r, ts

    def wave_in_ascent(self, scenario):
        """wave_at the offset of WAVE_OFFSETS that brings step 3's extra settling time nearest the
        paper's: (offset, both runs, VD-SIFLC's settling times)."""
        trials = [(float(offset), *self.wave_at(scenario, offset)) for offset in WAVE_OFFSETS]
        offset, moved, r, ts = min(trials, key=lambda trial: abs(later(trial[3]) - self.paper_later))
        return offset, (r, self.loop.run(moved, self.siflc)), ts

    def profile(self, d3: float):
        """The mission with its ascent to d3 and a last dive as long as the first ones."""
        m = self.mission
        return replace(m, depths=(*m.depths[:2], d3, d3 + m.depths[3] - m.depths[2]))

    def ascent_for_q(self, target: float) -> float:
        """The ascent's depth root-found to VD-SIFLC's excess |q| of step 3 = target."""
        q_excess = lambda d: excess([b["q_extremum"] for b in mission_metrics(
            self.loop.run(self.profile(d), self.params))["blocks"]]) - target
        return brentq(q_excess, 5.0, self.mission.depths[2], xtol=1e-4)


def ascent_settling_finding(loop: DepthLoop, mission, params: dict, paper: dict, known: MissionRuns,
                   progress=lambda line: None) -> Finding:
    """(b); progress(line) hears of each group of runs as it starts."""
    t6 = paper["table6"]
    numbers = [Number(label, x) for label, x in zip(LABELS, asymmetry(
        t6["settling_time_vdsiflc"], t6["q_extremum_vdsiflc"], t6["q_extremum_siflc_a"],
        t6["theta_extremum_deg_vdsiflc"], t6["theta_extremum_deg_siflc_a"]), strict=True)]
    rd = _Readings(loop, mission, params, known.k_a, numbers[0].paper)
    literal = (known.results["vdsiflc"], known.results["siflc_a"])
    progress("(b) the ascent's depth root-found to the paper's excess q of step 3")
    d3 = rd.ascent_for_q(numbers[1].paper)
    longer = rd.profile(d3)
    places = f"{WAVE_OFFSETS.start}-{WAVE_OFFSETS[-1]} s after the ascent's step ({len(WAVE_OFFSETS)} places)"
    progress(f"(b) block 3's internal wave moved to {places}")
    offset, moved_runs, ts_moved = rd.wave_in_ascent(mission)
    progress(f"(b) the same on the {mission.depths[1] - d3:.1f} m ascent; the memory, the band and the currents")
    offset_both, both_runs, ts_both = rd.wave_in_ascent(longer)
    longer_values = rd.values(rd.runs(longer))
    hypotheses = [
        Hypothesis("full fractional memory (memory = 0)", "section 2.1.1: the Riemann-Liouville derivative runs "
                   "from its lower terminal, the start of the mission, so the ascent remembers both dives",
                   rd.values(rd.runs(extra={"memory": 0.0}))),
        Hypothesis("settling band 2 % of the final depth", "the textbook 'within 2 % of the final value': the "
                   "dives to 40 m get a 0.8 m band, the steps to 20 m keep 0.4 m", rd.values(literal, "final")),
        *(Hypothesis(f"a steady vertical current of {c:g} m/s (plant current)", "section 2.3.1: the disturbance acts "
                     "on the depth only; a non-zero mean (a current, a buoyancy mismatch) is the simplest bias: "
                     "the controller has no integral action, so the vehicle settles off the reference on one side",
                     rd.values(rd.runs(plant={"current": c}))) for c in CURRENTS),
        Hypothesis(f"block 3's internal wave {offset:g} s after the step (fitted on a 5 s grid)", "the paper "
                   "does not place its internal waves in time; one during the ascent delays its settling",
                   rd.values(moved_runs, ts=ts_moved), fitted=True),
        Hypothesis(f"a {mission.depths[1] - d3:.1f} m ascent, to {d3:.1f} m, then a 20 m dive (fitted to VD-SIFLC's "
                   "q)", "the paper gives no depth profile; a larger step scales the pitch rate of both controllers, "
                   "as Table 6's step 3 has it", longer_values, fitted=True),
        Hypothesis(f"the two together (the wave {offset_both:g} s after the step)", "a mission that the paper "
                   "does not give, fitted on two numbers", rd.values(both_runs, ts=ts_both), fitted=True),
    ]
    facts = {"siflc_a_excess_longer": longer_values[2], "k_a": known.k_a,
             "theta_excess_longer": longer_values[3], "siflc_a_theta_excess_longer": longer_values[4],
             "settling_times": [blk["settling_time"] for blk in known.metrics["vdsiflc"]["blocks"]]}
    return Finding("b", "the asymmetric third step (the ascent)", numbers, rd.values(literal), hypotheses, facts)
