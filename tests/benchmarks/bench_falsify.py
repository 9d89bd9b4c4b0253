"""Benchmark: `cosim falsify`'s optimizers (cosim.verify.falsify.OPTIMIZERS) on the UUV depth
loop, each with the same budget and the same seeds, runs to the first violation side by side.

The loop is the `vdsiflc export` folder's uuv_depth_loop.ssp (built here in a temporary folder),
run for 120 s (~30 ms a run) with the first internal-wave window moved inside the run (60 to
100 s) so that the whole sea state counts. The requirement is the acceptance plan's
SETTLE-DEGRADED (uuv_depth_acceptance.toml: within 1.5 m of the ordered depth 45 s after the
step, for the rest of the run), without its case globs. Three searches:

  - VIOLATING: the sea (plant.sigma_w 0.2-1.5, plant.sigma_w_strong 2.5-10, plant.seed 1-1000)
    and a depth-sensor bias on controller.z (value -1 to 1 m, from 0 to 100 s): violations
    exist but are few (1.7 % of 600 uniform draws);
  - RARE: the same with the bias within -0.9 to 0.9 m (0.7 % of 1000 uniform draws);
  - CLEAN: a calmer sea and a smaller bias, where the requirement holds: each optimizer reports
    its smallest margin and that it found no violation.

Per optimizer and violating search: the run at which each seed's search first found a
violation ('-': none within the budget), the median over the seeds (a seed without a violation
counts as budget + 1; the median is then given as '>budget' when it is one), the mean (with
the same count), how many seeds found one, the runs made (to the end of each violation's
batch) and the time.

Usage: python tests/benchmarks/bench_falsify.py [--budget N] [--seeds N] [--clean-budget N]
                                                [--optimizers a,b,...] [--workers N]"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.verify.falsify import OPTIMIZERS, falsify
from cosim.verify.falsify_cli import read

PLAN = """system = "uuv_depth_loop.ssp"
stop_time = 120.0
step = 0.01
[start]
"plant.waves" = true
"mission.window_start[1]" = 60.0
"mission.window_end[1]" = 100.0
[search]
"plant.sigma_w" = {sigma_w}
"plant.sigma_w_strong" = {strong}
"plant.seed" = [1, 1000]
[[search.fault]]
variable = "controller.z"
kind = "bias"
value = {bias}
start = [0.0, 100.0]
[[requirement]]
id = "SETTLE-DEGRADED"
text = "the depth is within 1.5 m of the ordered depth 45 s after the step"
kind = "settle"
signal = "plant.z"
reference = "mission.z_ref"
band = 1.5
within = 45.0
hold = 155.0
"""
VIOLATING = {"sigma_w": [0.2, 1.5], "strong": [2.5, 10.0], "bias": [-1.0, 1.0]}
RARE = {**VIOLATING, "bias": [-0.9, 0.9]}
CLEAN = {"sigma_w": [0.2, 0.8], "strong": [2.5, 5.0], "bias": [-0.3, 0.3]}


def export(folder: Path) -> None:
    subprocess.run([sys.executable, "-m", "vdsiflc.cli", "export", "--out", str(folder)], check=True,
                   capture_output=True)


def one(path: Path, optimizer: str, seed: int, budget: int, workers: int) -> tuple:
    plan, space = read(path)
    started = time.perf_counter()
    s = falsify(plan, space, "SETTLE-DEGRADED", budget, seed, optimizer, workers)
    v = s.first_violation
    return (None if v is None else v.number), s.best.margin, len(s.trials), time.perf_counter() - started


def compare(path: Path, optimizers: list[str], seeds: range, budget: int, workers: int) -> None:
    print(f"\n{path.stem.upper()} search, budget {budget} runs, seeds {seeds.start}..{seeds.stop - 1}: the run of the "
          "first violation per seed")
    width = 4 * len(seeds)
    print(f"{'optimizer':<12} {'per seed':<{width}} {'median':>7} {'mean':>6} {'found':>6} {'runs made':>9} "
          f"{'time':>7}")
    for name in optimizers:
        found = [one(path, name, seed, budget, workers) for seed in seeds]
        firsts = [f[0] for f in found]
        counted = [budget + 1 if f is None else f for f in firsts]
        median = statistics.median(counted)
        shown = f">{budget}" if median > budget else f"{median:g}"
        mean = ("> " if None in firsts else "") + f"{statistics.mean(counted):.0f}"
        per_seed = " ".join("-" if f is None else str(f) for f in firsts)
        hits = f"{sum(f is not None for f in firsts)}/{len(firsts)}"
        print(f"{name:<12} {per_seed:<{width}} {shown:>7} {mean:>6} {hits:>6} {sum(f[2] for f in found):>9} "
              f"{sum(f[3] for f in found):>6.1f}s", flush=True)


def clean(path: Path, optimizers: list[str], seed: int, budget: int, workers: int) -> None:
    print(f"\nCLEAN search, budget {budget} runs, seed {seed}: the smallest margin found")
    for name in optimizers:
        first, margin, runs, seconds = one(path, name, seed, budget, workers)
        outcome = "no violation found" if first is None else f"a violation at run {first}"
        print(f"{name:<12} {outcome}: the smallest margin {margin:.4g} in {runs} runs ({seconds:.1f} s)", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", type=int, default=400)
    p.add_argument("--seeds", type=int, default=21)
    p.add_argument("--clean-budget", type=int, default=100)
    p.add_argument("--optimizers", default=",".join(OPTIMIZERS))
    p.add_argument("--workers", type=int, default=1)
    args = p.parse_args()
    optimizers = args.optimizers.split(",")
    with tempfile.TemporaryDirectory(prefix="bench-falsify-") as tmp:
        folder = Path(tmp) / "export"
        export(folder)
        for name, ranges in (("violating", VIOLATING), ("rare", RARE), ("clean", CLEAN)):
            (folder / f"{name}.toml").write_text(PLAN.format(**ranges))
        for name in ("violating", "rare"):
            compare(folder / f"{name}.toml", optimizers, range(1, args.seeds + 1), args.budget, args.workers)
        clean(folder / "clean.toml", optimizers, 1, args.clean_budget, args.workers)


if __name__ == "__main__":
    main()
