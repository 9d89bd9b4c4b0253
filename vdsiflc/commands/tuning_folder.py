"""A tuning run in its folder, as `vdsiflc tune` and `vdsiflc reproduce` make one.

The run folder is written in place (a checkpoint after every generation, or as often as it
costs at most 5 % of the run; the outputs at the end), so it carries cosim.base.result_folders'
marker from the start, naming every file the run writes before it is written: --force replaces
a previous run by removing only those, and a folder holding anything else is refused. Nothing
is created until every setting has been checked and the workers are up; a run interrupted
before its first generation leaves no folder.

The outputs: pareto.csv (the columns of the paper's Table 5), pareto.png, hypervolume.csv and
.png, failures.csv, and solutions/solution_NN.ssv, one full controller parameter set per Pareto
solution (what `vdsiflc simulate --params` takes)."""

from __future__ import annotations

import csv
import shutil
import tempfile
from pathlib import Path

from cosim.base.interrupts import Interrupted, interrupt_signal, interrupt_text, terminate_as_interrupt
from cosim.base.refusal import Refusal
from cosim.base.result_folders import check_replaceable, listed, register, remove_written, replaced, write_marker
from cosim.ssp import write_ssv
from vdsiflc.depth_loop import default_parameters
from vdsiflc.plots import front_figure, hypervolume_figure
from vdsiflc.product_fmus import DEFAULT_OUT, build_all
from vdsiflc.tuning import checkpoint
from vdsiflc.tuning.backends import make_backend
from vdsiflc.tuning.config import load_config
from vdsiflc.tuning.nsga2 import CHECKPOINT, Checkpoints, RunState, load_checkpoint, new_run, run
from vdsiflc.tuning.pareto import columns, pareto_rows

WRITER = "vdsiflc tune"
MAX_SEED = 2**32 - 1  # numpy's seeds


def _check_settings(pop: int, gens: int, seed: int) -> None:
    if pop < 4:
        raise Refusal(f"--pop {pop}: NSGA-II needs a population of at least 4")
    if gens < 1:
        raise Refusal(f"--gens {gens}: at least one generation is needed")
    if not 0 <= seed <= MAX_SEED:
        raise Refusal(f"--seed {seed}: a seed is a whole number from 0 to {MAX_SEED}")


def _check_run_folder(out: Path, force: bool) -> None:
    """out may take a new run: missing or empty, or (with force) an earlier run and nothing else."""
    if check_replaceable(out, WRITER) and not force:
        raise Refusal(f"--out {out} holds a tuning run already: go on with it (vdsiflc tune --resume {out}) "
                         "or replace it (--force)")


def run_in_folder(config: str, pop: int, gens: int, seed: int, workers: int | None, dask: str | None, out: Path,
                  resume: Path | None = None, force: bool = False, progress=lambda line: None) -> RunState:
    """A new run into `out` (or the run in `resume`, gone on with), its outputs written. SIGINT and
    SIGTERM stop the workers at once and raise Interrupted; the checkpoint of the last whole
    generation stays."""
    fmu_dir = DEFAULT_OUT
    out = Path(resume) if resume else out
    checkpoint.sweep_partial(out)  # a run killed while saving left its partial file
    if resume:
        if not check_replaceable(out, WRITER, "--resume"):
            raise Refusal(f"--resume {out}: no tuning run there")
        state = load_checkpoint(out)  # refused here, before any worker starts, if it is not whole
        progress(f"resuming {out}: {len(state.history)} of {state.generations} generations done")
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
            _run(state, backend, out, progress)
        finally:
            backend.close()
    except BaseException:
        if created and not state.history:  # nothing of this run to keep
            remove_written(out, WRITER)
        raise
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    write_outputs(state, out)
    return state


def _run(state, backend, out: Path, progress) -> None:
    c = state.config
    progress(f"NSGA-II on {c.name}: {len(c.variables)} variables ({', '.join(c.names)}), population "
             f"{state.pop_size}, {state.generations} generations, seed {state.seed}, "
             f"{backend.name} with {backend.workers} worker(s)")
    checkpoints = Checkpoints(out)
    checkpoints.saved = len(state.history)  # a resumed run's checkpoint holds what it resumed from
    try:
        with terminate_as_interrupt():
            run(state, backend, after_generation=checkpoints, progress=progress)
    except KeyboardInterrupt as exc:
        backend.terminate()  # the workers stop now, whatever they were doing
        checkpoints.finish(raise_failure=False)  # a save under way ends (in well under a second)
        signum = interrupt_signal(exc)
        done = checkpoints.saved
        where = (f"the checkpoint {out / CHECKPOINT} holds {done} of {state.generations} generations"
                 if done else "no generation was finished, so there is no checkpoint yet")
        raise Interrupted(f"{interrupt_text(exc)}; {where}. "
                          + (f"Go on with: vdsiflc tune --resume {out}" if done else "Start the run again."),
                          signum) from None
    finally:
        checkpoints.finish(raise_failure=False)  # no thread writes into the folder after the run


def write_outputs(state: RunState, out: Path) -> list[dict]:
    """The outputs of the run in `out`, each registered in the folder's marker (cosim.base.result_folders)
    before it is written; the .ssv files of an earlier front that are no longer on it are
    removed (only those the marker lists)."""
    rows = pareto_rows(state)
    ssv = [f"solutions/solution_{row['#']:02d}.ssv" for row in rows]
    earlier = {f for f in listed(out) if f.startswith("solutions/solution_")}
    register(out, "pareto.csv", "hypervolume.csv", "failures.csv", "pareto.png", "hypervolume.png", *ssv)
    _write_csv(out / "pareto.csv", columns(state), rows)
    _write_csv(out / "hypervolume.csv", list(state.history[0]) if state.history else ["generation"], state.history)
    _write_csv(out / "failures.csv", ["generation", "reason", *state.config.names], state.failures)
    solutions = out / "solutions"
    solutions.mkdir(exist_ok=True)
    for old in earlier - set(ssv):
        (out / old).unlink(missing_ok=True)
    base = {**default_parameters(), **state.config.fixed}
    for row in rows:
        values = {**base, **{n: row[n] for n in state.config.names}}
        write_ssv(solutions / f"solution_{row['#']:02d}.ssv", values, name=f"pareto_{row['#']:02d}",
                  description=(f"{state.config.name} tuning, Pareto solution {row['#']}: t_s = {row['t_s']:.4g} s, "
                               f"ITAE = e^{row['log_ITAE']:.4f}, |q|_max = {row['q_max']:.4g} rad/s"))
    front_figure(rows, out / "pareto.png")
    hypervolume_figure(state.history, out / "hypervolume.png")
    return rows


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    with replaced(path) as tmp, open(tmp, "w", newline="") as f:  # a complete file or the old one
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
