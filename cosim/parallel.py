"""Running many independent jobs (tuning candidates, verification cases) in this process, in a
local process pool, or on a Dask cluster, with results in the order of the jobs whatever ran
them and however many workers there were.

A job is a picklable callable `task(folder, chunk) -> [result, ...]`: `folder` holds the files the
jobs need (FMUs, an .ssp, reference CSVs) on the worker that runs them, `chunk` a run of
consecutive items. `map(task, items, done, most)` calls done(results of a chunk) as each chunk
comes back (progress, and results written and dropped as they come), in the order they
finish. Jobs go out in a few chunks per worker (with `most`, chunks of at most that many, the
first ones of one job each): that balances the load and bounds what a chunk carries and
what a dying worker loses, which is submitted again (at most MAX_RESUBMISSIONS times). Workers
keep what they build between chunks (their FMU instances) in the task's own module.

Pool workers (cosim.pool) ignore SIGINT (Ctrl-C reaches the whole process group; the parent
stops them at once), end with their parent however it ends, and keep their temporary folders
under `tmp_root`, which the caller removes however the workers end. Dask workers that share no
file system with this machine get the files from the client, scattered once (again when a dying
worker took the last copy) and kept per worker by content hash.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import signal
import tempfile
from collections.abc import Callable
from concurrent.futures import CancelledError
from pathlib import Path

from cosim.base.refusal import Refusal
from cosim.pool import MAX_RESUBMISSIONS, PoolRunner, chunks, cores

log = logging.getLogger("cosim.parallel")
Task = Callable[[str, list], list]
Done = Callable[[list], None] | None


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class SerialRunner:
    """In this process (tests, debugging, one worker)."""

    workers = 1

    def __init__(self, folder: Path):
        self.folder = str(folder)

    def map(self, task: Task, items: list, done: Done = None, most: int | None = None) -> list:
        if done is None:
            return task(self.folder, list(items))
        results = []
        for item in items:  # one at a time: done() hears of each
            results += task(self.folder, [item])
            done(results[-1:])
        return results

    def close(self) -> None:
        pass

    def terminate(self) -> None:
        pass


def files_digest(files: dict[str, bytes]) -> str:
    """What names a set of files' folder on a worker: their names and contents."""
    return hashlib.sha256(b"".join(name.encode() + b"\0" + files[name] for name in sorted(files))).hexdigest()[:16]


def _on_dask_worker(task: Task, files: dict[str, bytes], digest: str, tmp_root: str | None, chunk: list) -> list:
    """On a Dask worker: the files arrive as bytes and are written once per content (`digest`,
    files_digest of them, computed once by the client instead of for every chunk: 0.8 ms for the
    1.2 MB of FMUs); a worker of a LocalCluster (tmp_root is a folder on its host) keeps its
    temporaries there."""
    if tmp_root and Path(tmp_root).is_dir():
        tempfile.tempdir = tmp_root
    folder = Path(tempfile.gettempdir()) / f"cosim-files-{digest}"
    if not folder.is_dir():
        tmp = Path(tempfile.mkdtemp(prefix="cosim-files-"))
        for name, data in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_bytes(data)
        try:
            os.replace(tmp, folder)
        except OSError:  # another worker on this host was first
            pass
    return task(str(folder), chunk)


