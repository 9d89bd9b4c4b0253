"""The reproduce report (report.md, report.html): the paper's experiments on the FMUs next to its
published numbers. Every number comes from the data of the run (tables.json), from
models/paper/tables.toml or from the FMUs' declarations and the scenario; none is retyped."""

from __future__ import annotations

import math

import numpy as np

from cosim.base.document import Bullets, Document, Figure, Heading, Paragraph, Table
from vdsiflc.analysis.experiments import LAG
from vdsiflc.analysis.findings import STRONG_X10
from vdsiflc.declarations import CONTROLLER, PLANT
from vdsiflc.paper import table5_spans


def f4(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4f}"


def _start(decl, name: str):
    return decl.variable(name).start


def _mission_words(mission) -> str:
    """'steps to 20/40/20/40 m, internal waves 200-260 s into each block' of the scenario."""
    depths = "/".join(f"{z:g}" for z in mission.depths)
    into = {(a - t, b - t) for (a, b), t in zip(mission.windows, mission.times, strict=True)}
    waves = (f"internal waves {min(into)[0]:g}-{min(into)[1]:g} s into each block" if len(into) == 1 else
             f"{len(mission.windows)} internal-wave windows")
    return f"steps to {depths} m, {waves}"


def _intro(doc: Document, data: dict, params: dict, mission, paper: dict) -> None:
    m_vd = data["metrics"]["vdsiflc"]
    doc.add(Paragraph(
        "Every result below comes from the controller, plant and mission FMUs built from this repository, run by "
        f"the cosim master at h = {_start(CONTROLLER, 'h'):g} s; the paper's numbers are those of its Tables 5-7 "
        "(Fractal Fract. 2022, 6(10), 577), kept in models/paper/tables.toml. Mission: docs/models.md section 3 "
        f"({_mission_words(mission)}, sea seed {mission.seed}). Parameters: "
        "Pareto solution 1 unless said." + (" This is a --quick run: the Pareto set comes from a reduced NSGA-II run."
                                             if data["quick"] else "")))
    doc.add(Heading("Headline claims, checked"),
            Table(["claim", "paper", "ours", "verdict"], data["claims"]),
            Paragraph(f"SIFLC-A: K_s = {data['siflc_a_K_s']:.6f} found by scipy's brentq ({data['siflc_a_root_runs']} "
                      f"mission runs) so that its mission ITAE equals VD-SIFLC's (e^{m_vd['log_itae']:.4f}); "
                      f"SIFLC-B: K_s = b = {params['b']}. 'About x' holds within {paper['claims']['about']:.0%} of x."))


def _dive_figures(doc: Document, data: dict, figures: dict) -> None:
    doc.add(Heading("Figures 5 and 6: fixed orders"), Figure(figures["fig56"], "depth and pitch rate for fixed "
            "orders, other parameters equal (SIFLC structure, K_s = b, 20 m dive, calm water)"),
            Table(["order", "t_s [s]", "q extremum [rad/s]", "command reverses"],
                  [[k, f4(v["settling_time"]), f4(v["q_extremum"]), "yes" if v["reverses"] else "no"]
                   for k, v in data["orders"].items()],
                  "The paper: above alpha = 1 the command reverses early in the transient (the 'propeller "
                  "reversal'): after the first sample, D^alpha of the step is negative."))
    doc.add(Heading("Figures 8 and 9: fixed scale factors"), Figure(figures["fig89"], "depth and pitch rate for "
            "fixed scale factors at alpha = 1.1 (20 m dive, calm water)"),
            Table(["scale factor", "t_s [s]", "q extremum [rad/s]", "steady error [m]"],
                  [[k, f4(v["settling_time"]), f4(v["q_extremum"]), f4(v["final_error"])]
                   for k, v in data["scales"].items()],
                  "The paper: a larger factor settles faster, a smaller one keeps the pitch rate lower."))
    sea = {n: _start(PLANT, n) for n in ("zeta", "w0", "sigma_w", "sigma_w_strong", "noise_psd")}
    doc.add(Heading("Figure 11: conventional and internal waves"), Figure(figures["fig11"], "d_wave and strong * "
            f"d_strong (zeta = {sea['zeta']:g}, w0 = {sea['w0']:g} rad/s, sigma_w = {sea['sigma_w']:g} and "
            f"{sea['sigma_w_strong']:g}, noise_psd = {sea['noise_psd']:g})"))


