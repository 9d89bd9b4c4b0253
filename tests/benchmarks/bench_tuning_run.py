"""Benchmark: whole robust tuning runs, `vdsiflc tune --config robust`, on the process pool and
on a Dask LocalCluster with as many workers, in one run: wall time, runs per second (a robust
candidate is 8 runs of the 120 s scenario), Dask's rate as a share of the pool's, and what a
million runs would take at each rate. The runs are the command itself, start-up, checkpoints
and the Pareto set included, timed alternately (pool, Dask, pool, ...) so that a slow phase of
the shared host falls on both; each run checks that the two fronts are the same to the bit.
--million runs the real thing instead: population 100, 1,250 generations (1,000,000 runs) on
the pool, once (about half an hour), and prints its wall time and peak memory.
--rev REV times REV's tree against the working tree instead of Dask against the pool, both on the
pool, alternately (REV unpacked and compiled as bench_evaluation.py does, its own FMUs built
first): the speed-up of whole runs in one run, on a host whose speed moves from hour to hour.
Usage: python tests/benchmarks/bench_tuning_run.py [--gens 25] [--rounds 2] [--million | --rev REV]"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VDSIFLC = str(Path(sys.executable).with_name("vdsiflc"))  # the command, installed beside this Python
SEAS = 8  # models/tuning/robust.toml
POP = 100


def tune(out: Path, gens: int, dask: bool, tree: Path | None = None) -> float:
    """Wall seconds of one `vdsiflc tune` run into out (of the working tree, or of `tree`)."""
    command = [VDSIFLC] if tree is None else [sys.executable, "-m", "vdsiflc.cli"]
    cmd = [*command, "tune", "--config", "robust", "--pop", str(POP), "--gens", str(gens),
           "--seed", "1", "--out", str(out), "--force"] + (["--dask", "local"] if dask else [])
    env = os.environ if tree is None else {**os.environ, "PYTHONPATH": str(tree)}
    started = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tree, env=env)
    return time.perf_counter() - started


def steady_rate(out: Path) -> float:
    """Runs per second over the generations after the first (hypervolume.csv's elapsed: the
    generations' own time, without the command's start-up and the first generation's, which
    starts the workers and their FMU instances): what a long run goes at."""
    rows = list(csv.DictReader((out / "hypervolume.csv").open()))
    first, last = rows[0], rows[-1]
    return (int(last["evaluations"]) - int(first["evaluations"])) * SEAS / (float(last["elapsed"]) -
                                                                            float(first["elapsed"]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gens", type=int, default=25)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--million", action="store_true")
    p.add_argument("--rev", help="time this revision's tree against the working tree (both on the pool)")
    args = p.parse_args()
    subprocess.run([VDSIFLC, "build"], check=True, stdout=subprocess.DEVNULL)
    with tempfile.TemporaryDirectory() as tmp:
        if args.million:
            gens = 1_000_000 // (POP * SEAS)
            seconds = tune(Path(tmp) / "million", gens, dask=False)
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
            print(f"a million robust runs (population {POP}, {gens} generations, {SEAS} seas) on the pool of "
                  f"{os.cpu_count()}: {seconds / 60:.1f} min ({1_000_000 / seconds:.0f} runs/s); peak resident "
                  f"{peak:.0f} MB in one process")
            return
        runs = POP * SEAS * args.gens
        trees: dict[str, Path | None] = {"pool": None, "Dask": None}
        if args.rev:
            from bench_evaluation import before_tree

            (Path(tmp) / "rev").mkdir()
            trees = {args.rev: before_tree(args.rev, Path(tmp) / "rev"), "now": None}
            subprocess.run([sys.executable, "-m", "vdsiflc.cli", "build"], check=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, cwd=trees[args.rev], env={**os.environ,
                                                                                "PYTHONPATH": str(trees[args.rev])})
        labels = list(trees)
        times: dict[str, list[float]] = {k: [] for k in labels}
        steady: dict[str, list[float]] = {k: [] for k in labels}
        for r in range(args.rounds):
            for label in (labels if r % 2 == 0 else labels[::-1]):
                out = Path(tmp) / f"{label}-{r}"
                times[label].append(tune(out, args.gens, dask=label == "Dask", tree=trees[label]))
                steady[label].append(steady_rate(out))
                front = (out / "pareto.csv").read_bytes()
                reference = (Path(tmp) / f"{labels[0]}-0" / "pareto.csv")
                if reference.is_file() and front != reference.read_bytes():
                    raise SystemExit(f"{out}: its front differs from the {labels[0]} first run's")
        print(f"robust tuning, population {POP}, {args.gens} generations ({runs} runs), wall time, "
              f"medians of {args.rounds}; load average {os.getloadavg()[0]:.2f}")
        print("  (whole: the command, start-up included; steady: the generations after the first)")
        rates, rates_steady = {}, {}
        for label, ts in times.items():
            t = statistics.median(ts)
            rates[label], rates_steady[label] = runs / t, statistics.median(steady[label])
            print(f"  {label:8s} whole {t:6.1f} s, {rates[label]:4.0f} runs/s; steady "
                  f"{rates_steady[label]:4.0f} runs/s: a million runs {1e6 / rates_steady[label] / 60:4.1f} min"
                  "   (whole runs: "
                  f"{', '.join(f'{x:.1f}' for x in ts)} s)")
        if args.rev:
            print(f"  now / {args.rev}: whole {rates['now'] / rates[args.rev]:.2f}x, steady "
                  f"{rates_steady['now'] / rates_steady[args.rev]:.2f}x the runs a second")
            return
        print(f"  Dask / pool: whole {rates['Dask'] / rates['pool']:.0%}, steady "
              f"{rates_steady['Dask'] / rates_steady['pool']:.0%}")


if __name__ == "__main__":
    main()
