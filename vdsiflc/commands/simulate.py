"""`vdsiflc simulate`: run a mission with a parameter set, against a SIFLC baseline, and
write results.csv, a figure and the metrics (printed next to the paper's numbers)."""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import signal
import time
from pathlib import Path

from cosim.base.budget import ResourceError, require_disk, require_memory
from cosim.base.number_text import format_number
from cosim.base.processes import die_with_parent
from cosim.base.progress import Progress
from cosim.base.refusal import Refusal
from cosim.base.result_folders import check_replaceable, written_whole
from cosim.results import csv_size, save_csv
from cosim.simulation import step_count
from vdsiflc.declarations.controller import baseline_of  # SIFLC-B, without vdsiflc.baselines' scipy import
from vdsiflc.depth_loop import DepthLoop, parameter_values, scenario_start_values
from vdsiflc.documents.simulate_summary import summary
from vdsiflc.formats import save_mat, strict_json
from vdsiflc.metrics import mission_metrics
from vdsiflc.paper import paper_tables
from vdsiflc.plots import mission_figure
from vdsiflc.product_fmus import build_all
from vdsiflc.scenario import load_scenario

WRITER = "vdsiflc simulate"


@contextlib.contextmanager
def in_background(task):
    """task() in a forked child process while the body runs (where fork exists; else first,
    here); a failure of the child is raised after the body. The child ignores SIGINT: an
    interrupt reaches the parent, which stops the child and lets the body's cleanup run; it
    ends with its parent, however the parent ends."""
    ctx = multiprocessing.get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else None
    if ctx is None:
        task()
        yield
        return

    parent = os.getpid()

    def child_task():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        die_with_parent(parent)  # a parent killed by SIGKILL takes its child along (cosim.base.processes)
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
        raise Refusal(f"writing the baseline's results failed in a child process (exit code {child.exitcode})")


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
        raise Refusal(f"--step {format_number(step)}: {exc} (scenario {sc.name}'s stop_time)") from None
    runs, metrics = {}, {}
    build_all(fmi_version=fmi_version)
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
    print(summary(metrics["VD-SIFLC"], metrics["VD-SIFLC calm"], metrics.get("SIFLC-B"), metrics.get("SIFLC-B calm"),
                  paper))
    for name in [*written, "mission.png", "metrics.json"]:
        print(out / name)
    return metrics


def _write_results(stage: Path, runs: dict, formats: tuple[str, ...], sc) -> list[str]:
    """results.csv (and results_siflc_b.csv, .mat as asked) and mission.png in stage: each run's
    files in a child process of its own (in_background) while the figure is drawn here. A
    mission's CSV is about twice the figure's work (the shortest repr of 1.6 M values), so the two
    cores share the three tasks instead of this process doing one CSV and then the figure."""
    files = [(label, f"{stem}.{fmt}") for label, stem in (("VD-SIFLC", "results"), ("SIFLC-B", "results_siflc_b"))
             if label in runs for fmt in ("csv", "mat") if fmt in formats]
    writer = {"csv": save_csv, "mat": save_mat}

    def write(label: str):
        return lambda: [writer[name.rsplit(".", 1)[1]](runs[label], stage / name) for of, name in files if of == label]

    with contextlib.ExitStack() as children:
        for label in dict.fromkeys(label for label, _ in files):
            children.enter_context(in_background(write(label)))
        mission_figure(runs, stage / "mission.png", title=f"{sc.name}: {sc.description}")
    return [name for _, name in files]
