"""Benchmark: the plant's cost per communication step against the floor of its arithmetic, in one run.

  - the FMU: ns per fmi2SetReal + fmi2DoStep of 0.01 s (tests/c/fmu_binary_timing.c, as
    bench_fmu_floor.py times it), now and with the plant.c of REV, in turn, medians;
  - its parts, each in a loop of its own, compiled with the builder's flags from the FMU's own
    sources (plant.c included, its static functions in reach), at the defaults (h_int = 5 ms: two
    noise cells a step, no servo, no current):
      step      model_do_step alone (no wrapper), a ramped u;
      products  two internal steps' products (step_fixed) chained through the state, as a step's are;
      free      the same two products on states that do not depend on each other (throughput);
      flops     70 multiplications and 70 additions in 10 chains of 7 (the products' count), in registers;
      rng       the generator's four outputs of a step (two cells);
      logsqrt   two sqrt(-2 log u1);
      sincos    two libm sincos of random angles 2 pi u2 (what the Box-Muller pair used before);
      turn      two sincos_turn (what it uses now, if plant.c has it);
      normal    two normal_pair, as draw_cell calls it.
Usage: python tests/benchmarks/bench_plant_floor.py [--rev REV] [--rounds N]"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from bench_fmu_floor import _args, _before, _timing_exe  # noqa: E402

from vdsiflc.fmu.builder import CFLAGS  # noqa: E402
from vdsiflc.product_fmus import build_all  # noqa: E402

PARTS_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "plant.c"
void core_apply_start_values(ModelVariables *v);
static void quiet(void *c, ModelStatus s, int k, const char *f, ...) { (void)c, (void)s, (void)k, (void)f; }
static void *zeroed(void *c, size_t n, size_t s) { (void)c; return calloc(n, s); }
static void release(void *c, void *p) { (void)c; free(p); }
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
volatile double sink;
int main(int argc, char **argv) {
    Host host = { NULL, quiet, zeroed, release };
    ModelState *m = model_new(&host);
    ModelVariables v;
    core_apply_start_values(&v);
    v.strong = 1.0;
    const Experiment x = { 0.0, 0.0, 0 };
    if (!m || model_initialize(m, &v, &x) != MODEL_OK) return 1;
    const Transition *tr = transition(m, &v, 1.0, v.h_int);
    if (!tr->fixed) return 1;
    const long n = 200000;
    double free_x[8][NX] = { { 0 } }, c[140];
    for (int i = 0; i < 140; i++) c[i] = 1.0 + i * 1e-3;
    (void)argc;
    for (int round = 0; round < atoi(argv[1]); round++) {
        double t[12], acc = 0.0;
        uint64_t s[RNG_WORDS];
        seed_rng(s, (uint64_t)round + 1);
        t[0] = now();
        for (long i = 0; i < n; i++) { v.u = 20.0 * (double)i / (double)n; model_do_step(m, &v, 0.0, 0.01); }
        t[1] = now();
        for (long i = 0; i < n; i++) {
            step_fixed(tr->e, m->x, 0.1, m->noise[0], m->noise[1], 0);
            step_fixed(tr->e, m->x, 0.1, m->noise[1], m->noise[0], 0);
        }
        t[2] = now();
        for (long i = 0; i < n; i++) {
            double *a = free_x[i & 7], *b = free_x[(i + 4) & 7];
            a[0] = b[3] = (double)i; /* a fresh state: no chain from one pair to the next */
            step_fixed(tr->e, a, 0.1, 0.2, 0.3, 0);
            step_fixed(tr->e, b, 0.1, 0.2, 0.3, 0);
        }
        t[3] = now();
        for (long i = 0; i < n; i++) { /* 70 products and 70 sums in 10 chains of 7, in registers */
            double p0 = (double)i, p1 = p0 + 1, p2 = p0 + 2, p3 = p0 + 3, p4 = p0 + 4, p5 = p0 + 5, p6 = p0 + 6,
                   p7 = p0 + 7, p8 = p0 + 8, p9 = p0 + 9;
            for (int j = 0; j < 7; j++) {
                const double *m = c + 20 * j % 120;
                p0 = p0 * m[0] + m[10], p1 = p1 * m[1] + m[11], p2 = p2 * m[2] + m[12], p3 = p3 * m[3] + m[13];
                p4 = p4 * m[4] + m[14], p5 = p5 * m[5] + m[15], p6 = p6 * m[6] + m[16], p7 = p7 * m[7] + m[17];
                p8 = p8 * m[8] + m[18], p9 = p9 * m[9] + m[19];
            }
            acc += ((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7)) + (p8 + p9);
        }
        t[4] = now();
        for (long i = 0; i < n; i++)
            acc += (double)(xoshiro256ss(s) ^ xoshiro256ss(s) ^ xoshiro256ss(s) ^ xoshiro256ss(s));
        t[5] = now();
        for (long i = 0; i < n; i++)
            for (int k = 0; k < 2; k++) acc += sqrt(-2.0 * log(((xoshiro256ss(s) >> 11) + 1) * 0x1.0p-53));
        t[6] = now();
        for (long i = 0; i < n; i++)
            for (int k = 0; k < 2; k++) {
                double a = 6.283185307179586476925286766559 * ((xoshiro256ss(s) >> 11) * 0x1.0p-53);
                acc += sin(a) * cos(a);
            }
        t[7] = now();
#ifdef HAVE_TURN
        for (long i = 0; i < n; i++)
            for (int k = 0; k < 2; k++) {
                double a, b;
                sincos_turn(xoshiro256ss(s) >> 11, &a, &b);
                acc += a * b;
            }
#endif
        t[8] = now();
        for (long i = 0; i < n; i++)
            for (int k = 0; k < 2; k++) {
                double a, b;
                normal_pair(s, &a, &b);
                acc += a * b;
            }
        t[9] = now();
        sink = acc + m->x[X_Z] + free_x[3][X_Z];
        for (int k = 0; k < 9; k++) printf("%.2f ", (t[k + 1] - t[k]) / n);
        printf("\n");
    }
    return 0;
}
"""
PARTS = ("step", "products", "free", "flops", "rng", "logsqrt", "sincos", "turn", "normal")


