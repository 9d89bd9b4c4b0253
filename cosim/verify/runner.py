"""Running a plan's cases, on any cosim.parallel runner, and judging each where it ran: what
comes back is its verdicts and the files the plan keeps of it (cosim.verify.case_files), never
its rows, so a worker holds one case's run at a time and the plan's size costs no memory.

A worker keeps one Simulation of the system (instantiated once, reset per case) and builds a
new one after a case that stopped on an error (an FMU in its error state is not trusted with
the next case). Every case starts from the FMUs' reset, its start values and its own faults'
draws, so the verdicts do not depend on which worker ran it or how many there were."""

from __future__ import annotations

import multiprocessing.util
import time
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import CosimError
from cosim.simulation import Simulation
from cosim.ssp import read_system
from cosim.verify.case_files import case_files, figure_file, result_file
from cosim.verify.cases import Case
from cosim.verify.requirements import Requirement
from cosim.verify.verdicts import Run, RunError, Verdict


@dataclass(frozen=True)
class Settings:
    """What a worker needs besides the case: the system (a path inside the runner's folder) and
    the run's times, method and record."""

    system: str
    start_time: float
    stop_time: float
    step: float
    method: str
    record: tuple[str, ...]


@dataclass(frozen=True)
class Job:
    index: int
    case: Case
    settings: Settings
    requirements: tuple[Requirement, ...]  # those that apply to the case
    keep: str = "failing"  # which runs are kept as CSV (cosim.verify.case_files.RESULTS)
    sources: tuple[tuple[str, str], ...] = ()  # each connected input -> the output that feeds it (figures)


@dataclass
class Outcome:
    index: int
    case: str
    error: RunError | None
    verdicts: list[tuple[str, Verdict]]  # (requirement id, verdict), in the plan's order
    seconds: float
    files: dict[str, bytes]  # path in the output folder -> content; emptied once written
    kept: str | None = None  # where its CSV went in the output folder, if it was kept
    figures: tuple[str, ...] = ()  # the requirements whose violation has a figure


_WORKER: dict = {}  # in each worker process: the key and the Simulation of the last settings


def simulation(folder: str, settings: Settings) -> Simulation:
    """This process's Simulation for these settings: built once, reset by every run."""
    key = (folder, settings)
    if _WORKER.get("key") != key:
        release()
        system = read_system(Path(folder) / settings.system)
        _WORKER.update(key=key, system=system,
                       simulation=Simulation(system, settings.step, method=settings.method,
                                             record=list(settings.record)))
        # pool workers end through os._exit, which skips atexit: multiprocessing's finalizers
        # still run, so the instances are freed (the unpacked files go with the pool's tmp_root)
        multiprocessing.util.Finalize(_WORKER["simulation"], _WORKER["simulation"].close, exitpriority=10)
    return _WORKER["simulation"]


def release() -> None:
    """Free this process's Simulation and its unpacked system (after a failed case, and when
    verify ran the cases in this process)."""
    simulation = _WORKER.pop("simulation", None)
    system = _WORKER.pop("system", None)
    _WORKER.pop("key", None)
    if simulation is not None:
        simulation.close()
    if system is not None and getattr(system, "resources", None) is not None:
        system.resources.cleanup()


def run_error(exc: CosimError) -> RunError:
    return RunError(exc.kind.value, exc.component, exc.variable, exc.time, str(exc).splitlines()[0])


def judged(folder: str, job: Job) -> tuple[Run, list[tuple[str, Verdict]]]:
    """The job's case run (from the reset) and each of its requirements judged on the run: how
    `cosim verify` and `cosim falsify` judge a case, so that one gives the other's margins."""
    s = job.settings
    sim = simulation(folder, s)
    try:
        result = sim.run(s.stop_time, start_time=s.start_time, start_values=job.case.start,
                         faults=job.case.faults)
        error = None
    except CosimError as exc:
        result, error = exc.partial, run_error(exc)
        release()
    run = Run(result, s.start_time, s.stop_time, error)
    return run, [(q.id, q.evaluate(run)) for q in job.requirements]


def run_case(folder: str, job: Job) -> Outcome:
    started = time.perf_counter()
    run, verdicts = judged(folder, job)
    error = run.error
    files = case_files(job.case, job.requirements, run, verdicts, job.keep, dict(job.sources))
    kept = result_file(job.case) if result_file(job.case) in files else None
    drawn = tuple(rid for rid, _ in verdicts if figure_file(job.case, rid) in files)
    return Outcome(job.index, job.case.name, error, verdicts, time.perf_counter() - started, files, kept, drawn)


def run_cases(folder: str, jobs: list[Job]) -> list[Outcome]:
    """The task of cosim.parallel: a chunk of jobs, in order."""
    return [run_case(folder, job) for job in jobs]
