"""`vdsiflc simulate`: run a mission with a parameter set, against a SIFLC baseline, and
write results.csv, a figure and the metrics (printed next to the paper's numbers)."""

from __future__ import annotations

import json
import math
import sys
import time
import tomllib
from pathlib import Path

from cosim.results import save_csv

from vdsiflc.depth_loop import PARAMETERS, DepthLoop, parameter_values
from vdsiflc.metrics import mission_metrics
from vdsiflc.plots import mission_figure
from vdsiflc.scenario import MODELS, load_scenario

PAPER = MODELS / "paper" / "tables.toml"


def baseline_of(params: dict) -> dict:
    """SIFLC-B of the paper: the same fractional distance slope k, fixed order 1, K_s = b."""
    b = params.get("b", read_defaults()["b"])
    return {**params, "mode": 1, "K_s": b, "alpha_siflc": 1.0}


def read_defaults() -> dict:
    return parameter_values([PARAMETERS / "pareto1_vdsiflc.ssv"])


class Progress:
    """Progress of a run on stderr, as a percentage when stderr is a terminal."""

    def __init__(self, label: str):
        self.label, self.tty, self.t0 = label, sys.stderr.isatty(), time.perf_counter()
        print(f"{label} ...", end="" if self.tty else "\n", file=sys.stderr, flush=True)

    def __call__(self, fraction: float) -> None:
        if self.tty:
            print(f"\r{self.label} ... {100 * fraction:3.0f} %", end="", file=sys.stderr, flush=True)

    def done(self, extra: str = "") -> float:
        elapsed = time.perf_counter() - self.t0
        print(f"{chr(13) if self.tty else ''}{self.label}: {elapsed:.2f} s{extra}", file=sys.stderr, flush=True)
        return elapsed


def _fmt(x: float, digits: int = 3) -> str:
    return "inf" if math.isinf(x) else f"{x:.{digits}f}"


def report(metrics: dict, calm: dict, base: dict, base_calm: dict, paper: dict | None) -> str:
    t6 = (paper or {}).get("table6", {})
    t7 = (paper or {}).get("table7", {})
    lines = ["", "Per depth step (ours | paper Table 6; the paper's baseline is SIFLC-A, ours SIFLC-B: K_s = b)",
             f"{'step':>4} {'t_s':>8} {'t_s calm':>8} {'paper':>8} | {'q_ext':>7} {'paper':>7} | "
             f"{'theta_ext':>9} {'paper':>8} || {'SIFLC t_s':>9} {'calm':>7} {'q_ext':>7} {'theta':>7}"]
    for i, (blk, cb, bb, bcb) in enumerate(zip(metrics["blocks"], calm["blocks"], base["blocks"], base_calm["blocks"])):
        p = lambda key: t6.get(key, [math.nan] * 4)[i] if i < len(t6.get(key, [])) else math.nan
        lines.append(f"{blk['block']:>4} {_fmt(blk['settling_time'], 2):>8} {_fmt(cb['settling_time'], 2):>8} "
                     f"{_fmt(p('settling_time_vdsiflc'), 2):>8} | {blk['q_extremum']:7.3f} {p('q_extremum_vdsiflc'):7.3f} | "
                     f"{blk['theta_extremum_deg']:9.2f} {p('theta_extremum_deg_vdsiflc'):8.2f} || "
                     f"{_fmt(bb['settling_time'], 2):>9} {_fmt(bcb['settling_time'], 2):>7} "
                     f"{bb['q_extremum']:7.3f} {bb['theta_extremum_deg']:7.2f}")
    lines.append(f"ITAE: e^{metrics['log_itae']:.4f} (paper VD-SIFLC e^{t6.get('log_itae_vdsiflc', math.nan)}); "
                 f"SIFLC-B e^{base['log_itae']:.4f}")
    if metrics["ise_q"]:
        lines.append("ISE of q per internal-wave window (ours | paper Table 7): VD-SIFLC, SIFLC-B")
        for i, (w, wb) in enumerate(zip(metrics["ise_q"], base["ise_q"])):
            pv = t7.get("ise_q_vdsiflc", [])
            pb = t7.get("ise_q_siflc_b", [])
            lines.append(f"  [{w['window'][0]:6.0f}, {w['window'][1]:6.0f}] s: {w['ise']:.4f} {wb['ise']:.4f} | "
                         f"{pv[i] if i < len(pv) else math.nan} {pb[i] if i < len(pb) else math.nan}")
        lines.append("  (SPEC 1.2: the paper's ISE needs an internal wave ~10x stronger than its stated sigma_w = 5)")
    return "\n".join(lines)


def simulate(scenario: str, param_files: list[str], sets: list[str], step: float, out: Path,
             baseline: bool = True) -> dict:
    sc = load_scenario(scenario)
    params = {**read_defaults(), **parameter_values(param_files, sets)}
    out.mkdir(parents=True, exist_ok=True)
    n_steps = round(sc.stop_time / step)
    runs, metrics = {}, {}
    with DepthLoop(step=step) as loop:
        cases = [("VD-SIFLC", params)] + ([("SIFLC-B", baseline_of(params))] if baseline else [])
        for label, p in cases:
            progress = Progress(f"{label} on {sc.name} ({sc.stop_time:g} s, {n_steps} steps)")
            runs[label] = loop.run(sc, p, progress=progress)
            elapsed = progress.done(f", {sc.stop_time / elapsed if (elapsed := time.perf_counter() - progress.t0) else 0:.0f} x real time")
            metrics[label] = mission_metrics(runs[label], sc)
            calm = loop.run(sc, p, plant={"waves": False})
            metrics[label + " calm"] = mission_metrics(calm, sc)
    progress = Progress("writing results.csv and mission.png")
    save_csv(runs["VD-SIFLC"], out / "results.csv")
    if baseline:
        save_csv(runs["SIFLC-B"], out / "results_siflc_b.csv")
    mission_figure(runs, out / "mission.png", title=f"{sc.name}: {sc.description}")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    progress.done()
    paper = tomllib.loads(Path(PAPER).read_text()) if sc.name == "paper_mission" else None
    m = metrics["VD-SIFLC"]
    b = metrics.get("SIFLC-B", m)
    print(report(m, metrics["VD-SIFLC calm"], b, metrics.get("SIFLC-B calm", m), paper))
    for name in ("results.csv", "mission.png", "metrics.json"):
        print(out / name)
    return metrics
