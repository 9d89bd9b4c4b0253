"""`vdsiflc reproduce`: the paper's experiments on the shipped FMUs (vdsiflc.analysis), through
cosim, with our numbers next to the published ones (models/paper/tables.toml), as Markdown + PNG
and as one self-contained HTML page (vdsiflc.documents). Every number in a table is also in
tables.json, and the runs behind Tables 6 and 7 are kept as CSV (runs/), so each can be
recomputed from its run."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from cosim.base.document import Paragraph
from cosim.base.result_folders import written_whole
from cosim.results import save_csv
from vdsiflc.analysis import findings
from vdsiflc.analysis.claims import claims
from vdsiflc.analysis.experiments import REPRO_RECORD, fixed_orders, fixed_scales, mission_runs, step_summary
from vdsiflc.analysis.findings import MEASURED
from vdsiflc.commands.tuning_folder import run_in_folder
from vdsiflc.depth_loop import DepthLoop, default_parameters
from vdsiflc.documents.differences import QUICK_TUNING, finding_data, section
from vdsiflc.documents.reproduce_report import report
from vdsiflc.formats import strict_json
from vdsiflc.paper import paper_tables
from vdsiflc.plots import comparison_figure, mission_figure, wave_figure
from vdsiflc.product_fmus import build_all
from vdsiflc.scenario import load_scenario
from vdsiflc.tuning.config import DEFAULT_CONFIG, DEFAULT_GENS, DEFAULT_POP, DEFAULT_SEED, load_config
from vdsiflc.tuning.pareto import read_pareto

WRITER = "vdsiflc reproduce"
L20_CONFIG = "paper_L20"  # models/tuning/: the reading of difference (c) under which alpha3 pays
PANELS = [("plant.z", "depth z [m]", 60.0), ("plant.q", "pitch rate q [rad/s]", 8.0)]


def reproduce(out: Path, quick: bool = False, tune_dir: Path | None = None, progress=print) -> dict:
    """The paper's experiments on the FMUs, Table 5, the claims checked, and the report, written
    as one folder (cosim.base.result_folders.written_whole: an earlier report is replaced only when this one
    is complete; a folder holding anything else is refused before anything runs)."""
    with written_whole(out, WRITER) as stage:
        data = _reproduce(stage, quick, tune_dir, progress)
    progress(f"report: {out / 'report.md'} and {out / 'report.html'} ({data['elapsed']:.0f} s)")
    return data


def _dives(loop, params: dict, out: Path, data: dict, progress) -> dict:
    """Figures 5-6 (fixed orders) and 8-9 (fixed scale factors): SIFLC on a calm 20 m dive."""
    progress("figures 5-6: fixed orders")
    orders = fixed_orders(loop, params)
    fig56 = comparison_figure(orders, PANELS, out / "fig05_06_orders.png",
                              "Figures 5-6: depth and pitch rate for fixed orders (K_s = b, calm water)")
    data["orders"] = {k: step_summary(r) for k, r in orders.items()}
    progress("figures 8-9: fixed scale factors")
    scales = fixed_scales(loop, params)
    fig89 = comparison_figure(scales, PANELS, out / "fig08_09_scales.png",
                              "Figures 8-9: depth and pitch rate for fixed scale factors (alpha = 1.1)")
    data["scales"] = {k: step_summary(r) for k, r in scales.items()}
    return {"fig56": fig56, "fig89": fig89}


def _mission(loop, params: dict, mission, out: Path, data: dict, progress):
    """Figure 12 and Tables 6-7, every run kept as CSV beside the report."""
    progress("figure 12, tables 6-7: VD-SIFLC, SIFLC-A (root-found K_s), SIFLC-B")
    known, numbers = mission_runs(loop, params, mission)
    data.update(numbers)
    say = _now_and_then(progress)  # about 2 s a file
    for i, (name, r) in enumerate(known.results.items()):
        say(f"runs/: the mission runs behind tables 6-7 as CSV, {name}.csv ({i + 1} of {len(known.results)})")
        save_csv(r, out / "runs" / f"{name}.csv")
    vd, a = known.results["vdsiflc"], known.results["siflc_a"]
    progress("figures 11-12: the mission and its waves")
    fig12 = mission_figure({"VD-SIFLC": vd, f"SIFLC-A (K_s = {known.k_a:.4f})": a}, out / "fig12_mission.png",
                           title="Figure 12: VD-SIFLC (Pareto solution 1) against SIFLC-A on the mission")
    return {"fig12": fig12, "fig11": wave_figure(vd, out / "fig11_waves.png")}, known


def _tune_run(run_dir: Path, config: str, pop: int, gens: int, workers: int | None, progress) -> list[dict]:
    """A tuning run into its own folder, and its Pareto set (which does not depend on the workers)."""
    progress(f"NSGA-II: {config}, {pop} x {gens}, into {run_dir}")
    run_in_folder(config, pop, gens, DEFAULT_SEED, workers, None, run_dir, force=True, progress=_now_and_then(progress))
    return read_pareto(run_dir)


def _now_and_then(progress, every: float = 10.0):
    """progress for a source that says something every generation (a full run has 100 of about
    1.6 s): its first line, then one when `every` seconds have passed since the last."""
    last = -math.inf

    def say(line: str) -> None:
        nonlocal last
        if time.perf_counter() - last >= every:
            last = time.perf_counter()
            progress(line)
    return say


def _table5(out: Path, quick: bool, tune_dir: Path | None, progress) -> tuple[list[dict], str]:
    """Table 5: the Pareto set of a tuning run (made here unless tune_dir names one), and where it
    comes from, for the report."""
    progress("table 5: Pareto set" + (f" from {tune_dir}" if tune_dir else " (running NSGA-II)"))
    if tune_dir is None:
        pop, gens = QUICK_TUNING if quick else (DEFAULT_POP, DEFAULT_GENS)
        return (_tune_run(out / "tune", DEFAULT_CONFIG, pop, gens, 1 if quick else None, progress),
                "tune/, this report's own run")
    return read_pareto(tune_dir), str(tune_dir)


def _reproduce(out: Path, quick: bool, tune_dir: Path | None, progress) -> dict:
    started = time.perf_counter()
    build_all()
    (out / "runs").mkdir()
    params = default_parameters()  # Pareto solution 1, written out so the report states it
    mission, paper = load_scenario("paper_mission"), paper_tables()
    data: dict = {"quick": quick}
    with DepthLoop(step=0.01, record=REPRO_RECORD) as loop:
        figures = _dives(loop, params, out, data, progress)
        mission_figures, known = _mission(loop, params, mission, out, data, progress)
        figures.update(mission_figures)
    given = tune_dir is not None
    data["pareto"], tune_dir = _table5(out, quick, tune_dir, progress)
    data["claims"] = claims(data, paper)
    fronts = {"This report's own NSGA-II run (Table 5 above)": data["pareto"]}
    if not (quick or given):  # (c)'s proxy checked by a full run under the one reading that makes alpha3 pay
        short_l = load_config(L20_CONFIG).fixed["d_range"]
        fronts[f"A full NSGA-II run with L = {short_l:g} m ({L20_CONFIG}, in tune_L20/)"] = _tune_run(
            out / "tune_L20", L20_CONFIG, DEFAULT_POP, DEFAULT_GENS, None, progress)
    with DepthLoop(step=0.01, record=MEASURED) as loop:  # the findings read only these columns
        found, data["siflc_a_orders"] = findings(loop, params, paper, fronts, known, progress)
    about = paper["claims"]["about"]
    data["differences"] = [finding_data(f, about) for f in found]
    data["elapsed"] = time.perf_counter() - started
    doc = report(data, figures, params, mission, tune_dir, paper)
    section(doc, found, data["siflc_a_orders"], about)
    doc.add(Paragraph(f"Generated in {data['elapsed']:.0f} s."))
    (out / "tables.json").write_text(json.dumps(strict_json(data), indent=1, allow_nan=False))
    doc.write(out)
    return data
