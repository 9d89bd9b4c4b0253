"""A plan run whole: its cases on a runner (cosim.parallel: in this process, a process pool or
Dask), each case's result CSV and violation figures written as it comes back (and its rows
dropped), then verdicts.json, junit.xml, report.md, report.html and the OSP scenarios, into a
folder written whole (cosim.base.result_folders.written_whole) or not at all."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from cosim.base.budget import ResourceError, require_disk, require_memory
from cosim.base.output_file import FileRefused, OutputFile
from cosim.base.progress import Progress
from cosim.base.refusal import Refusal
from cosim.base.result_folders import written_whole
from cosim.parallel import chunks, cores, make_runner
from cosim.results import csv_size, save_csv
from cosim.verify import osp
from cosim.verify.figures import draw, has_figure
from cosim.verify.outputs import file_stem, junit_xml, result_file, verdicts_json, written_junit
from cosim.verify.report import build
from cosim.verify.runner import Job, Outcome, Settings, release, run_cases
from cosim.verify.testplan import TestPlan
from cosim.verify.verdicts import VIOLATED, Run

WRITER = "cosim verify"
RESULTS = ("failing", "all", "none")  # which cases' runs are kept as CSV (a mission is ~25 MB of text)


@dataclass
class Summary:
    out: Path
    verdicts: dict  # what verdicts.json holds
    wall: float

    @property
    def passed(self) -> bool:
        return self.verdicts["summary"]["passed"]


def jobs(plan: TestPlan) -> list[Job]:
    folder = plan.path.parent
    system = plan.system_path.relative_to(folder) if plan.system_path.is_relative_to(folder) else plan.system_path
    settings = Settings(system.as_posix() if not system.is_absolute() else str(system), plan.start_time,
                        plan.stop_time, plan.step, plan.method, tuple(plan.recorded()))
    return [Job(i, case, settings, tuple(q for q in plan.requirements if plan.applies(q, case)))
            for i, case in enumerate(plan.cases)]


def verify(plan: TestPlan, out: Path, workers: int | None = None, dask: str | None = None,
           junit: Path | None = None, command: str = "cosim verify", stream=None, results: str = "failing") -> Summary:
    """Run the plan's cases and write the folder `out`; results: which cases' runs to keep (RESULTS)."""
    todo = jobs(plan)
    junit_file = None if junit is None else junit_output(junit, plan, out)
    if dask and Path(todo[0].settings.system).is_absolute():
        raise Refusal(f"--dask: the system {plan.system_path} must be inside the plan's folder "
                         f"{plan.path.parent} (the files travel to the workers by their place there)")
    if dask and plan.system_path.suffix.lower() != ".ssp":
        raise Refusal("--dask: the system must be an .ssp archive (one file that travels to the workers)")
    _check_memory(plan, len(todo), workers, dask)
    columns = 1 + len(plan.recorded()) + max(len(c.faults) for c in plan.cases)
    rows = round((plan.stop_time - plan.start_time) / plan.step) + 1
    kept = {"all": len(todo), "failing": 1, "none": 0}[results]  # a failing case needs room for one at least
    require_disk(out.resolve().parent, kept * csv_size(rows, columns), f"the results of {kept} case(s)")
    started = time.perf_counter()
    tmp_root = tempfile.mkdtemp(prefix="cosim-verify-")
    try:
        with written_whole(out, WRITER) as stage:
            runner = make_runner(plan.path.parent, [todo[0].settings.system], workers, dask, tmp_root)
            progress = Progress(f"{plan.path.name}: {len(todo)} cases on {runner.workers} worker(s)", stream)
            figures: dict = {}
            try:
                outcomes = runner.map(run_cases, todo, _writer(plan, stage, figures, progress, len(todo), results))
            except BaseException:
                runner.terminate()
                raise
            finally:
                release()  # the cases that ran in this process (one worker) hold their FMUs here
            runner.close()
            progress.done()
            wall = time.perf_counter() - started
            summary = _write(plan, stage, outcomes, figures, wall, command, out)
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    if junit_file is not None:
        with junit_file.write() as tmp:
            tmp.write_bytes((out / "junit.xml").read_bytes())
    return summary


def _check_memory(plan: TestPlan, n_cases: int, workers: int | None, dask: str | None) -> None:
    """Refuse, before anything runs, a plan whose runs do not fit in memory: a worker keeps the
    results of its chunk of cases until the chunk returns, and this process receives them."""
    if workers == 1 and not dask:
        held, where = 1, "one case at a time"
    else:
        n = min(workers or cores(), cores())  # as make_runner will cap them (and say so)
        held = min(n_cases, 2 * n * len(chunks(list(range(n_cases)), 4 * n)[0][1]))
        where = f"{held} case results at once ({n} workers' chunks, and here)"
    try:
        require_memory(held * plan.case_bytes, f"{plan.path.name}: {where}")
    except ResourceError as exc:
        fewer = " or --workers 1" if held > 1 else ""
        raise ResourceError(f"{exc}: use a shorter stop_time, a larger step or fewer recorded signals{fewer}") from None


def junit_output(junit: Path, plan: TestPlan, out: Path) -> OutputFile:
    """--junit under the file rule (cosim.base.output_file), checked before anything runs: never an
    input of the plan, never a file that is not a JUnit file of ours, never inside --out."""
    output = OutputFile(junit, "--junit", "a JUnit file", written_junit, plan.inputs, WRITER)
    if output.check().is_relative_to(Path(out).resolve()):
        raise FileRefused(f"--junit {junit}: this is inside --out {out}, which is written whole (it has its "
                          "own junit.xml); give a path outside it (nothing was written)")
    return output


def _writer(plan: TestPlan, stage: Path, figures: dict, progress, total: int, results: str):
    """runner.map's done(): each case's CSV (as `results` asks) and figures as it comes back;
    its rows dropped."""
    count = [0]

    def done(chunk: list[Outcome]) -> None:
        for o in chunk:
            case = plan.cases[o.index]
            as_expected = all(v.verdict == case.expect.get(rid, "satisfied") for rid, v in o.verdicts)
            if results == "all" or (results == "failing" and not as_expected):
                o.kept = result_file(case)
                (stage / o.kept).parent.mkdir(exist_ok=True)
                save_csv(o.result, stage / o.kept)
            run = Run(o.result, plan.start_time, plan.stop_time, o.error)
            by_id = {q.id: q for q in plan.requirements}
            for rid, verdict in o.verdicts:
                if verdict.verdict == VIOLATED and has_figure(by_id[rid], case):
                    figure = stage / "figures" / f"{file_stem(case)}-{rid}.png"
                    figures[(o.index, rid)] = draw(figure, by_id[rid], verdict, run, case, plan.sources)
            o.result = None
            count[0] += 1
        progress(count[0] / total)  # once a chunk: its cases came back together, and the estimate says so
    return done


def _write(plan: TestPlan, stage: Path, outcomes: list[Outcome], figures: dict, wall: float, command: str,
           out: Path) -> Summary:
    data = verdicts_json(plan, outcomes)
    (stage / "verdicts.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    (stage / "junit.xml").write_bytes(junit_xml(plan, outcomes))
    names = {o.index: o.case for o in outcomes}
    ids = [q.id for q in plan.requirements]
    ordered = {(names[i], rid): path for (i, rid), path in sorted(figures.items(),
                                                                  key=lambda kv: (kv[0][0], ids.index(kv[0][1])))}
    scenarios = osp.write_scenarios(plan, stage)
    build(plan, outcomes, ordered, wall, command, scenarios).write(stage)
    return Summary(out, data, wall)
