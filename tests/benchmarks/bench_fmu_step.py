"""Benchmark: each FMU's own cost per communication step, timed in a C loop compiled with
the FMU's sources/ (-O2, like the shipped binary). Usage: python tests/benchmarks/bench_fmu_step.py"""

import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from c_harness import compile_with_fmu, fmu_sources  # noqa: E402

from vdsiflc.product_fmus import build_all  # noqa: E402

with tempfile.TemporaryDirectory() as tmp:
    for ident, fmu in build_all().items():
        sources = fmu_sources(fmu, Path(tmp) / ident)
        exe = compile_with_fmu("fmu_step_timing.c", sources, Path(tmp) / f"{ident}_timing", ["-O2"])
        for _ in range(3):
            print(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.strip())
