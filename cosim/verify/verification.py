"""A plan run whole: its cases on a runner (cosim.parallel: in this process, a process pool or
Dask), each case's result CSV and violation figures written as it comes back (and its rows
dropped), then verdicts.json, junit.xml, report.md, report.html and the OSP scenarios, into a
folder written whole (cosim.files.written_whole) or not at all."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from cosim.files import replaced, written_whole
from cosim.parallel import make_runner
from cosim.progress import Progress
from cosim.resources import require_disk
from cosim.results import csv_size, save_csv
from cosim.verify import osp
from cosim.verify.figures import draw, has_figure
from cosim.verify.outputs import file_stem, junit_xml, result_file, verdicts_json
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
    if junit is not None and not junit.resolve().parent.is_dir():
        raise ValueError(f"--junit {junit}: {junit.parent} is not a folder")
    if dask and Path(todo[0].settings.system).is_absolute():
        raise ValueError(f"--dask: the system {plan.system_path} must be inside the plan's folder "
                         f"{plan.path.parent} (the files travel to the workers by their place there)")
    if dask and plan.system_path.suffix.lower() != ".ssp":
        raise ValueError("--dask: the system must be an .ssp archive (one file that travels to the workers)")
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
    if junit is not None:
        with replaced(junit) as tmp:
            tmp.write_bytes((out / "junit.xml").read_bytes())
    return summary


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
            progress(count[0] / total)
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