def _table6(doc: Document, data: dict, figures: dict, t6: dict) -> None:
    m_vd, m_a = data["metrics"]["vdsiflc"], data["metrics"]["siflc_a"]
    rows = []
    for i, (v, a) in enumerate(zip(m_vd["blocks"], m_a["blocks"], strict=True)):
        rows.append([str(i + 1), *(f4(x) for x in (
            v["settling_time"], a["settling_time"], t6["settling_time_vdsiflc"][i], t6["settling_time_siflc_a"][i],
            v["q_extremum"], a["q_extremum"], t6["q_extremum_vdsiflc"][i], t6["q_extremum_siflc_a"][i],
            v["theta_extremum_deg"], a["theta_extremum_deg"], t6["theta_extremum_deg_vdsiflc"][i],
            t6["theta_extremum_deg_siflc_a"][i]))])
    rows.append(["ITAE (e^x)", f4(m_vd["log_itae"]), f4(m_a["log_itae"]), f4(t6["log_itae_vdsiflc"]),
                 f4(t6["log_itae_siflc_a"]), "", "", "", "", "", "", "", ""])
    to_end = [[str(i + 1), f4(v["settling_time"]), f4(v["settling_time_to_block_end"]), f4(a["settling_time"]),
               f4(a["settling_time_to_block_end"]), f4(t6["settling_time_vdsiflc"][i])]
              for i, (v, a) in enumerate(zip(m_vd["blocks"], m_a["blocks"], strict=True))]
    doc.add(Heading("Figure 12 and Table 6: VD-SIFLC against SIFLC-A"), Figure(figures["fig12"], "the mission, "
            "VD-SIFLC and SIFLC-A (the layout of the paper's Figure 12, with order and scale factor below)"),
            Table(["step", "t_s VD", "t_s A", "paper VD", "paper A", "q VD", "q A", "paper VD", "paper A",
                   "theta VD [deg]", "theta A", "paper VD", "paper A"], rows,
                  "Table 6: settling time (2 %) [s], extrema of q [rad/s] and theta [deg] per depth step; "
                  "mission ITAE as e^x."),
            Table(["step", "t_s VD, to the wave", "to the block's end", "t_s A, to the wave", "to the block's end",
                   "paper VD"], to_end,
                  "The settling time read where each step's response ends (the start of its block's internal wave, "
                  "docs/models.md 3: the default) and read to the end of the block, through the wave; the paper "
                  "does not say which it reads."))


def _table7(doc: Document, data: dict, mission, t7: dict) -> None:
    m = data["metrics"]
    names = ("vdsiflc", "vdsiflc_lag", "siflc_b", "vdsiflc_strong50", "vdsiflc_lag_strong50", "siflc_b_strong50")
    t7rows = [[f"{w[0]:g}-{w[1]:g}", *(f4(m[n]["ise_q"][i]["ise"]) for n in names), f4(t7["ise_q_vdsiflc"][i]),
               f4(t7["ise_q_siflc_b"][i])] for i, w in enumerate(mission.windows)]
    lengths = {b - a for a, b in mission.windows}
    window = f"{lengths.pop():g} s " if len(lengths) == 1 else ""
    doc.add(Heading("Table 7: ISE of q during the internal waves, VD-SIFLC against SIFLC-B"),
            Table(["window [s]", "VD", f"VD lag {LAG:g} s", "SIFLC-B", f"VD, {STRONG_X10:g}",
                   f"VD lag, {STRONG_X10:g}", f"SIFLC-B, {STRONG_X10:g}", "paper VD", "paper SIFLC-B"], t7rows,
                  f"ISE of q [rad^2/s] over each {window}internal-wave window: VD-SIFLC with the literal selector "
                  f"and with scale_tau = {LAG:g} s, and SIFLC-B, at the stated internal-wave strength sigma_w_strong = "
                  f"{_start(PLANT, 'sigma_w_strong'):g} and at {STRONG_X10:g} (docs/models.md 1.2: only the latter "
                  "matches the paper's magnitude)."))


