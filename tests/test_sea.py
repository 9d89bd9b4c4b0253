"""One sea per seed, whatever the importer's step (docs/fmus.md, Waves): the plant alone, waves
on and the internal wave gated on, a constant command, reaches the same state at every time
two step sequences share, to rounding (1e-12 of each signal's range); where the steps are
multiples of h_int (5 ms) bit for bit. Through cosim at fixed steps, and through a C loop
(tests/c/plant_steps.c) that accumulates its time as t += h, with steps that vary, jitter
by 1e-9 s, or end 1e-9 s short or long."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_harness import C_DIR
from fmpy import extract, read_model_description

from cosim.simulation import Simulation
from cosim.system import System
from vdsiflc.fmu.builder import fmi_headers_dir

SEED, STOP = 5, 13.7  # 13.7 s: a multiple of 0.01 and of 0.0137
SIGNALS = ("z", "q", "d_wave", "d_strong")
REL = 1e-12


def cosim_run(fmus, h: float) -> np.ndarray:
    s = System("plant alone")
    s.add_component("plant", fmus["vdsiflc_plant"], seed=SEED)
    s.add_input("u", "plant.u")
    s.add_input("strong", "plant.strong")
    with Simulation(s, h, record=[f"plant.{n}" for n in SIGNALS]) as sim:
        r = sim.run(STOP, inputs={"u": 0.3, "strong": 1.0})
    return {"time": r["time"], **{n: r[f"plant.{n}"] for n in SIGNALS}}


def at_common_times(a: dict, b: dict) -> tuple[dict, dict]:
    """Both runs at the times they share (within 1e-10 s: t += h drifts by ulps, not more)."""
    ia = np.searchsorted(b["time"], a["time"] - 1e-10)
    ia = np.minimum(ia, len(b["time"]) - 1)
    common = np.abs(b["time"][ia] - a["time"]) < 1e-10
    return ({n: a[n][common] for n in SIGNALS}, {n: b[n][ia[common]] for n in SIGNALS})


def assert_same_sea(a: dict, b: dict, exact: bool = False, least: int = 10) -> None:
    x, y = at_common_times(a, b)
    assert len(x["z"]) >= least
    for n in SIGNALS:
        if exact:
            np.testing.assert_array_equal(x[n], y[n], err_msg=n)
        else:
            np.testing.assert_allclose(x[n], y[n], rtol=0, atol=REL * np.ptp(y[n]), err_msg=n)


@pytest.fixture(scope="module")
def reference(fmus):
    return cosim_run(fmus, 0.01)


@pytest.mark.parametrize("h, exact", [(0.005, True), (0.02, True), (0.05, True), (0.0137, False)])
def test_the_sea_is_the_same_at_every_fixed_step(fmus, reference, h, exact):
    r = cosim_run(fmus, h)
    assert_same_sea(r, reference, exact=exact)


@pytest.fixture(scope="module")
def c_loop(fmus, tmp_path_factory):
    """plant_steps.c built, and a function running it on a list of steps."""
    tmp = tmp_path_factory.mktemp("plant-steps")
    unzipped = Path(extract(str(fmus["vdsiflc_plant"]), str(tmp / "plant")))
    md = read_model_description(str(unzipped))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    exe = tmp / "plant_steps"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers_dir()}",
                    str(C_DIR / "plant_steps.c"), "-ldl", "-o", str(exe)], check=True)
    lib = unzipped / "binaries" / "linux64" / "vdsiflc_plant.so"
    vrs = ",".join(str(vr[n]) for n in ("u", "strong", "seed", *SIGNALS))

    def run(steps: list[float]) -> dict:
        path = tmp / "steps.txt"
        path.write_text("".join(f"{h!r}\n" for h in steps))
        out = subprocess.run([str(exe), str(lib), md.guid, vrs, str(SEED), str(path)], check=True,
                             capture_output=True, text=True).stdout
        bits = np.array([[int(x, 16) for x in line.split()] for line in out.splitlines()], dtype=np.uint64)
        values = bits.view(np.float64)
        return {"time": values[:, 0], **{n: values[:, k + 1] for k, n in enumerate(SIGNALS)}}
    return run


def test_a_c_loop_at_the_same_step_is_cosims_run(c_loop, reference):
    r = c_loop([0.01] * 1370)  # t += 0.01, as such a master keeps its time
    assert_same_sea(r, reference, exact=True, least=1370)


def test_steps_that_vary_meet_the_same_sea(c_loop, reference):
    pattern = [0.0137, 0.0041, 0.0212, 0.003, 0.0099, 0.0481]  # 0.1 s in six uneven steps
    r = c_loop(pattern * 137)
    assert_same_sea(r, reference, least=137)


def test_a_step_that_jitters_by_a_nanosecond_leaves_the_sea_as_it_was(c_loop, reference):
    steps = [0.01] * 1370
    for k in range(50, 1370, 100):  # a step 1e-9 s short, the next 1e-9 s long
        steps[k] -= 1e-9
        steps[k + 1] += 1e-9
    assert_same_sea(c_loop(steps), reference, least=1300)


@pytest.mark.parametrize("change", [-1e-9, 1e-9])
def test_a_last_step_1e_9_s_short_or_long_ends_where_any_other_way_there_ends(c_loop, change):
    """Two step sequences to the same end, 13.7 s +- 1e-9 s: the last step alone, or cut in two
    across a cell boundary."""
    whole = c_loop([0.01] * 1369 + [0.01 + change])
    cut = c_loop([0.01] * 1369 + [0.0025, 0.0075 + change])
    for n in SIGNALS:
        assert whole[n][-1] == pytest.approx(cut[n][-1], rel=0, abs=REL * np.ptp(whole[n]))
    assert whole["time"][-1] == pytest.approx(13.7 + change, abs=1e-12)
