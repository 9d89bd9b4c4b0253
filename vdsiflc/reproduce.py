"""`vdsiflc reproduce`: the paper's experiments on the shipped FMUs, through cosim, with our
numbers next to the published ones (models/paper/tables.toml), as Markdown + PNG and as one
self-contained HTML page. Every number in a table is also in tables.json, and the runs
behind Tables 6 and 7 are kept as CSV (runs/), so each can be recomputed from its run."""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from cosim.files import written_whole
from cosim.results import save_csv
from vdsiflc.depth_loop import RECORD, DepthLoop, default_parameters
from vdsiflc.fidelity import (STRONG_X10, Finding, MissionRuns, findings, fmt, hypothesis_verdict,
                              siflc_a_candidate, siflc_a_gain, unexplained)
from vdsiflc.metrics import mission_metrics
from vdsiflc.plots import mission_figure
from vdsiflc.report import Bullets, Document, Figure, Heading, Paragraph, Table
from vdsiflc.scenario import load_scenario
from vdsiflc.paper import paper_tables, table5_spans
from vdsiflc.simulate import baseline_of, strict_json

ORDERS = (0.5, 0.8, 1.0, 1.1, 1.3, 1.6)
SCALES = (5.0, 10.0, 15.0, 20.0, 25.0)
L20_CONFIG = "paper_L20"  # models/tuning/: the reading of difference (c) under which alpha3 pays
REPRO_RECORD = [*RECORD, "plant.d_wave", "plant.d_strong"]


def f4(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.4f}"


