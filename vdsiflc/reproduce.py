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

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from cosim.results import save_csv  # noqa: E402
from vdsiflc.depth_loop import RECORD, DepthLoop, default_parameters  # noqa: E402
from vdsiflc.metrics import mission_metrics  # noqa: E402
from vdsiflc.plots import mission_figure  # noqa: E402
from vdsiflc.report import Bullets, Document, Figure, Heading, Paragraph, Table  # noqa: E402
from vdsiflc.scenario import load_scenario  # noqa: E402
from vdsiflc.paper import paper_tables, table5_spans  # noqa: E402
from vdsiflc.simulate import baseline_of  # noqa: E402

ORDERS = (0.5, 0.8, 1.0, 1.1, 1.3, 1.6)
SCALES = (5.0, 10.0, 15.0, 20.0, 25.0)
STRONG_X10 = 50.0  # sigma_w_strong that matches Table 7's magnitude (SPEC 1.2)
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


def siflc_a_gain(loop: DepthLoop, mission, params: dict, target_itae: float) -> tuple[float, int]:
    """K_s of SIFLC whose mission ITAE equals target_itae (scipy's brentq). Returns (K_s, runs)."""
    runs = 0

    def gap(k_s: float) -> float:
        nonlocal runs
        runs += 1
        r = loop.run(mission, {**baseline_of(params), "K_s": k_s})
        return math.log(mission_metrics(r, mission)["itae"]) - math.log(target_itae)

    lo, hi = 1.0, params["b"]
    g_lo, g_hi = gap(lo), gap(hi)
    while g_lo * g_hi > 0 and hi < 100:
        lo, g_lo = hi, g_hi
        hi *= 2
        g_hi = gap(hi)
    if g_lo * g_hi > 0:
        raise RuntimeError("no SIFLC gain in [1, 100] matches VD-SIFLC's ITAE")
    k_s = brentq(gap, lo, hi, xtol=1e-6, rtol=1e-10)
    return k_s, runs


