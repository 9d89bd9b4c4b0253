"""A plan run whole: its cases on a runner (cosim.parallel: in this process, a process pool or
Dask), each judged where it ran and its result CSV and violation figures written as they come
back, then verdicts.json, junit.xml, report.md, report.html and the OSP scenarios, into a
folder written whole (cosim.base.result_folders.written_whole) or not at all.

What is held at once does not grow with the plan: a worker holds one case's run, a chunk of
cases carries back at most CHUNK_BYTES of files, and this process keeps each case's verdicts
only. Before anything runs the plan is sized (memory, disk) and timed (cosim.verify.estimate)."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from cosim.base.budget import ResourceError, require_disk, require_memory
from cosim.base.output_file import FileRefused, OutputFile
from cosim.base.progress import Progress
from cosim.base.refusal import Refusal
from cosim.base.result_folders import written_whole
from cosim.parallel import cores, make_runner
from cosim.results import csv_size
from cosim.verify import campaign, estimate, osp
from cosim.verify.case_files import RESULTS, figure_file
from cosim.verify.outputs import junit_xml, verdicts_json, written_junit
from cosim.verify.report import build
from cosim.verify.runner import Job, Outcome, Settings, release, run_cases
from cosim.verify.testplan import TestPlan

WRITER = "cosim verify"
__all__ = ["RESULTS", "verify", "Summary"]
CHUNK_BYTES = 64 << 20  # the most a chunk's files (CSVs, figures) may take on their way back
MOST_CASES = 64  # a chunk's cases at most: progress and an estimate at least this often
FIGURE_BYTES = 200_000  # about what a figure's PNG takes


@dataclass
class Summary:
    out: Path
    verdicts: dict  # what verdicts.json holds
    wall: float

    @property
    def passed(self) -> bool:
        return self.verdicts["summary"]["passed"]


def jobs(plan: TestPlan, results: str = "failing") -> list[Job]:
    folder = plan.path.parent
    system = plan.system_path.relative_to(folder) if plan.system_path.is_relative_to(folder) else plan.system_path
    settings = Settings(system.as_posix() if not system.is_absolute() else str(system), plan.start_time,
                        plan.stop_time, plan.step, plan.method, tuple(plan.recorded()))
    sources = tuple(sorted(plan.sources.items()))
    return [Job(i, case, settings, tuple(q for q in plan.requirements if plan.applies(q, case)), results, sources)
            for i, case in enumerate(plan.cases)]


def _case_file_bytes(plan: TestPlan, results: str) -> int:
    """The most one case's files take: its CSV if any is kept, and a figure per requirement."""
    columns = 1 + len(plan.recorded()) + max(len(c.faults) for c in plan.cases)
    rows = round((plan.stop_time - plan.start_time) / plan.step) + 1
    return (csv_size(rows, columns) if results != "none" else 0) + FIGURE_BYTES * len(plan.requirements)


