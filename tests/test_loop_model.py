"""The Python loop model of the reproduce report's Oustaloup reading (vdsiflc/analysis/loop_model.py):
with the Grunwald-Letnikov derivative it is the FMU loop (1e-12 over the paper mission, VD-SIFLC and
SIFLC-B), and its Oustaloup filter is FOMCON's, checked against s^nu and the closed-form fractional
derivative of a step, and against scipy's simulation of the same zeros and poles."""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.special import rgamma

from vdsiflc.analysis.loop_model import Oustaloup, PlantFMU, oustaloup, run_loop
from vdsiflc.baselines import baseline_of
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.paper import pareto_solution
from vdsiflc.scenario import load_scenario

COLUMNS = ("plant.z", "plant.q", "plant.theta", "controller.u")


@pytest.fixture(scope="module")
def mission_runs(fmus):
    mission, p1 = load_scenario("paper_mission"), pareto_solution(1)
    with DepthLoop(record=["mission.z_ref", "mission.strong", *COLUMNS]) as loop:
        return mission, {"vdsiflc": (p1, loop.run(mission, p1)), "siflc_b": (baseline_of(p1),
                                                                             loop.run(mission, baseline_of(p1)))}


@pytest.mark.parametrize("which", ["vdsiflc", "siflc_b"])
def test_the_model_with_grunwald_letnikov_is_the_fmu_loop(mission_runs, which):
    mission, runs = mission_runs
    params, fmu = runs[which]
    plant = PlantFMU()
    try:
        model = run_loop(plant, mission, runs["vdsiflc"][1], params)
    finally:
        plant.close()
    for c in COLUMNS:
        gap = np.max(np.abs(model[c] - fmu[c])) / np.max(np.abs(fmu[c]))
        assert gap <= 1e-12, (c, gap)
    assert not np.array_equal(model["plant.q"], runs["siflc_b" if which == "vdsiflc" else "vdsiflc"][1]["plant.q"])


def test_oustaloup_filter_is_fomcons():
    """2N + 1 sections; |G(j w)| = w^nu and its phase nu 90 deg within the band's middle decades."""
    nu, band, n = 0.3, (1e-3, 1e3), 5
    a, b, c, d = oustaloup(nu, band, n)
    assert a.shape == (2 * n + 1, 2 * n + 1)
    w = np.logspace(-1, 1, 21)
    _, g = signal.freqresp(signal.StateSpace(a, b, c, d), w)
    np.testing.assert_allclose(np.abs(g), w ** nu, rtol=0.01)
    np.testing.assert_allclose(np.degrees(np.angle(g)), 90 * nu, atol=0.5)
    # the same filter from its zeros and poles directly (FOMCON's oustafod formula), by scipy
    k = np.arange(-n, n + 1)
    zeros = -band[0] * (band[1] / band[0]) ** ((k + n + 0.5 * (1 - nu)) / (2 * n + 1))
    poles = -band[0] * (band[1] / band[0]) ** ((k + n + 0.5 * (1 + nu)) / (2 * n + 1))
    _, g_zpk = signal.freqresp(signal.ZerosPolesGain(zeros, poles, band[1] ** nu), w)
    np.testing.assert_allclose(g, g_zpk, rtol=1e-9)


@pytest.mark.parametrize("alpha", [0.5, 1.3])
def test_oustaloup_derivative_of_a_step(alpha):
    """D^alpha of a unit step is t^-alpha / Gamma(1 - alpha); the filter is exact only inside its
    band, so 1 s to 10 s (1 rad/s to 0.1 rad/s) is held to 3 %. Integer order 1 is the backward
    difference."""
    h = 0.01
    d = Oustaloup([alpha, 1.0], h)
    t = h * np.arange(1001)
    out = np.array([d.sample(1.0, 0) for _ in t])
    mask = t >= 1.0
    np.testing.assert_allclose(out[mask], t[mask] ** -alpha * rgamma(1 - alpha), rtol=0.03)
    d1 = Oustaloup([1.0], h)
    x = np.sin(t)
    np.testing.assert_array_equal([d1.sample(v, 0) for v in x], np.diff(np.r_[0.0, x]) / h)
    assert math.isfinite(out[0])
