"""Falsification: the worst case of one requirement over the ranges of a plan's [search]
(cosim.verify.search), found by an optimizer that minimises its margin, stopped at the first
violation or at the budget (a number of runs). `cosim falsify` (falsify_cli) writes what it finds.

A candidate u in [0, 1]^d is a case (Space.case); its cost is the requirement's margin (< 0:
violated). A verdict without a finite margin costs FLAT (+1e30; a violation -1e30): an
undecided run whose rest could still satisfy, a requirement without a distance ('error').
Candidates are judged in batches, a population at a time, on a cosim.parallel runner (so
--workers runs them side by side), each as `cosim verify` judges a case (the same Simulation,
reset per case, the same Run and evaluate: a case run again gives the same margin to the bit).
The batches, the optimizers' draws and so the runs do not depend on the workers: the same plan,
optimizer, seed, population and budget give the same runs.

Optimizers (OPTIMIZERS): 'random' (uniform draws, numpy's generator seeded with the seed),
'scipy-de' (scipy.optimize.differential_evolution, vectorized, polish off), 'pymoo-ga' and
'pymoo-de' and 'pymoo-cmaes' (pymoo's GA, DE and CMA-ES through ask and tell; CMA-ES from the
best of a 20-point Latin hypercube, drawing from numpy's global generator, which cma seeds).
An optimizer that ends before the budget (converged) starts again from fresh draws (seeded with
the seed and the restart's number). The default, DEFAULT, is the one that needed the fewest
runs to a violation in tests/benchmarks/bench_falsify.py (docs/verify.md)."""

from __future__ import annotations

import itertools
import math
import shutil
import tempfile
from dataclasses import dataclass, field, replace

import numpy as np

from cosim.parallel import make_runner
from cosim.verify.runner import Job, judged, release
from cosim.verify.search import Space
from cosim.verify.testplan import TestPlan
from cosim.verify.verdicts import VIOLATED
from cosim.verify.verification import jobs

FLAT = 1e30  # the cost of a verdict without a finite margin (a violation: -FLAT)
DEFAULT = "pymoo-cmaes"


def population(dimensions: int) -> int:
    """A batch's candidates by default: 8, or twice the dimensions when there are more."""
    return max(8, 2 * dimensions)


@dataclass(frozen=True)
class Trial:
    number: int  # from 1, in the order the candidates were made
    values: dict  # each range's value
    verdict: str
    margin: float | None
    note: str
    error: str | None  # why the run stopped early, if it did

    @property
    def cost(self) -> float:
        if self.margin is not None and math.isfinite(self.margin):
            return float(self.margin)
        return -FLAT if self.verdict == VIOLATED else FLAT


@dataclass
class Search:
    """What a search did: every run in order, the best (the smallest cost, the first of equals)
    and the first violation."""

    requirement: str
    optimizer: str
    seed: int
    budget: int
    population: int
    trials: list[Trial] = field(default_factory=list)
    best: Trial | None = None

    @property
    def first_violation(self) -> Trial | None:
        return next((t for t in self.trials if t.verdict == VIOLATED), None)


class Stop(Exception):
    """The search is over: a violation, or the budget spent."""


def judge(folder: str, chunk: list[Job]) -> list[tuple[str, float | None, str, str | None]]:
    """The task the runner runs (cosim.parallel): each job's case run and its one requirement
    judged as cosim.verify.runner.run_case judges it (without the files of a case): (verdict,
    margin, note, error)."""
    out = []
    for job in chunk:
        run, [(_, v)] = judged(folder, job)
        out.append((v.verdict, v.margin, v.note, None if run.error is None else run.error.message))
    return out


class Evaluator:
    """The optimizers' objective: a batch of candidates (rows of the unit cube) -> their costs,
    run on the runner; Stop once a violation is among them or the budget is spent (a batch is
    cut to what the budget has left)."""

    def __init__(self, search: Search, space: Space, template: Job, runner, heard=None):
        self.search, self.space, self.template, self.runner, self.heard = search, space, template, runner, heard

    def __call__(self, X) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, float))
        s = self.search
        batch = [self.space.values(u) for u in X[:s.budget - len(s.trials)]]
        first = len(s.trials)
        todo = [replace(self.template, index=first + i,
                        case=self.space.case(values, f"falsify: {s.requirement} run {first + i + 1}"))
                for i, values in enumerate(batch)]
        results = self.runner.map(judge, todo) if todo else []
        for values, (verdict, margin, note, error) in zip(batch, results, strict=True):
            trial = Trial(len(s.trials) + 1, values, verdict, margin, note, error)
            s.trials.append(trial)
            improved = s.best is None or trial.cost < s.best.cost
            if improved:
                s.best = trial
            if self.heard is not None:
                self.heard(trial, improved)
        if s.first_violation is not None or len(s.trials) >= s.budget:
            raise Stop
        return np.array([t.cost for t in s.trials[first:]])


