"""Benchmark: the controller's and the plant's cost per communication step, against the same
FMUs at an earlier revision and against the floor of the arithmetic, in one run.

Each FMU binary is loaded with dlopen by tests/c/fmu_binary_timing.c (no project code compiled
in: an importer's view) and stepped alone, 200,000 steps of 0.01 s, the first input ramped;
the binaries of one run are timed in turn, round after round, and the medians compared:
  - now:    the shipped binaries of the working tree (vdsiflc build);
  - before: the same FMUs with every source of fmu_src/ at REV (the model, its headers and the
            wrapper; default: d1ba9ed, before the per-step work on the controller's sample and
            the wrapper; 04a5ef8 is the last commit before the GL sum in lanes and its tail),
            compiled with the builder's flags; only the generated model interface is today's;
  - floor:  the controller's Grunwald-Letnikov sum alone at the defaults (1001 terms), as the FMU
            computes it now (gl_tail.h: 32 terms directly and the rest by 48 exponential states,
            for alpha3 of solution 1), as the direct 16-lane sum it replaces (gl_sum.h), and as a
            plain C dot product with one accumulator (what the same flags make of the naive loop).
Usage: python tests/benchmarks/bench_fmu_floor.py [--rev REV] [--rounds N]
  (--rev 04a5ef8: the comparison of docs/performance.md's first table)"""

from __future__ import annotations

import argparse
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from c_harness import C_DIR  # noqa: E402

from vdsiflc.fmu.builder import CFLAGS, compile_binary, fmi_headers_dir  # noqa: E402
from vdsiflc.product_fmus import build_all  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BEFORE = "d1ba9ed"  # before the controller's per-step work (the sample's arithmetic and the wrapper's path)
MODELS = ("vdsiflc_controller", "vdsiflc_plant")
FLOOR_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "gl_sum.h"
#include "gl_tail.h"
static GlTail tail;
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
static double plain(const double *w, const double *e, size_t n) {
    double s = 0; for (size_t j = 0; j < n; j++) s += w[j] * e[j]; return s;
}
int main(int argc, char **argv) {
    size_t n = (size_t)atol(argv[1]), padded = (n + GL_LANES - 1) / GL_LANES * GL_LANES;
    double *w = calloc(padded, sizeof(double)), *e = calloc(2 * padded + 16, sizeof(double));
    for (size_t j = 0; j < n; j++) w[j] = 1.0 / (double)(j + 1);
    for (size_t j = 0; j < 2 * padded; j++) e[j] = (double)(j % 97) / 97.0;
    GlSum sum = gl_sum_choose();
    volatile double sink = 0; const int R = 200000;
    double alpha = 1.0973, *gl = calloc(n, sizeof(double));
    gl[0] = 1.0;
    for (size_t j = 1; j < n; j++) gl[j] = gl[j - 1] * (1.0 - (alpha + 1.0) / (double)j);
    const double *ws[1] = { gl };
    int tailed[1] = { 1 };
    gl_tail_setup(&tail, &alpha, tailed, 1, n - 1, ws);
    if (tail.n == 0) return 1;
    (void)argc, (void)gl_tail_size;
    for (int round = 0; round < atoi(argv[2]); round++) {
        double a = now(); for (int r = 0; r < R; r++) sink += sum(w, e + (r % 1000), padded);
        double b = now(); for (int r = 0; r < R; r++) sink += plain(w, e + (r % 1000), n);
        double c = now();
        for (int r = 0; r < R; r++) {
            sink += sum(gl, e + (r % 1000), GL_HEAD) + tail.step(&tail, tail.s[r & 1], e[r % 1000], e[r % 997],
                                                                 tail.c[0], tail.s[1 - (r & 1)]);
        }
        double d = now(); printf("%.1f %.1f %.1f\n", (b - a) / R, (c - b) / R, (d - c) / R);
    }
    return 0;
}
"""


def _timing_exe(tmp: Path) -> Path:
    exe = tmp / "fmu_binary_timing"
    subprocess.run(["cc", "-std=c99", "-O2", f"-I{fmi_headers_dir()}", str(C_DIR / "fmu_binary_timing.c"), "-ldl",
                    "-o", str(exe)], check=True)
    return exe


def _rev_sources(rev: str) -> dict[str, bytes]:
    """Every file of fmu_src/ at rev, by its name (the FMU's sources/ is flat)."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "fmu_src"], check=True,
                         capture_output=True).stdout
    files: dict[str, bytes] = {}
    with tarfile.open(fileobj=io.BytesIO(tar)) as tf:
        for member in tf.getmembers():
            if member.isfile():
                name = Path(member.name).name
                if name in files:
                    raise SystemExit(f"two files named {name} in fmu_src/ at {rev}")
                files[name] = tf.extractfile(member).read()
    return files


