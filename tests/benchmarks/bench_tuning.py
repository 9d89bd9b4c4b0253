"""Benchmark: candidate evaluations per second, serially and with a pool of one process per
core, with cosim's compiled kernel (the default) and with its Python loop (what the tuning ran
on before the kernel), in one run; then, native, the nominal and the robust configuration
(models/tuning/robust.toml: 8 seas a candidate) serially, on the pool and on a Dask
LocalCluster of one worker per core, with Dask's throughput as a share of the pool's;
optionally (--full) the wall time of a paper-sized NSGA-II run (population 100, 100
generations: 10,000 evaluations of the 120 s tuning scenario).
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

from vdsiflc.product_fmus import build_all
from vdsiflc.tuning import backends
from vdsiflc.tuning.config import load_config


def candidates(config, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = map(np.array, config.bounds)
    return [dict(zip(config.names, map(float, lo + rng.random(len(lo)) * (hi - lo)), strict=True)) for _ in range(n)]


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
    backend.evaluate(cands[:16])  # warm-up: every worker builds its evaluator (4 chunks a worker)
    start = time.perf_counter()
    backend.evaluate(cands)
    return len(cands) / (time.perf_counter() - start)


def backend_rates(n: int) -> None:
    """Nominal and robust candidates per second on each backend (native)."""
    print(f"native, by backend ({n} nominal candidates, {n // 8} robust ones of 8 seas each):")
    print(f"  {'':10s} {'serial':>14s} {f'pool of {os.cpu_count()}':>14s} {f'Dask, {os.cpu_count()} workers':>18s}"
          f" {'Dask / pool':>12s}")
    for name, count in (("paper", n), ("robust", n // 8)):
        config = load_config(name)
        cands = candidates(config, count)
        rates = []
        for make in (lambda c=config: backends.serial(c), lambda c=config: backends.pool(c, os.cpu_count()),
                     lambda c=config: backends.make_backend(c, None, "local", backends.DEFAULT_OUT)):
            backend = make()
            try:
                rates.append(rate(backend, cands))
            finally:
                backend.close()
        seas = 1 if config.seas is None else len(config.seas.seeds)
        print(f"  {name:10s} {rates[0]:8.1f} cand/s {rates[1]:8.1f} cand/s {rates[2]:12.1f} cand/s "
              f"{rates[2] / rates[1]:11.0%}   ({seas} run{'s' if seas > 1 else ''} a candidate: "
              f"{rates[1] * seas:.0f} runs/s on the pool)")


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
    backend_rates(4 * args.n)  # about 3 s a measurement: a map of 200 is too short for Dask's fixed cost per map
    if args.full:
        out = tempfile.mkdtemp(prefix="vdsiflc-full-tune-")
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "vdsiflc.cli", "tune", "--pop", "100", "--gens", "100", "--seed", "1",
                        "--out", out], check=True)
        print(f"full run (population 100, 100 generations): {time.perf_counter() - start:.0f} s wall time; "
              f"results in {out}")


if __name__ == "__main__":
    main()
