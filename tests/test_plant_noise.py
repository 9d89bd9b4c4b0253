"""The plant's noise samples without libm's sincos (fmu_src/plant/plant.c, sincos_turn): the sine and
cosine of 2 pi u2 from the generator's bits, reduced exactly, against libm's sincos of the rounded
angle that the Box-Muller pair used before, and the sea they make against the old sea
(tests/c/plant_noise_check.c: the model's own transitions driven by either, from one seed)."""

from __future__ import annotations

import os
import subprocess

import numpy as np
from c_harness import C_DIR, fmu_sources
from scipy.signal import welch

from vdsiflc.fmu.builder import fmi_headers_dir

ANGLES = 2_000_000
CELLS = 1 << 20  # 5243 s of sea at h_int = 5 ms, about 650 correlation times of the wave filters
H_INT = 0.005


def run_check(fmu, tmp_path):
    sources = fmu_sources(fmu, tmp_path / "fmu")
    exe = tmp_path / "plant_noise_check"
    cc = os.environ.get("CC", "cc")
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", f"-I{sources}",
                    f"-I{fmi_headers_dir()}", str(C_DIR / "plant_noise_check.c"),
                    *(str(sources / name) for name in ("model_interface.c", "wrapper_core.c", "fmu_state.c")),
                    "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    out = tmp_path / "sea.bin"
    lines = subprocess.run([str(exe), str(ANGLES), str(CELLS), str(out)], check=True, capture_output=True,
                           text=True).stdout.split("\n")
    fields = {line.split()[0]: [float(x) for x in line.split()[1:]] for line in lines if line}
    return fields, np.fromfile(out).reshape(-1, 4)


def test_the_noise_and_the_sea_are_the_old_ones_to_rounding(fmus, tmp_path):
    fields, sea = run_check(fmus["vdsiflc_plant"], tmp_path)
    max_libm, max_ulp = fields["sincos"]
    # libm's sincos of the rounded angle 2 pi u is off by half a unit of the angle (4.4e-16 near
    # 2 pi) and by 2 pi's own rounding (2.4e-16); sincos_turn is within 1.7 units of the exact value
    assert max_libm < 1e-15
    assert max_ulp < 1.7
    assert fields["sea"][0] < 1e-13
    for old, new in ((sea[:, 0], sea[:, 2]), (sea[:, 1], sea[:, 3])):  # d_wave, d_strong
        assert np.abs(new - old).max() < 1e-13 * old.std()
        assert abs(new.var() / old.var() - 1.0) < 1e-13
        f, s_old = welch(old, fs=1.0 / H_INT, nperseg=8192)
        _, s_new = welch(new, fs=1.0 / H_INT, nperseg=8192)
        assert np.abs(s_new - s_old).max() < 1e-13 * s_old.max()
        assert abs(2 * np.pi * f[s_old.argmax()] - 1.2) < 0.05  # the filters' peak, w0 = 1.2 rad/s
