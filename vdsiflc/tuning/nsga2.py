"""The NSGA-II run (pymoo's ask/tell): one generation at a time, evaluated by a backend,
checkpointed after each generation so that a killed run resumes losing at most the
generation in flight, and ends with the same result as an uninterrupted one (the
algorithm's random generator is part of the checkpoint; evaluations are deterministic)."""

from __future__ import annotations

import logging
import math
import os
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.indicators.hv import HV
from pymoo.problems.static import StaticProblem

from vdsiflc.tuning.config import OBJECTIVES, TuningConfig

log = logging.getLogger("vdsiflc.tuning")
CHECKPOINT = "checkpoint.pkl"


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
    elapsed: float = 0.0


def new_run(config: TuningConfig, pop_size: int, generations: int, seed: int) -> RunState:
    algorithm = NSGA2(pop_size=pop_size, eliminate_duplicates=True)
    algorithm.setup(TuningProblem(config), termination=("n_gen", generations), seed=seed, verbose=False)
    return RunState(config, pop_size, generations, seed, algorithm)


def library_versions() -> dict[str, str]:
    """What a checkpoint's pickled objects depend on: pymoo's algorithm and numpy's arrays and
    generators, written by this vdsiflc and Python."""
    import platform

    import pymoo

    from vdsiflc import __version__

    return {"vdsiflc": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "pymoo": pymoo.__version__}


def save_checkpoint(state: RunState, out: Path) -> None:
    """The library versions (plain data, readable by any version), then the state."""
    tmp = out / (CHECKPOINT + ".partial")
    with open(tmp, "wb") as f:
        pickle.dump(library_versions(), f)
        pickle.dump(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, out / CHECKPOINT)  # a kill leaves either the old or the new checkpoint


def load_checkpoint(out: Path) -> RunState:
    path = out / CHECKPOINT
    try:
        with open(path, "rb") as f:
            written = pickle.load(f)
            if not isinstance(written, dict):
                raise ValueError(f"{path} was written by an older vdsiflc (no library versions): start a new run")
            now = library_versions()
            changed = {k: (written.get(k), v) for k, v in now.items() if written.get(k) != v}
            if changed:
                raise ValueError(f"{path} was written with " + ", ".join(f"{k} {a}" for k, (a, _) in changed.items())
                                 + "; this is " + ", ".join(f"{k} {b}" for k, (_, b) in changed.items())
                                 + ": resume with the versions it was written with, or start a new run")
            state = pickle.load(f)
    except FileNotFoundError:
        raise FileNotFoundError(f"{out} holds no tuning checkpoint ({CHECKPOINT})") from None
    except (pickle.UnpicklingError, EOFError, AttributeError) as exc:
        raise ValueError(f"{path} is not a readable tuning checkpoint ({exc})") from exc
    if not isinstance(state, RunState):
        raise ValueError(f"{path} is not a tuning checkpoint")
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


def run(state: RunState, backend, out: Path, progress=print) -> RunState:
    """Advance the run to its last generation, checkpointing after each one."""
    algorithm, config = state.algorithm, state.config
    names = config.names
    while algorithm.has_next():
        started = time.perf_counter()
        pop = algorithm.ask()
        X = pop.get("X")
        candidates = [dict(zip(names, map(float, x))) for x in X]
        evaluations = backend.evaluate(candidates)
        F = np.array([e.objectives for e in evaluations])
        G = np.array([e.constraints for e in evaluations]) if config.constraints else None
        static = StaticProblem(algorithm.problem, F=F, **({"G": G} if G is not None else {}))
        algorithm.evaluator.eval(static, pop)
        algorithm.tell(infills=pop)
        gen = algorithm.n_gen - 1
        for cand, e in zip(candidates, evaluations):
            state.evaluated.append({"generation": gen, **cand, **e.metrics})
            if e.reason:
                state.failures.append({"generation": gen, "reason": e.reason, **cand})
                log.warning("generation %d: candidate %s penalised: %s", gen, cand, e.reason)
        state.elapsed += time.perf_counter() - started
        _, front_F = front(state)
        best = front_F.min(axis=0) if len(front_F) else [math.nan] * 3
        row = {"generation": gen, "evaluations": algorithm.evaluator.n_eval, "elapsed": state.elapsed,
               "hypervolume": hypervolume(front_F, config.hv_reference), "front_size": len(front_F),
               "penalised": sum(1 for e in evaluations if e.reason),
               **{f"best_{k}": float(v) for k, v in zip(OBJECTIVES, best)}}
        state.history.append(row)
        save_checkpoint(state, out)
        if progress:
            progress(f"gen {gen:3d}/{state.generations} | evals {row['evaluations']:6d} | {state.elapsed:7.1f} s | "
                     f"HV {row['hypervolume']:.5g} | front {row['front_size']:3d} | best t_s {best[0]:.2f} s, "
                     f"ITAE e^{math.log(best[1]) if best[1] > 0 else math.nan:.3f}, |q| {best[2]:.3f} rad/s"
                     + (f" | {row['penalised']} penalised" if row["penalised"] else ""))
    return state