def _random(evaluate, d: int, size: int, seed: int, restart: int) -> None:
    rng = np.random.default_rng([seed, restart])
    while True:
        evaluate(rng.random((size, d)))


def _scipy_de(evaluate, d: int, size: int, seed: int, restart: int) -> None:
    from scipy.optimize import differential_evolution

    # popsize: a multiple of the dimensions (scipy's population is popsize x d); tol 0: it runs
    # until the budget (or a population of equal costs)
    differential_evolution(lambda X: evaluate(np.asarray(X).T), [(0.0, 1.0)] * d, popsize=-(-size // d),
                           maxiter=10**6, tol=0.0, atol=0.0, polish=False, seed=np.random.default_rng([seed, restart]),
                           vectorized=True, updating="deferred")


def _pymoo(make):
    """An optimizer of pymoo's: make(size, d) the algorithm, run through ask and tell."""

    def run(evaluate, d: int, size: int, seed: int, restart: int) -> None:
        from pymoo.core.problem import Problem
        from pymoo.problems.static import StaticProblem

        problem = Problem(n_var=d, n_obj=1, xl=np.zeros(d), xu=np.ones(d))
        algorithm = make(size, d)
        # never seed 0: cma takes it for 'seed from the clock'
        algorithm.setup(problem, termination=("n_evals", 10**9), seed=seed * 1000 + restart + 1, verbose=False)
        while algorithm.has_next():
            pop = algorithm.ask()
            F = evaluate(pop.get("X")).reshape(-1, 1)
            algorithm.evaluator.eval(StaticProblem(problem, F=F), pop)
            algorithm.tell(infills=pop)
    return run


def _ga(size: int, d: int):
    from pymoo.algorithms.soo.nonconvex.ga import GA

    return GA(pop_size=size, eliminate_duplicates=True)


def _de(size: int, d: int):
    from pymoo.algorithms.soo.nonconvex.de import DE

    return DE(pop_size=size)


def _cmaes(size: int, d: int):
    from pymoo.algorithms.soo.nonconvex.cmaes import CMAES

    return CMAES(sigma=0.3, pop_size=size, restarts=0)  # from the best of a Latin hypercube of 20 points


OPTIMIZERS = {"random": _random, "scipy-de": _scipy_de, "pymoo-ga": _pymoo(_ga), "pymoo-de": _pymoo(_de),
              "pymoo-cmaes": _pymoo(_cmaes)}


def falsify(plan: TestPlan, space: Space, requirement: str, budget: int, seed: int = 1,
            optimizer: str = DEFAULT, workers: int | None = None, size: int | None = None, heard=None) -> Search:
    """Search for the smallest margin of `requirement` (an id of the plan's) over the space;
    heard(trial, improved) after each run."""
    q = next(q for q in plan.requirements if q.id == requirement)
    d = len(space.dimensions)
    search = Search(requirement, optimizer, seed, budget, size or population(d))
    base = space.case(space.values(np.zeros(d)), "falsify")
    template = replace(jobs(replace(plan, cases=(base,), requirements=(q,)), "none")[0], requirements=(q,))
    tmp_root = tempfile.mkdtemp(prefix="cosim-falsify-")
    try:
        runner = make_runner(plan.path.parent, [template.settings.system], workers, None, tmp_root)
        try:
            evaluate = Evaluator(search, space, template, runner, heard)
            for restart in itertools.count():
                try:
                    OPTIMIZERS[optimizer](evaluate, d, search.population, seed, restart)
                except Stop:
                    break
        except BaseException:
            runner.terminate()
            raise
        finally:
            release()  # the runs made in this process (one worker) hold their FMUs here
        runner.close()
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return search
