"""The controller's Grunwald-Letnikov sum (fmu_src/controller/gl_sum.h and gl_tail.h,
docs/performance.md): its implementations give the same bits (plain C, SSE2, AVX; the plain C
one also on aarch64 under qemu), the tail's exponentials miss no weight by more than 1e-16 for
any order and window (tests/c/gl_tail_check.c, with the same coefficients on aarch64), and over
the paper mission the FMU's fractional derivative is the exactly rounded GL sum of its own error
history to within the bound of docs/performance.md, and 1e-12 of its largest value."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest
from c_harness import C_DIR

from cosim.simulation import Simulation
from vdsiflc.depth_loop import depth_loop_system
from vdsiflc.fmu.builder import AARCH64_CC, aarch64_compiler
from vdsiflc.paths import FMU_SRC

FLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
SYSROOT = "/usr/aarch64-linux-gnu"


def _check(cc: str, tmp_path, run_prefix: list[str], program: str = "gl_sum_check") -> str:
    exe = tmp_path / f"{program}_{os.path.basename(cc)}"
    includes = [f"-I{FMU_SRC / 'controller'}", f"-I{FMU_SRC / 'fmi'}"]  # gl_tail.h: model_constants.h
    subprocess.run([cc, *FLAGS, *includes, str(C_DIR / f"{program}.c"), "-lm", "-o", str(exe)],
                   check=True, capture_output=True, text=True)
    done = subprocess.run([*run_prefix, str(exe)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_every_implementation_gives_the_same_bits_within_the_bound(tmp_path):
    out = _check(os.environ.get("CC", "cc"), tmp_path, [])
    assert "0 failures" in out and "c, sse2" in out  # x86-64: the plain C sum and SSE2 (and AVX where present)


@pytest.mark.skipif(not (aarch64_compiler() and shutil.which("qemu-aarch64") and os.path.isdir(SYSROOT)),
                    reason=f"{AARCH64_CC}, qemu-user or libc6-arm64-cross not installed (.ci/run installs them)")
def test_the_plain_sum_on_aarch64_gives_the_same_bits(tmp_path):
    arm = _check(aarch64_compiler(), tmp_path, ["qemu-aarch64", "-L", SYSROOT])
    x86 = _check(os.environ.get("CC", "cc"), tmp_path, [])
    assert "0 failures" in arm
    assert arm.split(";")[1] == x86.split(";")[1]  # the same largest error: the same sums


def test_the_tail_by_exponentials_misses_no_weight(tmp_path):
    out = _check(os.environ.get("CC", "cc"), tmp_path, [], "gl_tail_check")
    assert "0 failures" in out and "N = 144000: 64 states" in out, out


@pytest.mark.slow  # the tail check under qemu: about a minute
@pytest.mark.skipif(not (aarch64_compiler() and shutil.which("qemu-aarch64") and os.path.isdir(SYSROOT)),
                    reason=f"{AARCH64_CC}, qemu-user or libc6-arm64-cross not installed (.ci/run installs them)")
def test_the_tail_has_the_same_coefficients_on_aarch64(tmp_path):
    digest = lambda out: out.split("digest ")[1].split(";")[0]
    arm = _check(aarch64_compiler(), tmp_path, ["qemu-aarch64", "-L", SYSROOT], "gl_tail_check")
    x86 = _check(os.environ.get("CC", "cc"), tmp_path, [], "gl_tail_check")
    assert "0 failures" in arm and digest(arm) == digest(x86)


def _exact_gl(e: np.ndarray, alpha: np.ndarray, n_mem: int, h: float):
    """(h^-alpha sum_j w_j e_{n-j}, h^-alpha sum_j |w_j e_{n-j}|, h^-alpha sum_{j >= 32} |e_{n-j}|)
    per sample, in long double."""
    padded = np.concatenate([np.zeros(n_mem), e])
    windows = np.lib.stride_tricks.sliding_window_view(padded, n_mem + 1)[:, ::-1]  # e_n, e_{n-1}, ...
    exact, scale, mass = (np.zeros(len(e), np.longdouble) for _ in range(3))
    for a in np.unique(alpha):
        w = np.ones(n_mem + 1)
        for j in range(1, n_mem + 1):  # the FMU's recurrence, in doubles
            w[j] = w[j - 1] * (1.0 - (a + 1.0) / j)
        rows = np.flatnonzero(alpha == a)
        for chunk in np.array_split(rows, max(1, len(rows) // 4000)):
            terms = windows[chunk].astype(np.longdouble) * w.astype(np.longdouble)
            exact[chunk] = terms.sum(axis=1) * np.longdouble(h) ** np.longdouble(-a)
            scale[chunk] = np.abs(terms).sum(axis=1) * np.longdouble(h) ** np.longdouble(-a)
            mass[chunk] = np.abs(windows[chunk, 32:]).sum(axis=1) * np.longdouble(h) ** np.longdouble(-a)
    return exact, scale, mass


@pytest.mark.slow  # the paper mission, 144,000 sums of 1001 terms recomputed in long double
def test_over_the_mission_the_derivative_is_the_exact_sum_to_1e_12():
    system = depth_loop_system()
    with Simulation(system, 0.01, record=["controller.e", "controller.alpha", "controller.frac_derivative"]) as sim:
        r = sim.run(1440.0)
    e, alpha, frac = (r[f"controller.{n}"][1:] for n in ("e", "alpha", "frac_derivative"))  # row k: sample k - 1
    assert len(np.unique(alpha)) == 3  # all three orders in use
    exact, scale, mass = _exact_gl(e, alpha, n_mem=1000, h=0.01)
    diff = np.abs(frac.astype(np.longdouble) - exact)
    assert float(diff.max() / np.abs(exact).max()) <= 1e-12
    # the bound of docs/performance.md: the head's and the tail's rounding, and the exponentials'
    # miss of the weights (1e-16 each) times the tail's history, twice over for the states' rounding
    eps = np.finfo(float).eps
    assert np.all(diff <= 18 * eps * scale + 2e-16 * mass + 1e-300)