def _comparison_figure(runs: dict, columns: list[tuple[str, str, float]], path: Path, title: str) -> Path:
    """One panel per (column, label, t_max); one line per run."""
    fig, axes = plt.subplots(len(columns), 1, figsize=(9, 3.2 * len(columns)))
    for ax, (col, label, t_max) in zip(np.atleast_1d(axes), columns):
        for name, r in runs.items():
            m = r["time"] <= t_max
            ax.plot(r["time"][m], r[col][m], lw=1, label=name)
        ax.set_ylabel(label)
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    if columns[0][0] == "plant.z":
        axes[0].invert_yaxis()
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _wave_figure(r, path: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    axes[0].plot(r["time"], r["plant.d_wave"], lw=0.6)
    axes[0].set_ylabel("conventional wave [m/s]")
    axes[1].plot(r["time"], r["mission.strong"] * r["plant.d_strong"], lw=0.6, color="tab:red")
    axes[1].set_ylabel("internal wave (gated) [m/s]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Figure 11: the disturbances on dz/dt over the mission")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


WRITER = "vdsiflc reproduce"


def reproduce(out: Path, quick: bool = False, tune_dir: Path | None = None, progress=print) -> dict:
    """The paper's experiments on the FMUs, Table 5, the claims checked, and the report, written
    as one folder (cosim.files.written_whole: an earlier report is replaced only when this one
    is complete; a folder holding anything else is refused before anything runs)."""
    with written_whole(out, WRITER) as stage:
        data = _reproduce(stage, quick, tune_dir, progress)
    progress(f"report: {out / 'report.md'} and {out / 'report.html'} ({data['elapsed']:.0f} s)")
    return data


def _reproduce(out: Path, quick: bool, tune_dir: Path | None, progress) -> dict:
    started = time.perf_counter()
    (out / "runs").mkdir()
    params = default_parameters()  # Pareto solution 1, written out so the report states it
    mission = load_scenario("paper_mission")
    data: dict = {"quick": quick}
    with DepthLoop(step=0.01, record=REPRO_RECORD) as loop:
        figures = _fixed_order_and_scale_experiments(loop, params, out, data, progress)
        mission_figures, known = _mission_experiments(loop, params, mission, out, data, progress)
        figures.update(mission_figures)
    given = tune_dir is not None
    data["pareto"], tune_dir = _table5_run(out, quick, tune_dir, progress)
    data["claims"] = claims(data, paper_tables())
    fronts = {"This report's own NSGA-II run (Table 5 above)": data["pareto"]}
    if not (quick or given):  # (c)'s proxy checked by a full run under the one reading that makes alpha3 pay
        fronts[f"A full NSGA-II run with L = 20 m ({L20_CONFIG}, in tune_L20/)"] = _tune_run(
            out / "tune_L20", L20_CONFIG, 100, 100, None, progress)
    with DepthLoop(step=0.01, record=REPRO_RECORD) as loop:
        found, data["siflc_a_orders"] = findings(loop, params, paper_tables(), fronts, known, progress)
    about = paper_tables()["claims"]["about"]
    data["differences"] = [_finding_data(f, about) for f in found]
    data["elapsed"] = time.perf_counter() - started
    doc = _document(data, figures, params, mission, tune_dir, paper_tables())
    _differences_section(doc, found, data["siflc_a_orders"], about)
    doc.add(Paragraph(f"Generated in {data['elapsed']:.0f} s."))
    (out / "tables.json").write_text(json.dumps(strict_json(data), indent=1, allow_nan=False))
    doc.write(out)
    return data


def _fixed_order_and_scale_experiments(loop, params, out: Path, data: dict, progress) -> dict:
    """Figures 5-6 (fixed orders) and 8-9 (fixed scale factors): SIFLC on a calm 20 m dive."""
    step_calm = replace(load_scenario("tuning"), plant={"waves": False})
    progress("figures 5-6: fixed orders")
    orders = {f"alpha = {a}": loop.run(step_calm, {**baseline_of(params), "alpha_siflc": a}) for a in ORDERS}
    panels = [("plant.z", "depth z [m]", 60.0), ("plant.q", "pitch rate q [rad/s]", 8.0)]
    fig56 = _comparison_figure(orders, panels, out / "fig05_06_orders.png",
                               "Figures 5-6: depth and pitch rate for fixed orders (K_s = b, calm water)")
    data["orders"] = {k: _step_summary(r, step_calm) for k, r in orders.items()}
    progress("figures 8-9: fixed scale factors")
    scales = {f"K_s = {s:g}": loop.run(step_calm, {**baseline_of(params), "alpha_siflc": 1.1, "K_s": s})
              for s in SCALES}
    fig89 = _comparison_figure(scales, panels, out / "fig08_09_scales.png",
                               "Figures 8-9: depth and pitch rate for fixed scale factors (alpha = 1.1)")
    data["scales"] = {k: _step_summary(r, step_calm) for k, r in scales.items()}
    return {"fig56": fig56, "fig89": fig89}


def _mission_experiments(loop, params, mission, out: Path, data: dict, progress) -> tuple[dict, MissionRuns]:
    """Figure 12 and Tables 6-7: VD-SIFLC, SIFLC-A (K_s root-found to VD-SIFLC's ITAE) and SIFLC-B
    on the mission, at the stated internal-wave strength and at STRONG_X10, literal and lagged
    scale factor; every run kept as CSV beside the report, and handed on to the findings."""
    progress("figure 12, tables 6-7: VD-SIFLC, SIFLC-A (root-found K_s), SIFLC-B")
    t0 = time.perf_counter()
    vd = loop.run(mission, params)
    wall = time.perf_counter() - t0
    m_vd = mission_metrics(vd)
    k_a, n_root = siflc_a_gain(loop, mission, params, m_vd["itae"])
    strong = {"sigma_w_strong": STRONG_X10}
    lagged = {**params, "scale_tau": 1.0}  # docs/models.md 2.5: the factor 'should change gently'
    runs = {"vdsiflc": vd, "siflc_a": loop.run(mission, siflc_a_candidate(params)(k_a)),
            "siflc_b": loop.run(mission, baseline_of(params)),
            "vdsiflc_strong50": loop.run(mission, params, plant=strong),
            "siflc_b_strong50": loop.run(mission, baseline_of(params), plant=strong),
            "vdsiflc_lag": loop.run(mission, lagged), "vdsiflc_lag_strong50": loop.run(mission, lagged, plant=strong)}
    for name, r in runs.items():
        save_csv(r, out / "runs" / f"{name}.csv")
    data.update({"siflc_a_K_s": k_a, "siflc_a_root_runs": n_root, "mission_wall_time": wall,
                 "real_time_factor": mission.stop_time / wall,
                 "metrics": {name: mission_metrics(r) for name, r in runs.items()}})
    fig12 = mission_figure({"VD-SIFLC": vd, f"SIFLC-A (K_s = {k_a:.4f})": runs["siflc_a"]}, out / "fig12_mission.png",
                           title="Figure 12: VD-SIFLC (Pareto solution 1) against SIFLC-A on the mission")
    return ({"fig12": fig12, "fig11": _wave_figure(vd, out / "fig11_waves.png")},
            MissionRuns(runs, data["metrics"], k_a))


def _table5_run(out: Path, quick: bool, tune_dir: Path | None, progress) -> tuple[list[dict], str]:
    """Table 5: the Pareto set of a vdsiflc tune run (made here unless tune_dir names one), and
    where it comes from, for the report."""
    progress("table 5: Pareto set" + (f" from {tune_dir}" if tune_dir else " (running NSGA-II)"))
    if tune_dir is None:
        pop, gens = (12, 4) if quick else (100, 100)
        return (_tune_run(out / "tune", "paper", pop, gens, 1 if quick else None, progress),
                "tune/, this report's own run")
    from vdsiflc.tuning.outputs import read_pareto

    return read_pareto(tune_dir), str(tune_dir)


def _tune_run(run_dir: Path, config: str, pop: int, gens: int, workers: int | None, progress) -> list[dict]:
    """A vdsiflc tune run into its own folder (replaced), and its Pareto set. The result does not
    depend on the number of workers."""
    from vdsiflc.tuning.command import tune
    from vdsiflc.tuning.outputs import read_pareto

    progress(f"NSGA-II: {config}, {pop} x {gens}, into {run_dir}")
    tune(config, pop, gens, 1, workers, None, run_dir, force=True)
    return read_pareto(run_dir)


def _percent_span(xs: list[float]) -> str:
    return f"{min(xs):.0%}" if max(xs) - min(xs) < 0.005 else f"{min(xs):.0%}-{max(xs):.0%}"


def ratio_verdict(ratios: list[float], claimed: float, about: float) -> str:
    """'smaller: yes; about 60 %: no (88 %)': whether every ratio is below 1, and whether every
    one lies within `about` (relative) of the claimed value."""
    smaller = all(r < 1 for r in ratios)
    near = all(abs(r - claimed) <= about * claimed for r in ratios)
    return (f"smaller: {'yes' if smaller else 'no'}; about {claimed:.0%}: "
            f"{'yes' if near else 'no'} ({_percent_span(ratios)})")


def count_verdict(flags: list[bool], claimed: int) -> str:
    verdict = "yes" if sum(flags) >= claimed else "no"
    return f"{sum(flags)} of {len(flags)}: {verdict} (claimed {claimed} of {len(flags)})"


def claims(data: dict, paper: dict) -> list[list[str]]:
    """The paper's headline claims (tables.toml [claims]) against this run's metrics, each with a
    computed verdict."""
    c, t6, m = paper["claims"], paper["table6"], data["metrics"]

    def ratios(ours: str, base: str, key: str) -> list[float]:
        return [abs(v[key]) / abs(a[key]) for v, a in zip(m[ours]["blocks"], m[base]["blocks"])]

    def lower(ours: str, base: str) -> list[bool]:
        return [v["ise"] < b["ise"] for v, b in zip(m[ours]["ise_q"], m[base]["ise_q"])]

    paper_q = [abs(a) / abs(b) for a, b in zip(t6["q_extremum_vdsiflc"], t6["q_extremum_siflc_a"])]
    paper_th = [abs(a) / abs(b) for a, b in zip(t6["theta_extremum_deg_vdsiflc"], t6["theta_extremum_deg_siflc_a"])]
    q, th = ratios("vdsiflc", "siflc_a", "q_extremum"), ratios("vdsiflc", "siflc_a", "theta_extremum_deg")
    n = c["ise_windows_lower"]
    factor = data["real_time_factor"]
    rows = [
        ["pitch-rate extremum, VD-SIFLC / SIFLC-A", f"about {c['q_extremum_ratio']:.0%} (text); "
         f"{_percent_span(paper_q)} (Table 6)", _percent_span(q), ratio_verdict(q, c["q_extremum_ratio"], c["about"])],
        ["pitch-angle extremum, VD-SIFLC / SIFLC-A", f"about {c['theta_extremum_ratio']:.0%} (text); "
         f"{_percent_span(paper_th)} (Table 6)", _percent_span(th),
         ratio_verdict(th, c["theta_extremum_ratio"], c["about"])],
    ]
    for label, ours, base in (
            ("ISE of q below SIFLC-B's in every window: literal selector, sigma_w_strong = 5", "vdsiflc", "siflc_b"),
            (f"the same, sigma_w_strong = {STRONG_X10:g}", "vdsiflc_strong50", "siflc_b_strong50"),
            ("the same with scale_tau = 1 s, sigma_w_strong = 5", "vdsiflc_lag", "siflc_b"),
            (f"the same with scale_tau = 1 s, sigma_w_strong = {STRONG_X10:g}", "vdsiflc_lag_strong50",
             "siflc_b_strong50")):
        flags = lower(ours, base)
        rows.append([label, f"{n} of {len(flags)} (Table 7)", f"{sum(flags)} of {len(flags)}", count_verdict(flags, n)])
    rows.append(["simulation faster than real time", f"about {c['real_time_factor']:g} x (MATLAB)", f"{factor:.0f} x",
                 f"faster: {'yes' if factor > 1 else 'no'}; about {c['real_time_factor']:g} x: "
                 f"{'yes' if abs(factor - c['real_time_factor']) <= c['about'] * c['real_time_factor'] else 'no'} "
                 f"({factor:.0f} x: compiled FMUs, not MATLAB)"])
    return rows


def _document(data: dict, figures: dict, params: dict, mission, tune_dir: str, paper: dict) -> Document:
    t6, t7, t5 = paper["table6"], paper["table7"], paper["table5"]
    m = data["metrics"]
    m_vd, m_a = m["vdsiflc"], m["siflc_a"]
    doc = Document("Reproducing Zhu et al. (2022) on the vdsiflc FMUs")
    doc.add(Paragraph(
        "Every result below comes from the controller, plant and mission FMUs built from this repository, run by "
        "the cosim master at h = 0.01 s; the paper's numbers are those of its Tables 5-7 "
        "(Fractal Fract. 2022, 6(10), 577), kept in models/paper/tables.toml. Mission: docs/models.md section 3 "
        f"(steps to 20/40/20/40 m, internal waves 200-260 s into each block, sea seed {mission.seed}). Parameters: "
        "Pareto solution 1 unless said." + (" This is a --quick run: the Pareto set comes from a reduced NSGA-II run."
                                             if data["quick"] else "")))
    doc.add(Heading("Headline claims, checked"),
            Table(["claim", "paper", "ours", "verdict"], data["claims"]),
            Paragraph(f"SIFLC-A: K_s = {data['siflc_a_K_s']:.6f} found by scipy's brentq ({data['siflc_a_root_runs']} "
                      f"mission runs) so that its mission ITAE equals VD-SIFLC's (e^{m_vd['log_itae']:.4f}); "
                      f"SIFLC-B: K_s = b = {params['b']}. 'About x' holds within {paper['claims']['about']:.0%} of x."))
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
    doc.add(Heading("Figure 11: conventional and internal waves"), Figure(figures["fig11"], "d_wave and strong * "
            "d_strong (zeta = 0.1, w0 = 1.2 rad/s, sigma_w = 0.5 and 5, noise_psd = 0.01)"))
    rows = []
    for i, (v, a) in enumerate(zip(m_vd["blocks"], m_a["blocks"])):
        rows.append([str(i + 1), f4(v["settling_time"]), f4(a["settling_time"]), f4(t6["settling_time_vdsiflc"][i]),
                     f4(t6["settling_time_siflc_a"][i]), f4(v["q_extremum"]), f4(a["q_extremum"]),
                     f4(t6["q_extremum_vdsiflc"][i]), f4(t6["q_extremum_siflc_a"][i]), f4(v["theta_extremum_deg"]),
                     f4(a["theta_extremum_deg"]), f4(t6["theta_extremum_deg_vdsiflc"][i]),
                     f4(t6["theta_extremum_deg_siflc_a"][i])])
    rows.append(["ITAE (e^x)", f4(m_vd["log_itae"]), f4(m_a["log_itae"]), f4(t6["log_itae_vdsiflc"]),
                 f4(t6["log_itae_siflc_a"]), "", "", "", "", "", "", "", ""])
    doc.add(Heading("Figure 12 and Table 6: VD-SIFLC against SIFLC-A"), Figure(figures["fig12"], "the mission, "
            "VD-SIFLC and SIFLC-A (the layout of the paper's Figure 12, with order and scale factor below)"),
            Table(["step", "t_s VD", "t_s A", "paper VD", "paper A", "q VD", "q A", "paper VD", "paper A",
                   "theta VD [deg]", "theta A", "paper VD", "paper A"], rows,
                  "Table 6: settling time (2 %) [s], extrema of q [rad/s] and theta [deg] per depth step; "
                  "mission ITAE as e^x."))
    names = ("vdsiflc", "vdsiflc_lag", "siflc_b", "vdsiflc_strong50", "vdsiflc_lag_strong50", "siflc_b_strong50")
    t7rows = [[f"{w[0]:g}-{w[1]:g}", *(f4(m[n]["ise_q"][i]["ise"]) for n in names), f4(t7["ise_q_vdsiflc"][i]),
               f4(t7["ise_q_siflc_b"][i])] for i, w in enumerate(mission.windows)]
    doc.add(Heading("Table 7: ISE of q during the internal waves, VD-SIFLC against SIFLC-B"),
            Table(["window [s]", "VD", "VD lag 1 s", "SIFLC-B", f"VD, {STRONG_X10:g}", f"VD lag, {STRONG_X10:g}",
                   f"SIFLC-B, {STRONG_X10:g}", "paper VD", "paper SIFLC-B"], t7rows,
                  "ISE of q [rad^2/s] over each 60 s internal-wave window: VD-SIFLC with the literal selector and "
                  "with scale_tau = 1 s, and SIFLC-B, at the stated internal-wave strength sigma_w_strong = 5 and at "
                  f"{STRONG_X10:g} (docs/models.md 1.2: only the latter matches the paper's magnitude)."))
    pareto = data["pareto"]
    spans = table5_spans()
    t5rows = [[key, f4(min(r[key] for r in pareto)), f4(max(r[key] for r in pareto)), f4(spans[key][0]),
               f4(spans[key][1])] for key in ("k", "b", "a1", "a2", "alpha3", "T_PWM", "D_PWM", "t_s", "log_ITAE",
                                              "q_max")]
    doc.add(Heading("Table 5: a Pareto set from vdsiflc tune"),
            Paragraph(f"{len(pareto)} solutions from {tune_dir} (objectives on the tuning scenario: a 20 m dive in "
                      "120 s with conventional waves)."),
            Table(["column", "min", "max", "paper min", "paper max"], t5rows, "Span of each column of the Pareto set."))
    itae_t5 = t5["rows"][0][t5["columns"].index("log_ITAE")]
    doc.add(Heading("Where our numbers differ from the paper's, and why"), Bullets([
        "The paper does not say how its white noise was scaled; noise_psd = 0.01 (docs/models.md 1.2) reproduces its "
        "settling times. With it, the stated internal-wave strength (sigma_w = 5) gives an ISE of q about 100 times "
        f"smaller than Table 7; sigma_w_strong = {STRONG_X10:g} gives the paper's magnitude. Both are shown.",
        "The paper's mission profile, its fractional-distance range L (d_range = 50 m here), and the lag of its "
        "scale-factor selector are not stated (docs/models.md 2.3, 2.5, 3); the literal selector is used here.",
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
    return doc


def _finding_data(f: Finding, about: float) -> dict:
    """A Finding as tables.json keeps it: every number and verdict of its table."""
    return {"key": f.key, "title": f.title,
            "numbers": [{"label": n.label, "paper": n.paper, "count": n.count} for n in f.numbers],
            "literal": f.literal,
            "hypotheses": [{"label": h.label, "why": h.why, "values": h.values, "fitted": h.fitted,
                            "verdict": hypothesis_verdict(f, h.values, about)} for h in f.hypotheses],
            "unexplained": unexplained(f, about), "notes": f.notes}


def _shipped(found: list[Finding], about: float) -> str:
    """Which setting ships, and why: stated once here, with the verdicts it rests on computed."""
    whole = [f"{h.label} ({f.key})" for f in found for h in f.hypotheses
             if hypothesis_verdict(f, h.values, about).startswith("explains")]
    return (
        "What ships by default: the literal reading, the first row of every table. SIFLC of order 1 "
        "(alpha_siflc = 1: the signed-distance SIFLC with e and de/dt that section 2.1.1 builds on), scale_tau = 0 "
        "(the selector as its formula reads), current = 0, the settling band 2 % of the step, the ISE of q over "
        "the internal-wave window (Table 7's formula), sigma_w_strong = 5 and noise_psd = 0.01 (docs/models.md "
        "1.2). None of the hypotheses is stated by the paper, and "
        + (f"only {', '.join(whole)} explains its difference whole" if whole else
           "none explains its difference whole: each that matches a number misses or loses another, or was fitted")
        + ", so no default changes. Each is one start value away (alpha_siflc, K_s, k, scale_tau, a1 = a2 = b, "
        "memory, d_range; plant current, noise_psd, sigma_w_strong, seed: `vdsiflc simulate --set`), a scenario "
        "change, or a metric reading (metrics.json has ise_q_blocks beside ise_q; "
        "mission_metrics(..., band_of='final')). docs/paper.md says the same.")


def _differences_section(doc: Document, found: list[Finding], orders: list[list[str]], about: float) -> None:
    """One table per difference: the literal reading (ours before), each hypothesis (ours after),
    the paper; with the verdict computed from them, and what stays unexplained said plainly."""
    doc.add(Heading("The four differences from the paper, tested"), Paragraph(
        "Each table holds the numbers a difference concerns: ours under the literal reading (the default), ours "
        "under each hypothesis, and the paper's, all recomputed from runs of the FMUs on every reproduce. A number "
        f"'matches' within {about:.0%} of the paper's (a count: when equal) and is 'closer' when its gap to the "
        "paper is at most half the literal reading's. A hypothesis 'explains' a difference when every number the "
        "literal reading misses then matches and none it matched is lost; 'partly' when some move to or toward the "
        "paper. A reading marked fitted had one of its values chosen to meet a number of the paper's; it shows "
        "what could explain a difference, and a number only it matches stays unexplained."))
    for f in found:
        rows = [["literal reading (the default)", *(fmt(n, v) for n, v in zip(f.numbers, f.literal)), ""]]
        rows += [[h.label, *(fmt(n, v) for n, v in zip(f.numbers, h.values)), hypothesis_verdict(f, h.values, about)]
                 for h in f.hypotheses]
        rows.append(["the paper", *(fmt(n, n.paper) for n in f.numbers), ""])
        doc.add(Heading(f"({f.key}) {f.title}", 3), Table(["reading", *(n.label for n in f.numbers), "verdict"], rows),
                Bullets([f"{h.label}: {h.why}." for h in f.hypotheses]), Paragraph(" ".join(f.notes)))
        if f.key == "a":
            doc.add(Table(["SIFLC order", "K_s (ITAE = VD-SIFLC's)", "q, step 1 [rad/s]", "theta, step 1 [deg]",
                           "t_s, step 1 [s]"], orders, "SIFLC-A over its fixed order, each with K_s root-found to "
                          "VD-SIFLC's mission ITAE."))
        missing = unexplained(f, about)
        doc.add(Paragraph("Unexplained: " + "; ".join(missing) + "." if missing else
                          "Each number of this difference is matched by some reading that loses no other; the "
                          "verdicts say which."))
    doc.add(Paragraph(_shipped(found, about)))


def _step_summary(r, scenario) -> dict:
    m = mission_metrics(r)["blocks"][0]
    early = (r["time"] > 0.015) & (r["time"] < 2.0)  # after the first command, for 2 s
    return {"settling_time": m["settling_time"], "q_extremum": m["q_extremum"],
            "reverses": bool(np.min(r["controller.u"][early]) < 0),
            "final_error": float(r["mission.z_ref"][-1] - r["plant.z"][-1])}