def _table5(doc: Document, data: dict, tune_dir: str) -> None:
    pareto = data["pareto"]
    spans = table5_spans()
    t5rows = [[key, f4(min(r[key] for r in pareto)), f4(max(r[key] for r in pareto)), f4(spans[key][0]),
               f4(spans[key][1])] for key in ("k", "b", "a1", "a2", "alpha3", "T_PWM", "D_PWM", "t_s", "log_ITAE",
                                              "q_max")]
    doc.add(Heading("Table 5: a Pareto set from vdsiflc tune"),
            Paragraph(f"{len(pareto)} solutions from {tune_dir} (objectives on the tuning scenario: a 20 m dive in "
                      "120 s with conventional waves)."),
            Table(["column", "min", "max", "paper min", "paper max"], t5rows, "Span of each column of the Pareto set."))


def _why(doc: Document, data: dict, paper: dict) -> None:
    t5, t6, t7 = paper["table5"], paper["table6"], paper["table7"]
    itae_t5 = t5["rows"][0][t5["columns"].index("log_ITAE")]
    ours = float(np.mean([w["ise"] for w in data["metrics"]["vdsiflc"]["ise_q"]]))
    smaller = 10 ** round(math.log10(float(np.mean(t7["ise_q_vdsiflc"])) / ours))  # an order of magnitude
    doc.add(Heading("Where our numbers differ from the paper's, and why"), Bullets([
        f"The paper does not say how its white noise was scaled; noise_psd = {_start(PLANT, 'noise_psd'):g} "
        "(docs/models.md 1.2) reproduces its settling times. With it, the stated internal-wave strength (sigma_w = "
        f"{_start(PLANT, 'sigma_w_strong'):g}) gives an ISE of q about {smaller:g} times smaller than Table 7; "
        f"sigma_w_strong = {STRONG_X10:g} gives the paper's magnitude. Both are shown.",
        "The paper's mission profile, its fractional-distance range L (d_range = "
        f"{_start(CONTROLLER, 'd_range'):g} m here), and the lag of its scale-factor selector are not stated "
        "(docs/models.md 2.3, 2.5, 3); the literal selector is used here.",
        f"Table 5's ITAE for solution 1 (e^{itae_t5}) is Table 6's mission ITAE (e^{t6['log_itae_vdsiflc']}) to "
        f"within e^{abs(itae_t5 - t6['log_itae_vdsiflc']):.4f}: the paper's objectives seem to come from the whole "
        "mission, while docs/models.md 4 tunes on the first block. Our Table 5 ITAE is therefore that of a single "
        "20 m dive and much smaller; set scenario = 'paper_mission' in the tuning configuration to tune on the "
        "mission.",
        "The paper tuned with MATLAB's gamultiobj, we with pymoo's NSGA-II (another random stream and "
        "operators): Pareto sets agree in their trade-off, not point by point.",
        "Four differences remain: SIFLC-A's pitch rate and angle, the asymmetric ascent, alpha3 at its bound, and "
        "Table 7. The next section tests each against the readings the paper's text allows.",
    ]))


def report(data: dict, figures: dict, params: dict, mission, tune_dir: str, paper: dict) -> Document:
    """The report up to the differences section (vdsiflc.documents.differences adds that)."""
    doc = Document("Reproducing Zhu et al. (2022) on the vdsiflc FMUs")
    _intro(doc, data, params, mission, paper)
    _dive_figures(doc, data, figures)
    _table6(doc, data, figures, paper["table6"])
    _table7(doc, data, mission, paper["table7"])
    _table5(doc, data, tune_dir)
    _why(doc, data, paper)
    return doc