def _before(fmu: Path, old: dict[str, bytes], tmp: Path) -> Path:
    """fmu with every source that fmu_src/ holds at the revision (old) replaced by that revision's
    (the generated model interface stays, and so does variable_info.h, which declares the types of
    its tables: an older one lacks model_fast's), compiled as the builder compiles (linux64)."""
    ident = fmu.stem
    root = Path(extract(str(fmu), str(tmp / "before" / f"{ident}.fmu")))
    for path in (root / "sources").iterdir():
        if path.name in old and path.name != "variable_info.h":
            path.write_bytes(old[path.name])
    c_files = sorted(p.name for p in (root / "sources").glob("*.c"))
    compile_binary(ident, "cc", CFLAGS, root / "sources", c_files, root / "binaries" / "linux64" / f"{ident}.so")
    return root


def _args(fmu_dir: Path, md) -> list[str]:
    inputs = [str(v.valueReference) for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    return [str(fmu_dir), md.guid, ",".join(inputs[:1]) or "-"]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rev", default=BEFORE)
    p.add_argument("--rounds", type=int, default=7)
    args = p.parse_args()
    fmus = build_all()
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        exe, runs, labels, old = _timing_exe(tmp), [], [], _rev_sources(args.rev)
        for ident in MODELS:
            md = read_model_description(str(fmus[ident]))
            now = Path(extract(str(fmus[ident]), str(tmp / "now" / f"{ident}.fmu")))
            for label, folder in (("before", _before(fmus[ident], old, tmp)), ("now", now)):
                runs += [*_args(folder, md), "--"]
                labels.append((ident, label))
        out = subprocess.run([str(exe), "200000", "0.01", str(args.rounds), *runs[:-1]], check=True,
                             capture_output=True, text=True).stdout.split()
        times = {k: [] for k in labels}
        for index, ns in zip(out[::2], out[1::2], strict=False):
            times[labels[int(index)]].append(float(ns))
        floor = tmp / "floor"
        (tmp / "floor.c").write_text(FLOOR_C)
        subprocess.run(["cc", *[f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden")],
                        f"-I{ROOT / 'fmu_src' / 'controller'}", f"-I{ROOT / 'fmu_src' / 'fmi'}", str(tmp / "floor.c"),
                        "-o", str(floor), "-lm"],
                       check=True)
        sums = [line.split() for line in subprocess.run([str(floor), "1001", str(args.rounds)], check=True,
                                                         capture_output=True, text=True).stdout.splitlines()]
    median = {k: statistics.median(v) for k, v in times.items()}
    print(f"ns per fmi2SetReal + fmi2DoStep, median of {args.rounds} rounds of 200,000 steps (before = {args.rev}):")
    for ident in MODELS:
        b, n = median[(ident, "before")], median[(ident, "now")]
        fastest = min(times[(ident, "before")]), min(times[(ident, "now")])  # the least disturbed round of each
        print(f"  {ident:20s} before {b:7.1f}   now {n:7.1f}   before/now {b / n:5.2f}x   "
              f"(fastest rounds {fastest[0]:.1f} / {fastest[1]:.1f})")
    gl, plain, tail = (statistics.median(float(s[i]) for s in sums) for i in range(3))
    step = median[("vdsiflc_controller", "now")]
    print(f"floor: the 1001-term GL sum alone {tail:.1f} ns as the FMU computes it now (32 terms and 48 "
          f"exponential states, gl_tail.h), {gl:.1f} ns as the direct 16-lane sum it replaces (gl_sum.h), "
          f"{plain:.1f} ns as a plain one-accumulator loop; the controller's step is {step:.1f} ns, "
          f"{step - tail:.1f} ns besides its sum")
    return 0


if __name__ == "__main__":
    sys.exit(main())
