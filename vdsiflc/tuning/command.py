"""`vdsiflc tune`: set up or resume a run, pick the backend, run, write the outputs.

The run folder is written in place (a checkpoint after every generation, the outputs at the
end), so it carries cosim.files' marker from the start, naming every file the run writes
before it is written: --force replaces a previous run by removing only those, and a folder
holding anything else is refused. Nothing is created until every setting has been checked
and the workers are up; a run interrupted before its first generation leaves no folder."""

from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

from cosim.files import check_replaceable, register, remove_written, write_marker
from cosim.interrupts import interrupt_signal, terminate_as_interrupt
from vdsiflc.builder import DEFAULT_OUT, build_all
from vdsiflc.paper import table5_spans
from vdsiflc.tuning import Interrupted
from vdsiflc.tuning.backends import DaskBackend, PoolBackend, SerialBackend
from vdsiflc.tuning.config import load_config
from vdsiflc.tuning.nsga2 import CHECKPOINT, load_checkpoint, new_run, run
from vdsiflc.tuning.outputs import write_outputs

WRITER = "vdsiflc tune"
MAX_SEED = 2**32 - 1  # numpy's seeds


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
        print(f"note: --workers {workers}: this machine has {cores()} cores; using {cores()}", file=sys.stderr)
        return cores()
    return workers


def make_backend(config, workers: int | None, dask: str | None, fmu_dir: Path, tmp_root: str | None = None):
    workers = worker_count(workers)
    if dask:
        return DaskBackend(config, dask, workers, fmu_dir, tmp_root)
    if workers == 1:
        return SerialBackend(config, fmu_dir)
    return PoolBackend(config, workers, fmu_dir, tmp_root)


def _check_settings(pop: int, gens: int, seed: int) -> None:
    if pop < 4:
        raise ValueError(f"--pop {pop}: NSGA-II needs a population of at least 4")
    if gens < 1:
        raise ValueError(f"--gens {gens}: at least one generation is needed")
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"--seed {seed}: a seed is a whole number from 0 to {MAX_SEED}")


def _check_run_folder(out: Path, force: bool) -> None:
    """out may take a new run: missing or empty, or (with force) an earlier run and nothing else."""
    if check_replaceable(out, WRITER) and not force:
        raise ValueError(f"--out {out} holds a tuning run already: go on with it (vdsiflc tune --resume {out}) "
                         "or replace it (--force)")


def tune(config: str, pop: int, gens: int, seed: int, workers: int | None, dask: str | None, out: Path,
         resume: Path | None = None, force: bool = False) -> list[dict]:
    """A new run into `out` (or the run in `resume`, gone on with). SIGINT and SIGTERM stop the
    workers at once and raise Interrupted; the checkpoint of the last whole generation stays."""
    fmu_dir = DEFAULT_OUT
    if resume:
        out = Path(resume)
        if not check_replaceable(out, WRITER, "--resume"):
            raise FileNotFoundError(f"--resume {out}: no tuning run there")
        state = load_checkpoint(out)  # refused here, before any worker starts, if it is not whole
        print(f"resuming {out}: {len(state.history)} of {state.generations} generations done", file=sys.stderr)
    else:
        _check_settings(pop, gens, seed)
        cfg = load_config(config)
        _check_run_folder(out, force)
        state = new_run(cfg, pop, gens, seed)
    build_all(fmu_dir)
    c = state.config
    # the workers' temporary folders (their extracted FMUs) live here, removed on every way out
    tmp_root = tempfile.mkdtemp(prefix="vdsiflc-tune-")
    created = False
    try:
        backend = make_backend(c, workers, dask, fmu_dir, tmp_root)
        try:
            if not resume:
                remove_written(out, WRITER)  # an earlier run (checked above, --force): only its files
                out.mkdir(parents=True)
                write_marker(out, WRITER, [])
                created = True
            register(out, CHECKPOINT)
            _run(state, backend, out)
        finally:
            backend.close()
    except BaseException:
        if created and not state.history:  # nothing of this run to keep
            remove_written(out, WRITER)
        raise
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    rows = write_outputs(state, out)
    print(summary(rows, c.names))
    for name in ("pareto.csv", "pareto.png", "hypervolume.csv", "hypervolume.png", "solutions/"):
        print(out / name)
    return rows


def _run(state, backend, out: Path) -> None:
    c = state.config
    print(f"NSGA-II on {c.name}: {len(c.variables)} variables ({', '.join(c.names)}), population "
          f"{state.pop_size}, {state.generations} generations, seed {state.seed}, "
          f"{type(backend).__name__} with {backend.workers} worker(s)", file=sys.stderr)
    try:
        with terminate_as_interrupt():
            run(state, backend, out, progress=lambda line: print(line, file=sys.stderr, flush=True))
    except KeyboardInterrupt as exc:
        backend.terminate()  # the workers stop now, whatever they were doing
        signum = interrupt_signal(exc)
        done = len(state.history)
        where = (f"the checkpoint {out / CHECKPOINT} holds {done} of {state.generations} generations"
                 if done else "no generation was finished, so there is no checkpoint yet")
        raise Interrupted(f"interrupted ({signum.name}); {where}. "
                          + (f"Go on with: vdsiflc tune --resume {out}" if done else "Start the run again."),
                          signum) from None


def summary(rows: list[dict], names: list[str]) -> str:
    """The span of each column over the Pareto set, next to the paper's Table 5."""
    spans = table5_spans()
    lines = [f"Pareto set: {len(rows)} solutions", f"{'column':>10} {'min':>10} {'max':>10} | paper Table 5 span"]
    for col in [*names, "t_s", "log_ITAE", "q_max", "theta_max_deg"]:
        vals = [r[col] for r in rows if not math.isnan(r[col])]
        paper = spans.get(col)
        ptxt = f"{paper[0]:g} .. {paper[1]:g}" if paper else "-"
        if vals:
            lines.append(f"{col:>10} {min(vals):10.4f} {max(vals):10.4f} | {ptxt}")
    return "\n".join(lines)
