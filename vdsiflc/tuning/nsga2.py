"""The NSGA-II run (pymoo's ask/tell): one generation at a time, evaluated by a backend,
checkpointed after each generation (in a long run, as often as a checkpoint costs at most 5 %
of it: Checkpoints) so that a killed run resumes losing at most the generations since, and
ends with the same result as an uninterrupted one (the algorithm's random generator is part of
the checkpoint, which is data: vdsiflc.tuning.checkpoint; evaluations are deterministic)."""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.indicators.hv import HV
from pymoo.problems.static import StaticProblem

from vdsiflc.objectives import METRIC_KEYS, OBJECTIVES
from vdsiflc.tuning import checkpoint
from vdsiflc.tuning.config import TuningConfig

log = logging.getLogger("vdsiflc.tuning")
CHECKPOINT = checkpoint.FILE


class TuningProblem(Problem):
    """The decision space and objective/constraint counts; values come from the backend."""

    def __init__(self, config: TuningConfig):
        xl, xu = config.bounds
        super().__init__(n_var=len(xl), n_obj=len(OBJECTIVES), n_ieq_constr=len(config.constraints),
                         xl=np.array(xl), xu=np.array(xu))

    def _evaluate(self, x, out, *args, **kwargs):
        raise RuntimeError("candidates are evaluated by a tuning backend, not by the problem")


@dataclass
class RunState:
    """Everything a resumed run needs."""

    config: TuningConfig
    pop_size: int
    generations: int
    seed: int
    algorithm: NSGA2
    history: list[dict] = field(default_factory=list)   # one row per finished generation
    failures: list[dict] = field(default_factory=list)  # penalised candidates and why
    evaluated: list[dict] = field(default_factory=list)  # every candidate: values and metrics
    evaluated_text: checkpoint.RowsText = field(default_factory=checkpoint.RowsText, repr=False, compare=False)
    elapsed: float = 0.0


def new_run(config: TuningConfig, pop_size: int, generations: int, seed: int) -> RunState:
    algorithm = NSGA2(pop_size=pop_size, eliminate_duplicates=True)
    algorithm.setup(TuningProblem(config), termination=("n_gen", generations), seed=seed, verbose=False)
    return RunState(config, pop_size, generations, seed, algorithm)


def checkpoint_pieces(state: RunState) -> list:
    """The run's state as data (vdsiflc.tuning.checkpoint), after a whole generation: the text
    to write, made from the state as it is now."""
    return checkpoint.prepare({"config": state.config.to_data(), "pop_size": state.pop_size,
                               "generations": state.generations, "seed": state.seed, "history": state.history,
                               "failures": state.failures, "elapsed": state.elapsed,
                               "algorithm": checkpoint.algorithm_data(state.algorithm)},
                              texts={"evaluated": state.evaluated_text.pieces(state.evaluated)})


class Checkpoints:
    """The run's checkpoint saved after a generation, unless the last save is too recent for what
    a save costs. A save writes the whole state, every evaluation included: 5 ms at the paper's
    10,000 candidates, 0.2 s at the 125,000 of a million robust runs (0.6 s before its text was
    written in pieces). A save that costs little is made at once, before the run goes on (and
    before the generation's progress line: a run killed after it resumes from it). Once a save
    costs CHEAP seconds or more, the next ones are made on a thread while the next generation
    runs (here only the state is made into text pieces, 20-30 ms); after a save that took s
    seconds, the next waits until SPACING * s seconds have passed, and none starts while one is
    being written (so saving takes at most 1 / (1 + SPACING) of the run, and mostly beside it).
    The last generation is saved before the run returns; finish() waits for a save under way
    (the interrupted run's message counts it). A run killed between saves resumes from the last
    one and, evaluations being deterministic, ends with the same front to the bit."""

    SPACING = 50.0
    CHEAP = 0.05

    def __init__(self, out: Path):
        self.out, self.saved, self.not_before, self.cost = out, 0, 0.0, 0.0
        self._writer: threading.Thread | None = None
        self._failure: tuple[int, BaseException] | None = None

    def __call__(self, state: RunState) -> None:
        last = not state.algorithm.has_next()
        if self._writer and not self._writer.is_alive():
            self.finish()  # the save before has ended: raise its failure here, in the run
        if not last and (self._writer or time.perf_counter() < self.not_before):
            return
        started = time.perf_counter()
        pieces, generations = checkpoint_pieces(state), len(state.history)
        if last or self.cost < self.CHEAP:  # cheap, or the first (cost unknown): now, as the run waits
            self.finish()
            self._write(pieces, generations, started)
        else:
            self._writer = threading.Thread(target=self._write_beside, args=(pieces, generations, started),
                                            name="vdsiflc checkpoint", daemon=True)
            self._writer.start()

    def _write(self, pieces: list, generations: int, started: float) -> None:
        checkpoint.write(pieces, self.out)
        self.saved = generations
        self.cost = time.perf_counter() - started
        self.not_before = 0.0 if self.cost < self.CHEAP else time.perf_counter() + self.SPACING * self.cost

    def _write_beside(self, pieces: list, generations: int, started: float) -> None:
        try:
            self._write(pieces, generations, started)
        except BaseException as exc:  # the run raises it (finish), not this thread
            self._failure = (generations, exc)

    def finish(self, raise_failure: bool = True) -> None:
        """Wait for the save under way; raise the error a save on the thread met, unless the run
        is already ending on another (raise_failure False: it is logged instead)."""
        if self._writer:
            self._writer.join()
            self._writer = None
        failure, self._failure = self._failure, None
        if failure and raise_failure:
            raise failure[1]
        if failure:
            log.error("the checkpoint after generation %d was not saved: %s", *failure)


