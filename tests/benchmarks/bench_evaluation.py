"""Benchmark: what a tuning evaluation costs besides its FMUs, now and at an earlier revision,
in one run.

An evaluation is one 12,000-step run of the 120 s tuning scenario (the `paper` configuration) or
eight of them (`robust`, eight seas), and its metrics. Its time splits into
  - the kernel's: the FMUs' own stepping, through the compiled kernel (cosim/_kernel.c), which
    adds only the copying between them (bench_master.py: the kernel within a few per cent of a
    bare C loop over the same FMUs), and
  - the rest: the reset, start values and initialisation through fmpy, the result's columns,
    the metrics, the candidate's bookkeeping.
Each tree, the working tree and REV (default d1ba9ed, the last commit before issue 36's work;
unpacked by `git archive`, cosim's C extensions compiled as pip compiles them, its own FMUs
built from its own sources), runs in a child process that evaluates the same candidates
serially and reports this thread's CPU time per evaluation, in the kernel and in all; the
children alternate, ROUNDS times each, and the medians are compared.
Usage: python tests/benchmarks/bench_evaluation.py [--rev REV] [--rounds 3] [--n 300]"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BEFORE = "d1ba9ed"
EXTENSIONS = {"cosim/_kernel.c": ["-std=c99", "-O2", "-ffp-contract=off"], "cosim/_csv.c": ["-std=c99", "-O2"],
              "vdsiflc/_metrics.c": ["-std=c99", "-O2", "-ffp-contract=off"]}  # pyproject.toml's, where REV has them


def child(config_name: str, n: int) -> None:
    """In a tree's own process: n candidates evaluated serially; prints the CPU seconds per
    evaluation, in all and in the kernel's calls."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # this script's own: the same for both trees
    from bench_master import KernelClock
    from bench_tuning import candidates

    from vdsiflc.product_fmus import build_all
    from vdsiflc.tuning import backends
    from vdsiflc.tuning.config import load_config

    build_all()
    config = load_config(config_name)
    cands = candidates(config, n + 8)
    backend = backends.serial(config)
    try:
        backend.evaluate(cands[:8])  # warm-up: instances, first runs, caches
        with KernelClock() as clock:
            started = time.thread_time()
            evaluations = backend.evaluate(cands[8:])
            total = time.thread_time() - started
    finally:
        backend.close()
    print(json.dumps({"total": total / n, "kernel": clock.cpu / n,
                      "objectives": [list(e.objectives) for e in evaluations[:5]]}))


def before_tree(rev: str, folder: Path) -> Path:
    """REV's files in folder, with its C extensions compiled as pyproject.toml has pip compile them."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    include, suffix = sysconfig.get_paths()["include"], sysconfig.get_config_var("EXT_SUFFIX")
    for source, flags in EXTENSIONS.items():
        if not (folder / source).is_file():
            continue
        out = folder / source.replace(".c", suffix)
        subprocess.run(["cc", *flags, "-fPIC", "-shared", "-fvisibility=hidden", f"-I{include}", str(folder / source),
                        "-o", str(out)], check=True)
    return folder


def run_child(tree: Path, config: str, n: int) -> dict:
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", config, str(n)], cwd=tree,
                         env={**os.environ, "PYTHONPATH": str(tree)}, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rev", default=BEFORE)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--n", type=int, default=300, help="nominal evaluations per round (robust: n / 8)")
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]))
        return
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": before_tree(args.rev, Path(tmp)), "now": ROOT}
        print(f"one evaluation, serial, CPU time; medians of {args.rounds} alternating rounds "
              f"(before = {args.rev}); load average {os.getloadavg()[0]:.2f}")
        print(f"  {'':16s} {'evaluation':>11s} {'kernel':>9s} {'the rest':>9s} {'rest / kernel':>14s}")
        for config, n in (("paper", args.n), ("robust", max(1, args.n // 8))):
            got: dict[str, list[dict]] = {k: [] for k in trees}
            for _ in range(args.rounds):
                for label, tree in trees.items():
                    got[label].append(run_child(tree, config, n))
            for label, rows in got.items():
                total = statistics.median(r["total"] for r in rows)
                kern = statistics.median(r["kernel"] for r in rows)
                print(f"  {config + ', ' + label:16s} {total * 1e3:8.3f} ms {kern * 1e3:6.3f} ms "
                      f"{(total - kern) * 1e3:6.3f} ms {(total - kern) / kern:13.1%}")
            b, a = (statistics.median(r["total"] for r in got[k]) for k in ("before", "now"))
            print(f"  {config}: an evaluation before / now {b / a:.2f}x")


if __name__ == "__main__":
    main()
