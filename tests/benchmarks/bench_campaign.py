"""Benchmark: a campaign at scale. `cosim verify` over COUNT random seas (plant.seed drawn,
sigma_w uniform in the tuning range) of the depth loop, STOP s each, with a statistical settle
requirement, on --workers 2 (and --dask local with --dask): the wall time, the estimate printed
before the run, and the peak resident memory of the whole process tree (sampled every 0.2 s;
the target: under 500 MB, whatever the count). A small campaign first shows that the peak does
not grow with the count.

Usage: python tests/benchmarks/bench_campaign.py [--count 10000] [--stop 120] [--dask]"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from process_tools import peak_tree_rss  # noqa: E402

PLAN = """
system = "uuv_depth_loop.ssp"
stop_time = {stop}
step = 0.01
[start]
"plant.waves" = true
[random]
count = {count}
seed = 1
"plant.seed" = "integers"
"plant.sigma_w" = {{ uniform = [0.2, 1.5] }}

[[requirement]]
id = "SETTLE-P"
text = "settles to 2 % of the first step within 45 s, in 95 % of seas"
kind = "settle"
signal = "plant.z"
reference = "mission.z_ref"
band_rel = 0.02
within = 45.0
window = [0.0, {stop}]
probability = 0.95
confidence = 0.95
"""


def _campaign(folder: Path, count: int, stop: float, where: list[str]) -> tuple[float, float, str]:
    plan = folder / f"campaign_{count}.toml"
    plan.write_text(PLAN.format(count=count, stop=stop))
    started = time.perf_counter()
    peak, done = peak_tree_rss([sys.executable, "-m", "cosim", "verify", str(plan), "--out",
                                str(folder / f"out_{count}"), "--results", "none", "--max-time", "10h", *where],
                               every=0.2)
    wall = time.perf_counter() - started
    if done.returncode not in (0, 1):
        raise SystemExit(done.stderr)
    first = done.stderr.splitlines()[0]
    estimate = re.search(r"about ([^(]+) \(", first)[1].strip()
    verdict = next(line for line in done.stdout.splitlines() if line.startswith("SETTLE-P"))
    return wall, peak / 2**20, f"{estimate} | {verdict}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--count", type=int, default=10000)
    p.add_argument("--stop", type=float, default=120.0)
    p.add_argument("--dask", action="store_true", help="also on a Dask LocalCluster")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        subprocess.run([sys.executable, "-m", "vdsiflc.cli", "export", "--out", str(folder / "export")], check=True,
                       capture_output=True)
        export = folder / "export"
        runs = [("--workers 2", ["--workers", "2"])] + ([("--dask local", ["--dask", "local"])] if args.dask else [])
        print(f"{'runner':14} {'cases':>6} {'wall [s]':>9} {'peak [MB]':>10}  estimate before the run | verdict")
        for label, where in runs:
            for count in (200, args.count):
                wall, peak, said = _campaign(export, count, args.stop, where)
                print(f"{label:14} {count:6d} {wall:9.1f} {peak:10.0f}  {said}")


if __name__ == "__main__":
    main()