def load_checkpoint(out: Path) -> RunState:
    """The RunState of out's checkpoint: NSGA-II set up anew from the configuration, then given
    the saved state; CheckpointError (a ValueError) if any part of it is not what save wrote."""
    c = checkpoint.load(out)
    where = f"{out / checkpoint.FILE}"
    expected = {"libraries", "config", "pop_size", "generations", "seed", "history", "failures", "evaluated",
                "elapsed", "algorithm"}
    if set(c) != expected:
        raise checkpoint.CheckpointError(f"{where}: not a tuning run's state (keys {sorted(c)})")
    config = TuningConfig.from_data(c["config"], where)
    counts = [c[k] for k in ("pop_size", "generations", "seed")]
    if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in counts) or counts[0] < 4:
        raise checkpoint.CheckpointError(f"{where}: pop_size, generations and seed are not counts")
    state = new_run(config, *counts)
    checkpoint.restore_algorithm(state.algorithm, c["algorithm"], len(config.names), len(OBJECTIVES),
                                 len(config.constraints))
    if not all(isinstance(c[k], list) for k in ("history", "failures", "evaluated")):
        raise checkpoint.CheckpointError(f"{where}: its history of evaluations is not a tuning run's")
    numbers = lambda row, keys: all(isinstance(row.get(k), (int, float)) and not isinstance(row.get(k), bool)
                                    for k in keys)
    rows_ok = (all(isinstance(r, dict) and numbers(r, ["generation", *config.names, *METRIC_KEYS])
                   for r in c["evaluated"])
               and all(isinstance(r, dict) and numbers(r, ["generation", *config.names])
                       and isinstance(r.get("reason"), str) for r in c["failures"])
               and all(isinstance(r, dict) and numbers(r, r.keys()) for r in c["history"]))
    if not (rows_ok and isinstance(c["elapsed"], (int, float)) and len(c["history"]) == state.algorithm.n_iter - 1):
        raise checkpoint.CheckpointError(f"{where}: its history of evaluations is not a tuning run's")
    state.history, state.failures, state.evaluated = c["history"], c["failures"], c["evaluated"]
    state.elapsed = float(c["elapsed"])
    return state


def front(state: RunState) -> tuple[np.ndarray, np.ndarray]:
    """The non-dominated feasible solutions so far: (X, F), sorted by the first objective."""
    opt = state.algorithm.opt
    if opt is None or len(opt) == 0:
        return np.empty((0, state.algorithm.problem.n_var)), np.empty((0, len(OBJECTIVES)))
    X, F = opt.get("X"), opt.get("F")
    order = np.lexsort(F.T[::-1])
    return X[order], F[order]


def hypervolume(F: np.ndarray, reference) -> float:
    if len(F) == 0:
        return 0.0
    return float(HV(ref_point=np.asarray(reference, float))(F))


def _generation(state: RunState, backend) -> dict:
    """One generation: ask, evaluate on the backend, tell; the candidates kept; its history row."""
    algorithm, config = state.algorithm, state.config
    started = time.perf_counter()
    pop = algorithm.ask()
    candidates = [dict(zip(config.names, map(float, x), strict=True)) for x in pop.get("X")]
    evaluations = backend.evaluate(candidates)
    F = np.array([e.objectives for e in evaluations])
    G = np.array([e.constraints for e in evaluations]) if config.constraints else None
    algorithm.evaluator.eval(StaticProblem(algorithm.problem, F=F, **({"G": G} if G is not None else {})), pop)
    algorithm.tell(infills=pop)
    gen = algorithm.n_gen - 1
    for cand, e in zip(candidates, evaluations, strict=True):
        state.evaluated.append({"generation": gen, **cand, **e.metrics})
        if e.reason:
            state.failures.append({"generation": gen, "reason": e.reason, **cand})
            log.warning("generation %d: candidate %s penalised: %s", gen, cand, e.reason)
    state.elapsed += time.perf_counter() - started
    _, front_F = front(state)
    best = front_F.min(axis=0) if len(front_F) else [math.nan] * len(OBJECTIVES)
    return {"generation": gen, "evaluations": algorithm.evaluator.n_eval, "elapsed": state.elapsed,
            "hypervolume": hypervolume(front_F, config.hv_reference), "front_size": len(front_F),
            "penalised": sum(1 for e in evaluations if e.reason),
            **{f"best_{k}": float(v) for k, v in zip(OBJECTIVES, best, strict=True)}}


def progress_line(state: RunState, row: dict) -> str:
    """A generation as the progress display shows it (pymoo's columns, the objectives' best)."""
    best = [row[f"best_{k}"] for k in OBJECTIVES]
    return (f"gen {row['generation']:3d}/{state.generations} | evals {row['evaluations']:6d} | "
            f"{state.elapsed:7.1f} s | HV {row['hypervolume']:.5g} | front {row['front_size']:3d} | best t_s "
            f"{best[0]:.2f} s, ITAE e^{math.log(best[1]) if best[1] > 0 else math.nan:.3f}, |q| {best[2]:.3f} rad/s"
            + (f" | {row['penalised']} penalised" if row["penalised"] else ""))


def run(state: RunState, backend, after_generation=lambda state: None, progress=None) -> RunState:
    """Advance the run to its last generation; after each, after_generation(state) (the tune
    command saves its checkpoint there) and progress(line)."""
    while state.algorithm.has_next():
        row = _generation(state, backend)
        state.history.append(row)
        after_generation(state)
        if progress:
            progress(progress_line(state, row))
    return state
