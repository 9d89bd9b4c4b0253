"""`vdsiflc tune`: set up or resume a run, pick the backend, run, write the outputs."""

from __future__ import annotations

import math
import shutil
import signal
import sys
import threading
from pathlib import Path

from vdsiflc.builder import DEFAULT_OUT, build_all
from vdsiflc.paper import table5_spans
from vdsiflc.tuning import Interrupted
from vdsiflc.tuning.backends import DaskBackend, PoolBackend, SerialBackend
from vdsiflc.tuning.config import load_config
from vdsiflc.tuning.nsga2 import CHECKPOINT, load_checkpoint, new_run, run
from vdsiflc.tuning.outputs import write_outputs


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(signum)


def make_backend(config, workers: int | None, dask: str | None, fmu_dir: Path):
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers}: at least one worker is needed")
    if dask:
        return DaskBackend(config, dask, workers, fmu_dir)
    if workers == 1:
        return SerialBackend(config, fmu_dir)
    return PoolBackend(config, workers, fmu_dir)


def _fresh_run_folder(out: Path, force: bool) -> None:
    """out for a new run: made if missing; an earlier run there is replaced only with force, and
    a folder that holds anything else is never touched."""
    if out.exists() and any(out.iterdir()):
        is_run = (out / CHECKPOINT).is_file() or (out / "pareto.csv").is_file()
        if not is_run:
            raise ValueError(f"--out {out}: the folder holds files that are not a tuning run; choose another one")
        if not force:
            raise ValueError(f"--out {out} holds a tuning run already: go on with it (vdsiflc tune --resume {out}) "
                             "or replace it (--force)")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def tune(config: str, pop: int, gens: int, seed: int, workers: int | None, dask: str | None, out: Path,
         resume: Path | None = None, force: bool = False) -> list[dict]:
    """A new run into `out` (or the run in `resume`, gone on with). SIGINT and SIGTERM stop the
    workers at once and raise Interrupted; the checkpoint of the last whole generation stays."""
    fmu_dir = DEFAULT_OUT
    build_all(fmu_dir)
    if resume:
        out = Path(resume)
        state = load_checkpoint(out)
        print(f"resuming {out}: {len(state.history)} of {state.generations} generations done", file=sys.stderr)
    else:
        if pop < 4 or gens < 1:
            raise ValueError("--pop must be at least 4 and --gens at least 1")
        cfg = load_config(config)  # checked before the folder is touched
        _fresh_run_folder(out, force)
        state = new_run(cfg, pop, gens, seed)
    c = state.config
    backend = make_backend(c, workers, dask, fmu_dir)
    print(f"NSGA-II on {c.name}: {len(c.variables)} variables ({', '.join(c.names)}), population "
          f"{state.pop_size}, {state.generations} generations, seed {state.seed}, "
          f"{type(backend).__name__} with {backend.workers} worker(s)", file=sys.stderr)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_interrupt) if main_thread else None
    try:
        run(state, backend, out, progress=lambda line: print(line, file=sys.stderr, flush=True))
    except KeyboardInterrupt as exc:
        backend.terminate()  # the workers stop now, whatever they were doing
        signum = exc.args[0] if exc.args and isinstance(exc.args[0], int) else signal.SIGINT
        done = len(state.history)
        where = (f"the checkpoint {out / CHECKPOINT} holds {done} of {state.generations} generations"
                 if done else "no generation was finished, so there is no checkpoint yet")
        raise Interrupted(f"interrupted ({signal.Signals(signum).name}); {where}. "
                          + (f"Go on with: vdsiflc tune --resume {out}" if done else "Start the run again."),
                          signum) from None
    finally:
        backend.close()
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    rows = write_outputs(state, out)
    print(summary(rows, c.names))
    for name in ("pareto.csv", "pareto.png", "hypervolume.csv", "solutions/"):
        print(out / name)
    return rows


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
