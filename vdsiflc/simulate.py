"""`vdsiflc simulate`: run a mission with a parameter set, against a SIFLC baseline, and
write results.csv, a figure and the metrics (printed next to the paper's numbers)."""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

from cosim.files import replaced
from cosim.results import save_csv

from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.depth_loop import DepthLoop, parameter_values
from vdsiflc.metrics import mission_metrics
from vdsiflc.paper import paper_tables
from vdsiflc.plots import mission_figure
from vdsiflc.scenario import load_scenario

def baseline_of(params: dict) -> dict:
    """SIFLC-B of the paper (its one definition): the same controller parameters, SIFLC mode
    with K_s = b, the b of this parameter set or, if it sets none, the FMU's, and the fixed order
    alpha_siflc of this parameter set (1, the FMU's default, unless it sets one: the reproduce
    report tests SIFLCs below order 1)."""
    b = params.get("b", CONTROLLER.variable("b").start)
    return {**params, "mode": 1, "K_s": b, "alpha_siflc": params.get("alpha_siflc", 1.0)}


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


def report(metrics: dict, calm: dict, base: dict | None, base_calm: dict | None, paper: dict | None) -> str:
    """The metrics as a table; the paper's numbers beside them for the paper mission, and the
    SIFLC-B baseline's when it was run."""
    t6 = (paper or {}).get("table6", {})
    t7 = (paper or {}).get("table7", {})
    pick = lambda table, key, i: table[key][i] if i < len(table.get(key, [])) else math.nan
    head = f"{'step':>4} {'t_s':>8} {'t_s calm':>8}" + (f" {'paper':>8}" if paper else "") + \
        f" | {'q_ext':>7}" + (f" {'paper':>7}" if paper else "") + f" | {'theta_ext':>9}" + \
        (f" {'paper':>8}" if paper else "") + \
        (f" || {'SIFLC t_s':>9} {'calm':>7} {'q_ext':>7} {'theta':>7}" if base else "")
    note = (" (ours | paper Table 6, whose baseline is SIFLC-A" + ("; ours is SIFLC-B: K_s = b)" if base else ")")
            if paper else "")
    lines = ["", "Per depth step" + note, head]
    for i, (blk, cb) in enumerate(zip(metrics["blocks"], calm["blocks"])):
        line = f"{blk['block']:>4} {_fmt(blk['settling_time'], 2):>8} {_fmt(cb['settling_time'], 2):>8}"
        line += f" {_fmt(pick(t6, 'settling_time_vdsiflc', i), 2):>8}" if paper else ""
        line += f" | {blk['q_extremum']:7.3f}" + (f" {pick(t6, 'q_extremum_vdsiflc', i):7.3f}" if paper else "")
        line += f" | {blk['theta_extremum_deg']:9.2f}" + (f" {pick(t6, 'theta_extremum_deg_vdsiflc', i):8.2f}"
                                                          if paper else "")
        if base:
            bb, bcb = base["blocks"][i], base_calm["blocks"][i]
            line += (f" || {_fmt(bb['settling_time'], 2):>9} {_fmt(bcb['settling_time'], 2):>7} "
                     f"{bb['q_extremum']:7.3f} {bb['theta_extremum_deg']:7.2f}")
        lines.append(line)
    itae_line = f"ITAE: e^{metrics['log_itae']:.4f} ({metrics['itae']:.6g})"
    if paper:
        itae_line += f"; paper VD-SIFLC e^{t6.get('log_itae_vdsiflc', math.nan)}"
    if base:
        itae_line += f"; SIFLC-B e^{base['log_itae']:.4f}"
    lines.append(itae_line)
    if metrics["ise_q"]:
        lines.append("ISE of q per internal-wave window: VD-SIFLC" + (", SIFLC-B" if base else "") +
                     (" | paper Table 7: VD-SIFLC, SIFLC-B" if paper else ""))
        for i, w in enumerate(metrics["ise_q"]):
            line = f"  [{w['window'][0]:6.0f}, {w['window'][1]:6.0f}] s: {w['ise']:.4f}"
            line += f" {base['ise_q'][i]['ise']:.4f}" if base else ""
            line += f" | {pick(t7, 'ise_q_vdsiflc', i)} {pick(t7, 'ise_q_siflc_b', i)}" if paper else ""
            lines.append(line)
        if paper:
            lines.append("  (docs/models.md 1.2: the paper's ISE needs an internal wave ~10x stronger than its stated "
                         "sigma_w = 5)")
    return "\n".join(lines)