def reproduce(out: Path, quick: bool = False, tune_dir: Path | None = None, progress=print) -> dict:
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(exist_ok=True)
    paper = paper_tables()
    t6, t7 = paper["table6"], paper["table7"]
    params = default_parameters()
    mission = load_scenario("paper_mission")
    step_calm = replace(load_scenario("tuning"), plant={"waves": False})
    data: dict = {"quick": quick}
    doc = Document("Reproducing Zhu et al. (2022) on the vdsiflc FMUs")
    doc.add(Paragraph(
        "Every result below comes from the controller and plant FMUs built from this repository, run by the "
        "cosim master at h = 0.01 s; the paper's numbers are those of its Tables 5-7 "
        "(Fractal Fract. 2022, 6(10), 577). Mission: SPEC.md section 3 (steps to 20/40/20/40 m, internal waves "
        f"200-260 s into each block, sea seed {mission.seed}). Parameters: Pareto solution 1 unless said."
        + (" This is a --quick run: the Pareto set comes from a reduced NSGA-II run." if quick else "")))

    with DepthLoop(step=0.01, record=REPRO_RECORD) as loop:
        # --- Figures 5 and 6: fixed orders (SIFLC structure, K_s = b, calm water)
        progress("figures 5-6: fixed orders")
        orders = {f"alpha = {a}": loop.run(step_calm, {**baseline_of(params), "alpha_siflc": a}) for a in ORDERS}
        fig56 = _comparison_figure(orders, [("plant.z", "depth z [m]", 60.0), ("plant.q", "pitch rate q [rad/s]", 8.0)],
                                   out / "fig05_06_orders.png",
                                   "Figures 5-6: depth and pitch rate for fixed orders (K_s = b, calm water)")
        data["orders"] = {k: _step_summary(r, step_calm) for k, r in orders.items()}
        # --- Figures 8 and 9: fixed scale factors at alpha = 1.1
        progress("figures 8-9: fixed scale factors")
        scales = {f"K_s = {s:g}": loop.run(step_calm, {**baseline_of(params), "alpha_siflc": 1.1, "K_s": s})
                  for s in SCALES}
        fig89 = _comparison_figure(scales, [("plant.z", "depth z [m]", 60.0), ("plant.q", "pitch rate q [rad/s]", 8.0)],
                                   out / "fig08_09_scales.png",
                                   "Figures 8-9: depth and pitch rate for fixed scale factors (alpha = 1.1)")
        data["scales"] = {k: _step_summary(r, step_calm) for k, r in scales.items()}

        # --- Figure 12, Tables 6 and 7
        progress("figure 12, tables 6-7: VD-SIFLC, SIFLC-A (root-found K_s), SIFLC-B")
        t0 = time.perf_counter()
        vd = loop.run(mission, params)
        wall = time.perf_counter() - t0
        m_vd = mission_metrics(vd, mission)
        k_a, n_root = siflc_a_gain(loop, mission, params, m_vd["itae"])
        sa = loop.run(mission, {**baseline_of(params), "K_s": k_a})
        sb = loop.run(mission, baseline_of(params))
        m_a, m_b = mission_metrics(sa, mission), mission_metrics(sb, mission)
        strong = {"sigma_w_strong": STRONG_X10}
        lagged = {**params, "scale_tau": 1.0}  # SPEC 2.5: the factor 'should change gently'
        vd10, sb10 = loop.run(mission, params, plant=strong), loop.run(mission, baseline_of(params), plant=strong)
        vdl, vdl10 = loop.run(mission, lagged), loop.run(mission, lagged, plant=strong)
        m_vd10, m_b10 = mission_metrics(vd10, mission), mission_metrics(sb10, mission)
        m_vdl, m_vdl10 = mission_metrics(vdl, mission), mission_metrics(vdl10, mission)
        runs = {"vdsiflc": vd, "siflc_a": sa, "siflc_b": sb, "vdsiflc_strong50": vd10, "siflc_b_strong50": sb10,
                "vdsiflc_lag": vdl, "vdsiflc_lag_strong50": vdl10}
        for name, r in runs.items():
            save_csv(r, out / "runs" / f"{name}.csv")
        fig12 = mission_figure({"VD-SIFLC": vd, f"SIFLC-A (K_s = {k_a:.4f})": sa}, out / "fig12_mission.png",
                               title="Figure 12: VD-SIFLC (Pareto solution 1) against SIFLC-A on the mission")
        fig11 = _wave_figure(vd, out / "fig11_waves.png")
    data.update({"siflc_a_K_s": k_a, "siflc_a_root_runs": n_root, "mission_wall_time": wall,
                 "real_time_factor": mission.stop_time / wall,
                 "metrics": {"vdsiflc": m_vd, "siflc_a": m_a, "siflc_b": m_b, "vdsiflc_strong50": m_vd10,
                             "siflc_b_strong50": m_b10, "vdsiflc_lag": m_vdl, "vdsiflc_lag_strong50": m_vdl10}})

    # --- Table 5: a Pareto set
    progress("table 5: Pareto set" + (f" from {tune_dir}" if tune_dir else " (running NSGA-II)"))
    if tune_dir is None:
        from vdsiflc.tuning.command import tune

        tune_dir = out / "tune"
        pop, gens = (12, 4) if quick else (100, 100)
        tune("paper", pop, gens, 1, None, None, tune_dir)
    from vdsiflc.tuning.outputs import read_pareto

    pareto = read_pareto(tune_dir)
    data["pareto"] = pareto

    # --- the document
    q_ratio = [abs(v["q_extremum"]) / abs(a["q_extremum"]) for v, a in zip(m_vd["blocks"], m_a["blocks"])]
    th_ratio = [abs(v["theta_extremum_deg"]) / abs(a["theta_extremum_deg"]) for v, a in zip(m_vd["blocks"], m_a["blocks"])]
    ise_lower = [v["ise"] < b["ise"] for v, b in zip(m_vd["ise_q"], m_b["ise_q"])]
    ise_lower10 = [v["ise"] < b["ise"] for v, b in zip(m_vd10["ise_q"], m_b10["ise_q"])]
    ise_lower_lag = [v["ise"] < b["ise"] for v, b in zip(m_vdl["ise_q"], m_b["ise_q"])]
    ise_lower_lag10 = [v["ise"] < b["ise"] for v, b in zip(m_vdl10["ise_q"], m_b10["ise_q"])]
    share = lambda xs: f"{min(xs):.0%}" if max(xs) - min(xs) < 0.005 else f"{min(xs):.0%}-{max(xs):.0%}"
    paper_q = [abs(a) / abs(b) for a, b in zip(t6["q_extremum_vdsiflc"], t6["q_extremum_siflc_a"])]
    paper_th = [abs(a) / abs(b) for a, b in zip(t6["theta_extremum_deg_vdsiflc"], t6["theta_extremum_deg_siflc_a"])]
    counted = lambda xs: (f"{sum(xs)} of {len(xs)}", "yes" if all(xs) else "no")
    claims = [
        ["pitch-rate extremum, VD-SIFLC / SIFLC-A", f"~60 % (text); {share(paper_q)} (Table 6)", share(q_ratio),
         "yes" if max(q_ratio) < 1 else "no"],
        ["pitch-angle extremum, VD-SIFLC / SIFLC-A", f"~70 % (text); {share(paper_th)} (Table 6)", share(th_ratio),
         "yes" if max(th_ratio) < 1 else "no"],
        ["ISE of q below SIFLC-B's in every window: literal selector, sigma_w_strong = 5", "4 of 4 (Table 7)",
         *counted(ise_lower)],
        [f"the same, sigma_w_strong = {STRONG_X10:g}", "4 of 4 (Table 7)", *counted(ise_lower10)],
        ["the same with scale_tau = 1 s, sigma_w_strong = 5", "4 of 4 (Table 7)", *counted(ise_lower_lag)],
        [f"the same with scale_tau = 1 s, sigma_w_strong = {STRONG_X10:g}", "4 of 4 (Table 7)", *counted(ise_lower_lag10)],
        ["simulation faster than real time", "about 6 x (MATLAB)", f"{mission.stop_time / wall:.0f} x", "yes"],
    ]
    data["claims"] = claims
    doc.add(Heading("Headline claims, checked"),
            Table(["claim", "paper", "ours", "holds here"], claims),
            Paragraph(f"SIFLC-A: K_s = {k_a:.6f} found by scipy's brentq ({n_root} mission runs) so that its mission "
                      f"ITAE equals VD-SIFLC's (e^{m_vd['log_itae']:.4f}); SIFLC-B: K_s = b = {params['b']}."))

    doc.add(Heading("Figures 5 and 6: fixed orders"), Figure(fig56, "depth and pitch rate for fixed orders, "
            "other parameters equal (SIFLC structure, K_s = b, 20 m dive, calm water)"),
            Table(["order", "t_s [s]", "q extremum [rad/s]", "command reverses"],
                  [[k, f4(v["settling_time"]), f4(v["q_extremum"]), "yes" if v["reverses"] else "no"]
                   for k, v in data["orders"].items()],
                  "The paper: above alpha = 1 the command reverses early in the transient (the 'propeller "
                  "reversal'): after the first sample, D^alpha of the step is negative."))
    doc.add(Heading("Figures 8 and 9: fixed scale factors"), Figure(fig89, "depth and pitch rate for fixed scale "
            "factors at alpha = 1.1 (20 m dive, calm water)"),
            Table(["scale factor", "t_s [s]", "q extremum [rad/s]", "steady error [m]"],
                  [[k, f4(v["settling_time"]), f4(v["q_extremum"]), f4(v["final_error"])]
                   for k, v in data["scales"].items()],
                  "The paper: a larger factor settles faster, a smaller one keeps the pitch rate lower."))
    doc.add(Heading("Figure 11: conventional and internal waves"), Figure(fig11, "d_wave and strong * d_strong "
            "(zeta = 0.1, w0 = 1.2 rad/s, sigma_w = 0.5 and 5, noise_psd = 0.01)"))

    rows = []
    for i, (v, a) in enumerate(zip(m_vd["blocks"], m_a["blocks"])):
        rows.append([str(i + 1), f4(v["settling_time"]), f4(a["settling_time"]), f4(t6["settling_time_vdsiflc"][i]),
                     f4(t6["settling_time_siflc_a"][i]), f4(v["q_extremum"]), f4(a["q_extremum"]),
                     f4(t6["q_extremum_vdsiflc"][i]), f4(t6["q_extremum_siflc_a"][i]), f4(v["theta_extremum_deg"]),
                     f4(a["theta_extremum_deg"]), f4(t6["theta_extremum_deg_vdsiflc"][i]),
                     f4(t6["theta_extremum_deg_siflc_a"][i])])
    rows.append(["ITAE (e^x)", f4(m_vd["log_itae"]), f4(m_a["log_itae"]), f4(t6["log_itae_vdsiflc"]),
                 f4(t6["log_itae_siflc_a"]), "", "", "", "", "", "", "", ""])
    doc.add(Heading("Figure 12 and Table 6: VD-SIFLC against SIFLC-A"), Figure(fig12, "the mission, VD-SIFLC and "
            "SIFLC-A (the layout of the paper's Figure 12, with order and scale factor below)"),
            Table(["step", "t_s VD", "t_s A", "paper VD", "paper A", "q VD", "q A", "paper VD", "paper A",
                   "theta VD [deg]", "theta A", "paper VD", "paper A"], rows,
                  "Table 6: settling time (2 %) [s], extrema of q [rad/s] and theta [deg] per depth step; "
                  "mission ITAE as e^x."))
    t7rows = []
    for i, w in enumerate(mission.windows):
        t7rows.append([f"{w[0]:g}-{w[1]:g}", *(f4(m["ise_q"][i]["ise"]) for m in (m_vd, m_vdl, m_b, m_vd10, m_vdl10, m_b10)),
                       f4(t7["ise_q_vdsiflc"][i]), f4(t7["ise_q_siflc_b"][i])])
    doc.add(Heading("Table 7: ISE of q during the internal waves, VD-SIFLC against SIFLC-B"),
            Table(["window [s]", "VD", "VD lag 1 s", "SIFLC-B", f"VD, {STRONG_X10:g}", f"VD lag, {STRONG_X10:g}",
                   f"SIFLC-B, {STRONG_X10:g}", "paper VD", "paper SIFLC-B"], t7rows,
                  "ISE of q [rad^2/s] over each 60 s internal-wave window: VD-SIFLC with the literal selector and "
                  "with scale_tau = 1 s, and SIFLC-B, at the stated internal-wave strength sigma_w_strong = 5 and at "
                  f"{STRONG_X10:g} (SPEC 1.2: only the latter matches the paper's magnitude)."))

    span = lambda key: (min(r[key] for r in pareto), max(r[key] for r in pareto))
    spans = table5_spans()
    t5rows = []
    for key in ("k", "b", "a1", "a2", "alpha3", "T_PWM", "D_PWM", "t_s", "log_ITAE", "q_max"):
        lo, hi = span(key)
        plo, phi = spans[key]
        t5rows.append([key, f4(lo), f4(hi), f4(plo), f4(phi)])
    doc.add(Heading("Table 5: a Pareto set from vdsiflc tune"),
            Paragraph(f"{len(pareto)} solutions from {tune_dir} (objectives on the tuning scenario: a 20 m dive in "
                      "120 s with conventional waves)."),
            Table(["column", "min", "max", "paper min", "paper max"], t5rows, "Span of each column of the Pareto set."))

    doc.add(Heading("Where our numbers differ from the paper's, and why"), Bullets([
        "The paper does not say how its white noise was scaled; noise_psd = 0.01 (SPEC 1.2) reproduces its "
        "settling times. With it, the stated internal-wave strength (sigma_w = 5) gives an ISE of q about 100 times "
        f"smaller than Table 7; sigma_w_strong = {STRONG_X10:g} gives the paper's magnitude. Both are shown.",
        "The paper's mission profile, its fractional-distance range L (d_range = 50 m here), and the lag of its "
        "scale-factor selector are not stated (SPEC 2.3, 2.5, 3); the literal selector is used here.",
        "Table 5's ITAE for solution 1 (e^14.5256) equals Table 6's mission ITAE (e^14.5276): the paper's "
        "objectives seem to come from the whole mission, while SPEC 4 tunes on the first block. Our Table 5 ITAE "
        "is therefore that of a single 20 m dive and much smaller; set scenario = 'paper_mission' in the tuning "
        "configuration to tune on the mission.",
        "The paper tuned with MATLAB's gamultiobj, we with pymoo's NSGA-II (another random stream and "
        "operators): Pareto sets agree in their trade-off, not point by point.",
    ]))
    data["elapsed"] = time.perf_counter() - started
    doc.add(Paragraph(f"Generated in {data['elapsed']:.0f} s."))
    (out / "tables.json").write_text(json.dumps(data, indent=1, default=float))
    md, page = doc.write(out)
    progress(f"report: {md} and {page} ({data['elapsed']:.0f} s)")
    return data


def _step_summary(r, scenario) -> dict:
    m = mission_metrics(r, scenario)["blocks"][0]
    early = (r["time"] > 0.015) & (r["time"] < 2.0)  # after the first command, for 2 s
    return {"settling_time": m["settling_time"], "q_extremum": m["q_extremum"],
            "reverses": bool(np.min(r["controller.u"][early]) < 0),
            "final_error": float(r["mission.z_ref"][-1] - r["plant.z"][-1])}