class DaskRunner:
    """A Dask distributed scheduler at `address`, or a LocalCluster for address 'local'; the
    files of `folder` named in `files` travel with the jobs."""

    def __init__(self, folder: Path, files: list[str], address: str, workers: int | None = None,
                 tmp_root: str | None = None):
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise Refusal("--dask needs the 'distributed' package: pip install 'dask[distributed]'") from exc
        self.cluster = None
        self.tmp_root = tmp_root if address == "local" else None  # a remote worker's folders are its own
        if address == "local":
            # the cluster's scratch space in the run's temporary folder (removed however the run ends);
            # and glibc's own malloc trimming: Dask's nanny gives its workers MALLOC_TRIM_THRESHOLD_
            # = 65536, which hands every freed result frame back to the OS, so that each run faults
            # its memory in again (a tuning evaluation took 10.2 ms instead of 7.7); and no statistical
            # profiler in the workers (a thread taking the GIL every 10 ms to sample the stack: a robust
            # tuning ran at 468 runs/s with it, 503 without, against the pool's 559)
            environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                       if k != "MALLOC_TRIM_THRESHOLD_"}
            with dask.config.set({"temporary-directory": tmp_root, "distributed.nanny.pre-spawn-environ": environ,
                                  "distributed.worker.profile.enabled": False}):
                self.cluster = LocalCluster(n_workers=workers or cores(), threads_per_worker=1, processes=True,
                                            dashboard_address=None, local_directory=tmp_root)
            self.client = Client(self.cluster)
            self.client.run(_ignore_sigint)  # Ctrl-C reaches the process group: the parent stops the workers
        else:
            self.client = Client(address)
        info = self.client.scheduler_info()["workers"]
        self.workers = max(1, len(info))
        # a LocalCluster's worker processes, for terminate() to stop at once
        self._local_pids = [w["pid"] for w in info.values() if "pid" in w] if self.cluster is not None else []
        self._data = {name: (Path(folder) / name).read_bytes() for name in files}
        self.digest = files_digest(self._data)
        self.files = self.client.scatter(self._data, broadcast=True)

    def map(self, task: Task, items: list, done: Done = None, most: int | None = None) -> list:
        from distributed import as_completed

        jobs = dict(enumerate(chunk for _, chunk in chunks(list(items), 4 * self.workers, most, self.workers)))
        results: dict[int, list] = {}
        for attempt in range(MAX_RESUBMISSIONS + 1):
            # retries: a chunk whose worker dies is run again elsewhere (the scheduler notices the loss)
            futures = {self.client.submit(_on_dask_worker, task, self.files, self.digest, self.tmp_root, chunk,
                                          retries=MAX_RESUBMISSIONS, pure=False): i
                       for i, chunk in jobs.items() if i not in results}
            try:
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    future.release()  # the cluster forgets it now, not at the end of the map
                    if done:
                        done(results[futures[future]])
                break
            except CancelledError as exc:
                # the scheduler's memory manager keeps a scattered file on one worker only, in
                # the end: a worker that dies may take the run's files with it. Scatter again.
                if "lost dependencies" not in str(exc) or attempt == MAX_RESUBMISSIONS:
                    raise
                self.client.cancel(list(futures))
                log.warning("a Dask worker died with the run's files; sending them again and resubmitting %d jobs "
                            "(attempt %d)", sum(len(jobs[i]) for i in jobs if i not in results), attempt + 1)
                self.files = self.client.scatter(self._data, broadcast=True)
        return [r for i in sorted(results) for r in results[i]]

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def terminate(self) -> None:
        """Close at once: the client releases its tasks and a LocalCluster's workers end. The
        gather that was interrupted ends in the client's event loop with an exception no one
        awaits; asyncio and distributed would log it as a traceback: they are silenced first. A
        LocalCluster's worker processes are killed first: left to notice the scheduler's end,
        they would log a failed heartbeat from their own processes."""
        for name in ("asyncio", "distributed"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        for pid in self._local_pids:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
        self.close()


def worker_count(workers: int | None, option: str = "--workers") -> int | None:
    """`--workers` checked: at least 1; more than the machine's cores is capped to them, with a
    notice (processes beyond the cores only add start-up time and memory)."""
    if workers is None:
        return None
    if workers < 1:
        raise Refusal(f"{option} {workers}: at least one worker is needed")
    if workers > cores():
        log.warning("note: %s %d: this machine has %d cores; using %d", option, workers, cores(), cores())
        return cores()
    return workers


def make_runner(folder: Path, files: list[str], workers: int | None, dask: str | None, tmp_root: str | None):
    """The runner --workers and --dask ask for: Dask, one process (workers = 1) or a pool."""
    workers = worker_count(workers)
    if dask:
        return DaskRunner(folder, files, dask, workers, tmp_root)
    if workers == 1:
        return SerialRunner(folder)
    return PoolRunner(folder, workers, tmp_root)