@contextlib.contextmanager
def in_background(task):
    """task() in a forked child process while the body runs (where fork exists; else first,
    here); a failure of the child is raised after the body."""
    ctx = multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None
    if ctx is None:
        task()
        yield
        return
    child = ctx.Process(target=task)
    child.start()
    try:
        yield
    finally:
        child.join()
    if child.exitcode != 0:
        raise RuntimeError(f"writing the baseline's results failed in a child process (exit code {child.exitcode})")


def strict_json(value):
    """value with every non-finite float as None (JSON has no Infinity or NaN); the metrics
    say separately whether a step settled."""
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def save_mat(result, path: Path) -> Path:
    """A result for MATLAB (scipy.io.savemat, format 5): one column vector per variable, named
    as in the CSV with '.' as '_' (MATLAB names), and `names`, the CSV names in that order."""
    from scipy.io import savemat

    names = list(result.dtype.names)
    data = {n.replace(".", "_"): result[n].reshape(-1, 1) for n in names}
    data["names"] = np.array(names, dtype=object)
    with replaced(path) as tmp, open(tmp, "wb") as f:
        savemat(f, data, do_compression=False, oned_as="column")
    return path


def simulate(scenario: str, param_files: list[str], sets: list[str], step: float, out: Path,
             baseline: bool = True, fmi_version: int = 2, formats: tuple[str, ...] = ("csv",)) -> dict:
    sc = load_scenario(scenario)
    params = parameter_values(param_files, sets)  # over the FMU's defaults: Pareto solution 1
    n_steps = round(sc.stop_time / step)
    runs, metrics = {}, {}
    with DepthLoop(step=step, fmi_version=fmi_version) as loop:
        cases = [("VD-SIFLC", params)] + ([("SIFLC-B", baseline_of(params))] if baseline else [])
        for label, p in cases:
            progress = Progress(f"{label} on {sc.name} ({sc.stop_time:g} s, {n_steps} steps)")
            runs[label] = loop.run(sc, p, progress=progress)
            elapsed = time.perf_counter() - progress.t0
            progress.done(f", {sc.stop_time / elapsed:.0f} x real time")
            metrics[label] = mission_metrics(runs[label], sc)
            calm = loop.run(sc, p, plant={"waves": False})
            metrics[label + " calm"] = mission_metrics(calm, sc)
    out.mkdir(parents=True, exist_ok=True)  # only now: a run that fails leaves no folder behind
    progress = Progress("writing results and mission.png")
    files = [(label, out / f"{stem}.{fmt}") for label, stem in (("VD-SIFLC", "results"), ("SIFLC-B", "results_siflc_b"))
             if label in runs for fmt in ("csv", "mat") if fmt in formats]
    writer = {"csv": save_csv, "mat": save_mat}
    # the baseline's files in a second process, the rest here: the two cores work at once
    background = [(runs[label], path) for label, path in files if label == "SIFLC-B"]
    with in_background(lambda: [writer[path.suffix[1:]](r, path) for r, path in background]):
        for label, path in files:
            if label != "SIFLC-B":
                writer[path.suffix[1:]](runs[label], path)
        mission_figure(runs, out / "mission.png", title=f"{sc.name}: {sc.description}")
    written = [path for _, path in files]
    record = {"scenario": {"name": sc.name, "stop_time": sc.stop_time, "seed": sc.seed, "times": sc.times,
                           "depths": sc.depths, "windows": sc.windows, "plant": sc.plant, "z_initial": sc.z_initial},
              "parameters": {"given": params, "step": step, "fmi_version": fmi_version,
                             "note": "over the controller FMU's defaults, Pareto solution 1"}}
    with replaced(out / "metrics.json") as tmp:
        tmp.write_text(json.dumps(strict_json({**record, **metrics}), indent=2, allow_nan=False))
    progress.done()
    paper = paper_tables() if sc.name == "paper_mission" else None
    print(report(metrics["VD-SIFLC"], metrics["VD-SIFLC calm"], metrics.get("SIFLC-B"), metrics.get("SIFLC-B calm"),
                 paper))
    for path in [*written, out / "mission.png", out / "metrics.json"]:
        print(path)
    return metrics
