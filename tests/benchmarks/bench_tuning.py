"""Benchmark: candidate evaluations per second, serially and with a pool of one process per
core, with cosim's compiled kernel (the default) and with its Python loop (what the tuning ran
on before the kernel), in one run; optionally (--full) the wall time of a paper-sized NSGA-II
run (population 100, 100 generations: 10,000 evaluations of the 120 s tuning scenario).
Usage: python tests/benchmarks/bench_tuning.py [--n 200] [--full] [--profile]"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import tempfile
import time

import numpy as np

from vdsiflc.fmus import build_all
from vdsiflc.tuning import backends
from vdsiflc.tuning.config import load_config


def candidates(config, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = map(np.array, config.bounds)
    return [dict(zip(config.names, map(float, lo + rng.random(len(lo)) * (hi - lo)))) for _ in range(n)]


_PYTHON_LOOP = {}


def _python_loop_batch(config, cands):
    """A pool worker's batch with the Python loop (the product's pool always runs native)."""
    if "backend" not in _PYTHON_LOOP:
        _PYTHON_LOOP["backend"] = backends.serial(config, kernel="python")
    return _PYTHON_LOOP["backend"].evaluate(cands)


def python_loop_pool_rate(config, cands, workers) -> float:
    import concurrent.futures as cf

    with cf.ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(_python_loop_batch, [config] * workers, [cands[:2]] * workers))  # warm-up
        chunks = [cands[i::4 * workers] for i in range(4 * workers)]
        start = time.perf_counter()
        list(pool.map(_python_loop_batch, [config] * len(chunks), chunks))
        return len(cands) / (time.perf_counter() - start)


def rate(backend, cands) -> float:
    backend.evaluate(cands[:4])  # warm-up: workers build their evaluators
    start = time.perf_counter()
    backend.evaluate(cands)
    return len(cands) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=200, help="candidates per measurement")
    parser.add_argument("--full", action="store_true", help="also time a paper-sized run (several minutes)")
    parser.add_argument("--profile", action="store_true", help="profile serial evaluations")
    args = parser.parse_args()
    build_all()
    config = load_config("paper")
    cands = candidates(config, args.n)
    python_serial = backends.serial(config, kernel="python")
    try:
        python_serial_rate = rate(python_serial, cands)
    finally:
        python_serial.close()
    serial = backends.serial(config)
    try:
        serial_rate = rate(serial, cands)
        if args.profile:
            prof = cProfile.Profile()
            prof.enable()
            serial.evaluate(cands[:50])
            prof.disable()
            pstats.Stats(prof).sort_stats("cumtime").print_stats(12)
    finally:
        serial.close()
    pool = backends.pool(config, os.cpu_count())
    try:
        pool_rate = rate(pool, cands)
    finally:
        pool.close()
    python_pool_rate = python_loop_pool_rate(config, cands, os.cpu_count())
    print(f"evaluations of the 120 s tuning scenario ({args.n} candidates):")
    print(f"  {'':24s} {'Python loop (before)':>22s} {'native kernel':>15s} {'ratio':>6s}")
    print(f"  {'serial':24s} {python_serial_rate:14.1f} eval/s {serial_rate:8.1f} eval/s "
          f"{serial_rate / python_serial_rate:6.2f}")
    print(f"  {f'pool of {os.cpu_count()} processes':24s} {python_pool_rate:14.1f} eval/s {pool_rate:8.1f} eval/s "
          f"{pool_rate / python_pool_rate:6.2f}")
    print(f"  native: {1000 / serial_rate:.1f} ms per evaluation; ratio pool / serial {pool_rate / serial_rate:.2f}")
    print(f"  a 10,000-evaluation run would take about {10000 / pool_rate / 60:.1f} min on the pool")
    if args.full:
        out = tempfile.mkdtemp(prefix="vdsiflc-full-tune-")
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "vdsiflc.cli", "tune", "--pop", "100", "--gens", "100", "--seed", "1",
                        "--out", out], check=True)
        print(f"full run (population 100, 100 generations): {time.perf_counter() - start:.0f} s wall time; "
              f"results in {out}")


if __name__ == "__main__":
    main()
