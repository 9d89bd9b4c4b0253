"""A local pool of worker processes that can always be stopped: one pipe per worker and no
threads, so that an interrupt, a closed output pipe or a dying worker ends the run at once.

concurrent.futures.ProcessPoolExecutor cannot give that: its workers share one result pipe and
a feeder thread, so a worker killed while it writes a result (or a call queue full when it is
killed) leaves the executor's threads waiting for ever, and the interpreter joins them at exit
(`cosim verify ... 2>&1 | head -1` hung on exactly that). Here the parent sends a worker a chunk
and waits on every worker's pipe and process at once (multiprocessing.connection.wait); a
worker that ends without its answer is seen at once, its chunk goes to a new worker (at most
MAX_RESUBMISSIONS times), and stopping the pool is killing processes whose pipes nobody else
reads. Workers ignore SIGINT and SIGHUP (Ctrl-C and a closed terminal reach the whole process
group; the parent stops them) and end with their parent, even one killed by SIGKILL
(cosim.base.processes).
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import tempfile
import time
import traceback
from collections import deque

from cosim.base.processes import die_with_parent
from cosim.base.refusal import Refusal
from cosim.base.streams import check_open

log = logging.getLogger("cosim.parallel")
MAX_RESUBMISSIONS = 3
WAKE = 0.5  # s between looks at the output streams while every worker is busy
STOP_WAIT = 5.0  # s a worker gets to end by itself when the pool closes, before it is killed


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def chunks(items: list, n: int, most: int | None = None, workers: int = 1) -> list[tuple[int, list]]:
    """items in runs of consecutive ones: [(index of the first, run)]. Without `most`, runs that
    shrink as the items run out, each 1 / (2 workers) of those left (at least one): the workers,
    taking the next run as they finish one, then finish within about one item of each other (a
    tuning generation's 100 candidates in 8 runs of 13 left one of two workers idle for up to a
    run, 4-13 candidates, at every generation's end). With `most`, no run is longer than `most` or
    len / n, and the runs start small: one item for each of the workers, then twice as many, and
    so on, so that the first results (and an estimate from them) come after one item's time,
    whatever the size of the plan."""
    out, i = [], 0
    if most is None:
        while i < len(items):
            length = max(1, -(-(len(items) - i) // (2 * workers)))
            out.append((i, items[i:i + length]))
            i += length
        return out
    size, length = max(1, -(-len(items) // n)), 1
    while i < len(items):
        for _ in range(workers):
            if i < len(items):
                out.append((i, items[i:i + length]))
                i += length
        length = min(2 * length, max(1, min(size, most)))
    return out


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker, as its __cause__."""

    def __str__(self) -> str:
        return self.args[0]


def _context():
    """fork where there is one (a worker starts in milliseconds with what the parent imported),
    else the platform's default."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else None)


def _serve(conn, parent: int, tmp_root: str | None) -> None:
    """A worker: chunks in, results out, until told to stop (None) or its pipe closes."""
    for sig in (signal.SIGINT, getattr(signal, "SIGHUP", None)):  # sent to the whole group: the parent stops us
        if sig is not None:
            signal.signal(sig, signal.SIG_IGN)
    die_with_parent(parent)
    if tmp_root:
        tempfile.tempdir = tmp_root
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        task, folder, chunk = message
        try:
            reply = (True, task(folder, chunk))
        except Exception as exc:  # a bug or a refusal in the task: the parent raises it
            reply = (False, (exc, traceback.format_exc()))
        try:
            conn.send(reply)
        except Exception:  # the exception does not pickle: its text does
            conn.send((False, (RuntimeError(f"{type(reply[1][0]).__name__}: {reply[1][0]}"), reply[1][1])))


class _Worker:
    def __init__(self, tmp_root: str | None):
        ctx = _context()
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, os.getpid(), tmp_root), daemon=True)
        self.process.start()
        child.close()  # the worker's end lives in the worker only: its death is an EOF here
        self.job: tuple[int, list] | None = None

    def ended(self) -> str:
        """How the worker ended, for a person."""
        self.process.join(STOP_WAIT)
        code = self.process.exitcode
        if code is not None and code < 0:
            return f"killed by {signal.Signals(-code).name}"
        return f"exit status {code}"

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(STOP_WAIT)
        self.conn.close()


class PoolRunner:
    """`workers` local worker processes (started at the first map, kept for the next)."""

    def __init__(self, folder, workers: int | None = None, tmp_root: str | None = None):
        self.folder, self.tmp_root = str(folder), tmp_root
        self.workers = workers or cores()
        self._pool: list[_Worker] = []
        self._checked = time.monotonic()

    def map(self, task, items: list, done=None, most: int | None = None) -> list:
        """The task over items in chunks (cosim.parallel's contract): results in the order of the
        items; done(results of a chunk) as each chunk comes back; chunks of at most `most`."""
        pending = deque(chunks(list(items), 4 * self.workers, most, self.workers))
        results: dict[int, list] = {}
        try:
            while len(self._pool) < min(self.workers, len(pending)):
                self._pool.append(_Worker(self.tmp_root))
            self._run(task, pending, results, done)
        except BaseException:  # an interrupt, a closed pipe in done(), a task's error: no worker goes on
            self.terminate()
            raise
        return [r for start in sorted(results) for r in results[start]]

    def _run(self, task, pending: deque, results: dict, done) -> None:
        deaths: dict[int, int] = {}
        while pending or any(w.job for w in self._pool):
            for worker in self._pool:
                if worker.job is None and pending:
                    self._send(worker, task, pending.popleft(), pending, deaths)
            for worker in self._ready():
                start, chunk = worker.job
                worker.job = None
                try:
                    ok, value = worker.conn.recv()
                except (EOFError, OSError):
                    self._replace(worker, (start, chunk), pending, deaths)
                    continue
                if not ok:
                    exc, text = value
                    raise exc from RemoteTraceback(text)
                results[start] = value
                if done:
                    done(value)

    def _send(self, worker: _Worker, task, job: tuple[int, list], pending: deque, deaths: dict) -> None:
        worker.job = job
        try:
            worker.conn.send((task, self.folder, job[1]))
        except (BrokenPipeError, EOFError, ConnectionResetError):
            worker.job = None
            self._replace(worker, job, pending, deaths)

    def _ready(self) -> list[_Worker]:
        """The busy workers that answered or ended (a worker that ended has an EOF to read)."""
        busy = {w.conn: w for w in self._pool if w.job}
        if not busy:  # every send just now found its worker gone: the next round sends again
            return []
        waits = list(busy) + [w.process.sentinel for w in busy.values()]
        ready = set(multiprocessing.connection.wait(waits, timeout=WAKE))
        if time.monotonic() - self._checked >= WAKE:  # a cut output pipe ends the run now, not at its next line
            self._checked = time.monotonic()
            check_open()
        return [w for conn, w in busy.items() if conn in ready or w.process.sentinel in ready]

    def _replace(self, worker: _Worker, job: tuple[int, list], pending: deque, deaths: dict) -> None:
        """A worker ended without its answer: its chunk goes again to a new worker."""
        how = worker.ended()
        worker.kill()
        self._pool[self._pool.index(worker)] = _Worker(self.tmp_root)
        deaths[job[0]] = deaths.get(job[0], 0) + 1
        if deaths[job[0]] > MAX_RESUBMISSIONS:
            raise Refusal(f"worker processes kept dying ({how}): {len(job[1])} jobs could not be run after "
                               f"{MAX_RESUBMISSIONS} resubmissions")
        log.warning("a worker process died (%s); resubmitting %d jobs (attempt %d)", how, len(job[1]),
                    deaths[job[0]])
        pending.appendleft(job)

    def close(self) -> None:
        """Stop the workers when they are done (they run their finalizers: FMU instances freed)."""
        for worker in self._pool:
            try:
                worker.conn.send(None)
            except OSError:
                pass
        for worker in self._pool:
            worker.process.join(STOP_WAIT)
            worker.kill()
        self._pool = []

    def terminate(self) -> None:
        """Kill the workers now (an interrupt): nothing waits on them afterwards."""
        for worker in self._pool:
            worker.kill()
        self._pool = []
