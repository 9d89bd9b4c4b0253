"""Where candidates are evaluated: in this process, in a local process pool, or on a Dask
cluster (cosim.parallel's runners). A backend takes a list of candidates ({name: value}) and
returns their Evaluations in the same order; the results do not depend on the backend (each
run is deterministic: same parameters, same seeded sea).

Each worker process builds one CandidateEvaluator (its FMU instances) on its first chunk and
reuses it. A worker that dies loses only the candidates it held: they are submitted again.
Dask workers that do not share a file system get the FMU files from the client.
"""

from __future__ import annotations

import functools
import multiprocessing.util
from pathlib import Path

from cosim.parallel import PoolRunner, SerialRunner, make_runner
from cosim.simulation import NATIVE
from vdsiflc.product_fmus import DEFAULT_OUT
from vdsiflc.tuning.config import TuningConfig
from vdsiflc.tuning.evaluator import CandidateEvaluator, Evaluation

# One evaluator per worker process (a process pool's or a Dask worker's); keyed so that a
# worker serving two configurations, FMU sets or kernels keeps them apart.
_EVALUATORS: dict[str, CandidateEvaluator] = {}


def _evaluator(config: TuningConfig, fmu_dir: str, kernel: str) -> CandidateEvaluator:
    key = f"{config!r}:{fmu_dir}:{kernel}"
    if key not in _EVALUATORS:
        evaluator = CandidateEvaluator(config, Path(fmu_dir), kernel)
        _EVALUATORS[key] = evaluator
        # pool workers end through os._exit, which skips atexit: multiprocessing's own
        # finalizers still run, so the instances are freed and the extracted FMUs removed
        multiprocessing.util.Finalize(evaluator, evaluator.close, exitpriority=10)
    return _EVALUATORS[key]


def _evaluate_batch(config: TuningConfig, kernel: str, fmu_dir: str, candidates: list[dict]) -> list[Evaluation]:
    """cosim.parallel's task: a chunk of candidates on this worker's evaluator."""
    evaluator = _evaluator(config, fmu_dir, kernel)
    return [evaluator(c) for c in candidates]


class Backend:
    """Candidates on one of cosim.parallel's runners."""

    def __init__(self, config: TuningConfig, runner, kernel: str = NATIVE):
        self.runner, self.workers = runner, runner.workers
        self.task = functools.partial(_evaluate_batch, config, kernel)
        # in this process, the evaluator the runner's chunks use (its instances go with close)
        self._local = f"{config!r}:{runner.folder}:{kernel}" if isinstance(runner, SerialRunner) else None

    @property
    def name(self) -> str:
        return type(self.runner).__name__

    def evaluate(self, candidates: list[dict]) -> list[Evaluation]:
        return self.runner.map(self.task, candidates)

    def close(self) -> None:
        self.runner.close()
        if self._local in _EVALUATORS:
            _EVALUATORS.pop(self._local).close()

    def terminate(self) -> None:
        """Stop the workers now (an interrupt); the runner closes itself."""
        self.runner.terminate()
        if self._local in _EVALUATORS:
            _EVALUATORS.pop(self._local).close()


def serial(config: TuningConfig, fmu_dir: Path = DEFAULT_OUT, kernel: str = NATIVE) -> Backend:
    """In this process (for tests, debugging and the serial benchmark)."""
    return Backend(config, SerialRunner(fmu_dir), kernel)


def pool(config: TuningConfig, workers: int | None = None, fmu_dir: Path = DEFAULT_OUT) -> Backend:
    return Backend(config, PoolRunner(fmu_dir, workers))


def make_backend(config, workers: int | None, dask: str | None, fmu_dir: Path, tmp_root: str | None = None) -> Backend:
    """The backend --workers and --dask ask for (cosim.parallel.make_runner); the FMI 2.0 FMUs of
    fmu_dir travel to Dask workers."""
    files = [p.name for p in sorted(Path(fmu_dir).glob("*.fmu"))]
    return Backend(config, make_runner(fmu_dir, files, workers, dask, tmp_root))
