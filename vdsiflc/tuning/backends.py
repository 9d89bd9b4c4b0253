"""Where candidates are evaluated: in this process, in a local process pool, or on a Dask
cluster. Every backend takes a list of candidates ({name: value}) and returns their
Evaluations in the same order; the results do not depend on the backend (each run is
deterministic: same parameters, same seeded sea).

Each worker process builds one CandidateEvaluator (its FMU instances) on its first task and
reuses it. A worker that dies loses only the candidates it held: they are submitted again.
Dask workers that do not share a file system get the FMU files from the client (scattered
once, cached per worker by content hash).
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import logging
import multiprocessing.util
import os
import signal
import tempfile
from pathlib import Path

from vdsiflc.fmus import DEFAULT_OUT
from vdsiflc.tuning.config import TuningConfig
from vdsiflc.tuning.evaluator import CandidateEvaluator, Evaluation

log = logging.getLogger("vdsiflc.tuning")
MAX_RESUBMISSIONS = 3

# One evaluator per worker process (a process pool's or a Dask worker's); keyed so that a
# worker serving two configurations or FMU sets keeps them apart.
_EVALUATORS: dict[str, CandidateEvaluator] = {}


def _fault_injection() -> None:
    """For the tests: VDSIFLC_KILL_WORKER_ONCE=FILE makes the first worker to see the file
    missing create it and die (os._exit), as a crashed worker would."""
    marker = os.environ.get("VDSIFLC_KILL_WORKER_ONCE")
    if marker:
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL)
        except FileExistsError:
            return
        os.close(fd)
        os._exit(17)


def _evaluator(config: TuningConfig, fmu_dir: str) -> CandidateEvaluator:
    key = f"{config!r}:{fmu_dir}"
    if key not in _EVALUATORS:
        evaluator = CandidateEvaluator(config, Path(fmu_dir))
        _EVALUATORS[key] = evaluator
        # pool workers end through os._exit, which skips atexit: multiprocessing's own
        # finalizers still run, so the instances are freed and the extracted FMUs removed
        multiprocessing.util.Finalize(evaluator, evaluator.close, exitpriority=10)
    return _EVALUATORS[key]


def _evaluate_batch(config: TuningConfig, fmu_dir: str, candidates: list[dict]) -> list[Evaluation]:
    _fault_injection()
    evaluator = _evaluator(config, fmu_dir)
    return [evaluator(c) for c in candidates]


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start_worker(tmp_root: str | None) -> None:
    """A pool worker: SIGINT ignored (Ctrl-C reaches the whole process group, and the parent
    stops the workers), temporary folders under the run's tmp_root (removed by the parent
    however the worker ends, SIGKILL included)."""
    _ignore_sigint()
    if tmp_root:
        tempfile.tempdir = tmp_root


def _chunks(items: list, n: int) -> list[tuple[int, list]]:
    size = max(1, -(-len(items) // n))
    return [(i, items[i:i + size]) for i in range(0, len(items), size)]


class SerialBackend:
    """In this process (for tests, debugging and the serial benchmark)."""

    workers = 1

    def __init__(self, config: TuningConfig, fmu_dir: Path = DEFAULT_OUT, kernel: str = "native"):
        self.evaluator = CandidateEvaluator(config, fmu_dir, kernel)

    def evaluate(self, candidates: list[dict]) -> list[Evaluation]:
        return [self.evaluator(c) for c in candidates]

    def close(self) -> None:
        self.evaluator.close()

    def terminate(self) -> None:
        self.close()


class PoolBackend:
    """A local process pool of `workers` processes."""

    def __init__(self, config: TuningConfig, workers: int | None = None, fmu_dir: Path = DEFAULT_OUT,
                 tmp_root: str | None = None):
        self.config, self.fmu_dir, self.tmp_root = config, str(fmu_dir), tmp_root
        self.workers = workers or os.cpu_count() or 1
        self.pool = self._new_pool()

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, initializer=_start_worker, initargs=(self.tmp_root,))

    def evaluate(self, candidates: list[dict]) -> list[Evaluation]:
        results: dict[int, list[Evaluation]] = {}
        # a few chunks per worker: balances the load and bounds what a dying worker loses
        pending = dict(_chunks(candidates, 4 * self.workers))
        for attempt in range(MAX_RESUBMISSIONS + 1):
            futures = {self.pool.submit(_evaluate_batch, self.config, self.fmu_dir, chunk): start
                       for start, chunk in pending.items()}
            broken = False
            for future in cf.as_completed(futures):
                start = futures[future]
                try:
                    results[start] = future.result()
                    del pending[start]
                except cf.process.BrokenProcessPool:
                    broken = True
            if not pending:
                break
            if broken:
                log.warning("a worker process died; resubmitting %d candidates (attempt %d)",
                            sum(len(c) for c in pending.values()), attempt + 1)
                self.pool.shutdown(wait=False, cancel_futures=True)
                self.pool = self._new_pool()
        else:
            raise RuntimeError(f"worker processes kept dying: {sum(len(c) for c in pending.values())} "
                               f"candidates could not be evaluated after {MAX_RESUBMISSIONS} resubmissions")
        return [e for start in sorted(results) for e in results[start]]

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def terminate(self) -> None:
        """Kill the worker processes now (an interrupt): ProcessPoolExecutor has no public call
        for it before Python 3.14, so its process table is read."""
        for process in list(getattr(self.pool, "_processes", {}).values()):
            process.kill()
        self.pool.shutdown(wait=False, cancel_futures=True)


def _dask_evaluate(config: TuningConfig, fmus: dict[str, bytes], candidates: list[dict],
                   tmp_root: str | None = None) -> list[Evaluation]:
    """On a Dask worker: the FMU files arrive as bytes; they are written once per content. A
    worker of a LocalCluster (tmp_root is a folder on its host) keeps its temporaries there."""
    if tmp_root and Path(tmp_root).is_dir():
        tempfile.tempdir = tmp_root
    digest = hashlib.sha256(b"".join(fmus[k] for k in sorted(fmus))).hexdigest()[:16]
    fmu_dir = Path(tempfile.gettempdir()) / f"vdsiflc-fmus-{digest}"
    if not fmu_dir.is_dir():
        tmp = Path(tempfile.mkdtemp(prefix="vdsiflc-fmus-"))
        for name, data in fmus.items():
            (tmp / name).write_bytes(data)
        try:
            os.replace(tmp, fmu_dir)
        except OSError:  # another worker on this host was first
            pass
    return _evaluate_batch(config, str(fmu_dir), candidates)


class DaskBackend:
    """A Dask distributed scheduler at `address`, or a LocalCluster for address 'local'."""

    def __init__(self, config: TuningConfig, address: str, workers: int | None = None,
                 fmu_dir: Path = DEFAULT_OUT, tmp_root: str | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise RuntimeError("--dask needs the 'distributed' package: pip install 'dask[distributed]'") from exc
        self.cluster = None
        self.tmp_root = tmp_root if address == "local" else None  # a remote worker's folders are its own
        if address == "local":
            # the cluster's scratch space in the run's temporary folder (removed however the run ends)
            import dask

            with dask.config.set({"temporary-directory": tmp_root}):
                self.cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                            processes=True, dashboard_address=None, local_directory=tmp_root)
            self.client = Client(self.cluster)
            self.client.run(_ignore_sigint)  # Ctrl-C reaches the process group: the parent stops the workers
        else:
            self.client = Client(address)
        self.workers = max(1, len(self.client.scheduler_info()["workers"]))
        self.config = config
        # the FMUs travel with the tasks: workers need no access to this machine's files
        self.fmus = self.client.scatter({p.name: p.read_bytes() for p in sorted(Path(fmu_dir).glob("*.fmu"))},
                                        broadcast=True)

    def evaluate(self, candidates: list[dict]) -> list[Evaluation]:
        chunks = _chunks(candidates, 4 * self.workers)
        # retries: a chunk whose worker dies is run again elsewhere (the scheduler notices the loss)
        futures = [self.client.submit(_dask_evaluate, self.config, self.fmus, chunk, self.tmp_root,
                                      retries=MAX_RESUBMISSIONS, pure=False) for _, chunk in chunks]
        return [e for batch in self.client.gather(futures) for e in batch]

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def terminate(self) -> None:
        """Close at once: the client releases its tasks and a LocalCluster's workers end. The
        gather that was interrupted ends in the client's event loop with an exception no one
        awaits; asyncio and distributed would log it as a traceback: they are silenced first."""
        for name in ("asyncio", "distributed"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        self.close()


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def worker_count(workers: int | None) -> int | None:
    """--workers checked: at least 1; more than the machine's cores is capped to them, with a notice
    (processes beyond the cores only add start-up time and memory)."""
    if workers is None:
        return None
    if workers < 1:
        raise ValueError(f"--workers {workers}: at least one worker is needed")
    if workers > cores():
        log.warning("note: --workers %d: this machine has %d cores; using %d", workers, cores(), cores())
        return cores()
    return workers


def make_backend(config, workers: int | None, dask: str | None, fmu_dir: Path, tmp_root: str | None = None):
    workers = worker_count(workers)
    if dask:
        return DaskBackend(config, dask, workers, fmu_dir, tmp_root)
    if workers == 1:
        return SerialBackend(config, fmu_dir)
    return PoolBackend(config, workers, fmu_dir, tmp_root)