def chunk_cases(plan: TestPlan, results: str) -> int:
    """A chunk's cases at most: its files within CHUNK_BYTES, and MOST_CASES."""
    return max(1, min(MOST_CASES, CHUNK_BYTES // _case_file_bytes(plan, results)))


def verify(plan: TestPlan, out: Path, workers: int | None = None, dask: str | None = None,
           junit: Path | None = None, command: str = "cosim verify", stream=None, results: str = "failing",
           max_time: float = estimate.MAX_TIME) -> Summary:
    """Run the plan's cases and write the folder `out`; results: which cases' runs to keep (RESULTS);
    refused before anything runs if its estimate exceeds max_time seconds."""
    todo = jobs(plan, results)
    junit_file = None if junit is None else junit_output(junit, plan, out)
    if dask and Path(todo[0].settings.system).is_absolute():
        raise Refusal(f"--dask: the system {plan.system_path} must be inside the plan's folder "
                         f"{plan.path.parent} (the files travel to the workers by their place there)")
    if dask and plan.system_path.suffix.lower() != ".ssp":
        raise Refusal("--dask: the system must be an .ssp archive (one file that travels to the workers)")
    most = chunk_cases(plan, results)
    _check_memory(plan, workers, dask, most * _case_file_bytes(plan, results))
    kept = {"all": len(todo), "failing": 1, "none": 0}[results]  # a failing case needs room for one at least
    require_disk(out.resolve().parent, kept * _case_file_bytes(plan, results), f"the results of {kept} case(s)")
    started = time.perf_counter()
    tmp_root = tempfile.mkdtemp(prefix="cosim-verify-")
    try:
        with written_whole(out, WRITER) as stage:  # --out is checked first: no case runs for a folder refused
            first, setup, per_case = estimate.first_case(str(plan.path.parent), todo[0])
            runner = make_runner(plan.path.parent, [todo[0].settings.system], workers, dask, tmp_root)
            try:
                cost = estimate.Estimate(setup, per_case, len(todo), runner.workers)
                estimate.check(cost, max_time, plan.path.name)
                progress = Progress(f"{plan.path.name}: {len(todo)} cases on {runner.workers} worker(s)", stream,
                                    first=f", {cost.text()}")
                arrived: list[Outcome] = []
                write = _writer(stage, progress, len(todo), campaign.Tracker(plan), arrived)
                outcomes, ran = _run(runner, todo, first, write, arrived, most, stage)
            except BaseException:
                runner.terminate()
                raise
            finally:
                release()  # the cases that ran in this process (one worker) hold their FMUs here
            runner.close()
            progress.done()
            wall = time.perf_counter() - started
            summary = _write(replace(plan, cases=plan.cases[:ran]), stage, outcomes, wall, command, out,
                             len(plan.cases))
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    if junit_file is not None:
        with junit_file.write() as tmp:
            tmp.write_bytes((out / "junit.xml").read_bytes())
    return summary


def _check_memory(plan: TestPlan, workers: int | None, dask: str | None, chunk_files: int) -> None:
    """Refuse, before anything runs, a plan whose runs do not fit in memory: each worker holds one
    case's run and the files of its chunk, and this process a chunk's files of each worker as
    they arrive. The number of cases does not count: only verdicts are kept of them."""
    n = 1 if workers == 1 and not dask else min(workers or cores(), cores())  # as make_runner caps them
    where = "one case at a time" if n == 1 else f"{n} workers' cases and their chunks' files"
    try:
        require_memory(n * (plan.case_bytes + 2 * chunk_files), f"{plan.path.name}: {where}")
    except ResourceError as exc:
        fewer = " or --workers 1" if n > 1 else ""
        raise ResourceError(f"{exc}: use a shorter stop_time, a larger step, fewer recorded signals or "
                            f"--results none{fewer}") from None


def junit_output(junit: Path, plan: TestPlan, out: Path) -> OutputFile:
    """--junit under the file rule (cosim.base.output_file), checked before anything runs: never an
    input of the plan, never a file that is not a JUnit file of ours, never inside --out."""
    output = OutputFile(junit, "--junit", "a JUnit file", written_junit, plan.inputs, WRITER)
    if output.check().is_relative_to(Path(out).resolve()):
        raise FileRefused(f"--junit {junit}: this is inside --out {out}, which is written whole (it has its "
                          "own junit.xml); give a path outside it (nothing was written)")
    return output


def _writer(stage: Path, progress, total: int, tracker: campaign.Tracker, arrived: list[Outcome]):
    """runner.map's done(): each case's files (its CSV, its figures) written as they come back,
    then dropped; the outcomes kept (verdicts only) in `arrived`. A sequential campaign that has
    decided ends the map (campaign.Stop)."""

    def done(chunk: list[Outcome]) -> None:
        for o in chunk:
            for name, content in o.files.items():
                (stage / name).parent.mkdir(exist_ok=True)
                (stage / name).write_bytes(content)
            o.files = {}
            arrived.append(o)
            tracker.add(o)
        progress(len(arrived) / total)  # once a chunk: its cases came back together, and the estimate says so
        stop = tracker.stop()
        if stop is not None and len(arrived) < total:
            raise campaign.Stop(stop)
    return done


def _run(runner, todo: list[Job], first: Outcome, write, arrived: list[Outcome], most: int,
         stage: Path) -> tuple[list[Outcome], int]:
    """Every case, or those a sequential campaign needed: (their outcomes in case order, how many
    cases that is). The files of cases past a sequential stop are removed: they were not needed."""
    try:
        write([first])
        if len(todo) > 1:
            runner.map(run_cases, todo[1:], write, most)
        ran = len(todo)
    except campaign.Stop as stop:
        runner.terminate()
        ran = stop.cases
        for o in arrived:
            if o.index >= ran:
                case = todo[o.index].case
                for name in [*([o.kept] if o.kept else []), *(figure_file(case, rid) for rid in o.figures)]:
                    (stage / name).unlink(missing_ok=True)
    return sorted((o for o in arrived if o.index < ran), key=lambda o: o.index), ran


def _write(plan: TestPlan, stage: Path, outcomes: list[Outcome], wall: float, command: str, out: Path,
           planned: int) -> Summary:
    """The folder's documents over the cases that ran (all, or a sequential campaign's first);
    planned: the cases the plan has."""
    data = verdicts_json(plan, outcomes, planned)
    (stage / "verdicts.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    (stage / "junit.xml").write_bytes(junit_xml(plan, outcomes, data["statistics"]))
    figures = {(o.case, q.id): stage / figure_file(plan.cases[o.index], q.id)
               for o in sorted(outcomes, key=lambda o: o.index) for q in plan.requirements if q.id in o.figures}
    scenarios = osp.write_scenarios(plan, stage)
    build(plan, outcomes, figures, wall, command, scenarios, data, stage).write(stage)
    return Summary(out, data, wall)
