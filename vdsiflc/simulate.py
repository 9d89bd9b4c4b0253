"""`vdsiflc simulate`: run a mission with a parameter set, against a SIFLC baseline, and
write results.csv, a figure and the metrics (printed next to the paper's numbers)."""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import signal
import time
from pathlib import Path

import numpy as np

from cosim.files import check_replaceable, replaced, written_whole
from cosim.master import step_count
from cosim.numbers import format_number
from cosim.progress import Progress
from cosim.resources import ResourceError, require_disk, require_memory
from cosim.results import csv_size, save_csv

from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.depth_loop import DepthLoop, parameter_values, scenario_start_values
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
    here); a failure of the child is raised after the body. The child ignores SIGINT: an
    interrupt reaches the parent, which stops the child and lets the body's cleanup run."""
    ctx = multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None
    if ctx is None:
        task()
        yield
        return

    def child_task():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        task()

    child = ctx.Process(target=child_task)
    child.start()
    try:
        yield
    except BaseException:
        child.terminate()
        raise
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


WRITER = "vdsiflc simulate"


def _check_room(loop: DepthLoop, stop_time: float, n_steps: int, runs: int, formats: tuple[str, ...],
                out: Path) -> None:
    """Refuse, before anything runs, a run whose results do not fit in memory (the results kept
    for the files, and one run more in flight) or on the disk (`--step` and the scenario's
    stop_time decide how many rows there are)."""
    where = f"--step {format_number(loop.step)} over the scenario's {format_number(stop_time)} s"
    rows, cols = n_steps + 1, len(loop.sim.record) + 1
    try:
        require_memory((runs + 1) * loop.sim.memory_needed(n_steps),
                       f"{where}: keeping {runs} run{'s' if runs > 1 else ''} of {n_steps} steps")
        per_run = csv_size(rows, cols) + (8 * rows * cols if "mat" in formats else 0)
        require_disk(out.parent, runs * per_run, f"{where}: writing the results, {rows} rows a run,")
    except ResourceError as exc:
        raise ResourceError(f"{exc}: use a larger --step or a shorter scenario") from None


def simulate(scenario: str, param_files: list[str], sets: list[str], step: float, out: Path,
             baseline: bool = True, fmi_version: int = 2, formats: tuple[str, ...] = ("csv",)) -> dict:
    check_replaceable(out, WRITER)  # before anything runs: a folder that is not ours is refused now
    sc = load_scenario(scenario)
    params = parameter_values(param_files, sets)  # over the FMU's defaults: Pareto solution 1
    cases = [("VD-SIFLC", params)] + ([("SIFLC-B", baseline_of(params))] if baseline else [])
    start_values = {label: scenario_start_values(sc, p) for label, p in cases}  # the FMUs' rules, checked here
    try:
        n_steps = step_count(0.0, sc.stop_time, step)
    except ValueError as exc:
        raise ValueError(f"--step {format_number(step)}: {exc} (scenario {sc.name}'s stop_time)") from None
    runs, metrics = {}, {}
    with DepthLoop(step=step, fmi_version=fmi_version) as loop:
        _check_room(loop, sc.stop_time, n_steps, len(cases), formats, out)
        for label, p in cases:
            progress = Progress(f"{label} on {sc.name} ({sc.stop_time:g} s, {n_steps} steps)")
            runs[label] = loop.run(sc, p, progress=progress)
            elapsed = time.perf_counter() - progress.t0
            progress.done(f", {sc.stop_time / elapsed:.0f} x real time")
            metrics[label] = mission_metrics(runs[label])
            progress = Progress(f"{label} on {sc.name} without waves (the calm settling times)")
            calm = loop.run(sc, p, plant={"waves": False}, progress=progress)
            progress.done()
            metrics[label + " calm"] = mission_metrics(calm)
    progress = Progress("writing results and mission.png")
    with written_whole(out, WRITER) as stage:  # the whole folder or none; an earlier run replaced only now
        written = _write_results(stage, runs, formats, sc)
        record = {"scenario": {"name": sc.name, "stop_time": sc.stop_time, "seed": sc.seed, "times": sc.times,
                               "depths": sc.depths, "windows": sc.windows, "plant": sc.plant,
                               "z_initial": sc.z_initial},
                  "parameters": {"given": params, "step": step, "fmi_version": fmi_version,
                                 "note": "over the controller FMU's defaults, Pareto solution 1"},
                  "start_values": {label: start_values[label] for label, _ in cases},
                  "note": "the metrics come from the recorded signals (mission.z_ref, mission.strong, plant.z)"}
        (stage / "metrics.json").write_text(json.dumps(strict_json({**record, **metrics}), indent=2, allow_nan=False))
    progress.done()
    paper = paper_tables() if sc.name == "paper_mission" else None
    print(report(metrics["VD-SIFLC"], metrics["VD-SIFLC calm"], metrics.get("SIFLC-B"), metrics.get("SIFLC-B calm"),
                 paper))
    for name in [*written, "mission.png", "metrics.json"]:
        print(out / name)
    return metrics


def _write_results(stage: Path, runs: dict, formats: tuple[str, ...], sc) -> list[str]:
    """results.csv (and results_siflc_b.csv, .mat as asked) and mission.png in stage; the
    baseline's files in a second process, the rest here: the two cores work at once."""
    files = [(label, f"{stem}.{fmt}") for label, stem in (("VD-SIFLC", "results"), ("SIFLC-B", "results_siflc_b"))
             if label in runs for fmt in ("csv", "mat") if fmt in formats]
    writer = {"csv": save_csv, "mat": save_mat}
    background = [(runs[label], stage / name) for label, name in files if label == "SIFLC-B"]
    with in_background(lambda: [writer[path.suffix[1:]](r, path) for r, path in background]):
        for label, name in files:
            if label != "SIFLC-B":
                writer[name.rsplit(".", 1)[1]](runs[label], stage / name)
        mission_figure(runs, stage / "mission.png", title=f"{sc.name}: {sc.description}")
    return [name for _, name in files]