def _parts(fmu: Path, tmp: Path, rounds: int) -> dict[str, float]:
    root = Path(extract(str(fmu), str(tmp / "parts" / "fmu")))
    sources = root / "sources"
    (tmp / "parts.c").write_text(PARTS_C)
    exe = tmp / "parts_exe"
    turn = ["-DHAVE_TURN"] if "sincos_turn" in (sources / "plant.c").read_text() else []
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC", "-fvisibility=hidden", "-Werror")]
    subprocess.run(["cc", *flags, "-Wno-unused-function", *turn, f"-I{sources}", str(tmp / "parts.c"),
                    *(str(sources / f) for f in ("model_interface.c", "wrapper_core.c", "fmu_state.c")), "-lm",
                    "-o", str(exe)], check=True)
    rows = [line.split() for line in subprocess.run([str(exe), str(rounds)], check=True, capture_output=True,
                                                    text=True).stdout.splitlines()]
    return {name: statistics.median(float(r[i]) for r in rows) for i, name in enumerate(PARTS)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rev", default="d1ba9ed")
    p.add_argument("--rounds", type=int, default=11)
    args = p.parse_args()
    fmus = build_all()
    ident = "vdsiflc_plant"
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        exe, md = _timing_exe(tmp), read_model_description(str(fmus[ident]))
        now = Path(extract(str(fmus[ident]), str(tmp / "now" / f"{ident}.fmu")))
        runs = [*_args(_before(fmus[ident], args.rev, tmp), md), "--", *_args(now, md)]
        out = subprocess.run([str(exe), "200000", "0.01", str(args.rounds), *runs], check=True, capture_output=True,
                             text=True).stdout.split()
        times: dict[int, list[float]] = {0: [], 1: []}
        for index, ns in zip(out[::2], out[1::2], strict=False):
            times[int(index)].append(float(ns))
        parts = _parts(fmus[ident], tmp, args.rounds)
    before, after = statistics.median(times[0]), statistics.median(times[1])
    print(f"plant FMU, ns per fmi2SetReal + fmi2DoStep (0.01 s), median of {args.rounds} rounds: "
          f"before ({args.rev}) {before:.1f}, now {after:.1f}, before/now {before / after:.2f}x")
    print("its parts, ns per communication step (two noise cells), medians:")
    for name in PARTS:
        print(f"  {name:9s} {parts[name]:7.2f}")
    print(f"  the wrapper's share (FMU now - step): {after - parts['step']:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
