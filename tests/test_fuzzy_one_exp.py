"""The controller's fuzzy output and fractional distance with one exp for both end sets and
products for the divisions by 3, by sqrt(1 + k^2) and by d_range (fmu_src/controller/controller.c,
docs/performance.md): not the literal formula's bits, so over the paper mission each sample's y_flc
is held to the exact fuzzy output (long double) of the FMU's own d_fd, and d_fd to the exact
(frac + k e) / sqrt(1 + k^2) of its own frac and e. The bounds are those of the literal formula
in doubles (a unit of y's last place, plus the rounding of xi times the slope of the end sets)."""

from __future__ import annotations

import numpy as np

from cosim.simulation import Simulation
from vdsiflc.declarations.controller import CONTROLLER
from vdsiflc.depth_loop import depth_loop_system

L = np.longdouble
EPS = np.finfo(float).eps


def _exact_fuzzy(xi: np.ndarray) -> np.ndarray:
    """docs/models.md 2.3 in long double: two sigmoid end sets, five triangles, singletons (i - 3) / 3."""
    slope = L(27.6)
    mu = [1 / (1 + np.exp(slope * (xi + L(5) / 6)))]
    mu += [np.maximum(L(0), 1 - 3 * np.abs(xi - L(i - 3) / 3)) for i in range(1, 6)]
    mu += [1 / (1 + np.exp(-slope * (xi - L(5) / 6)))]
    return sum(m * L(i - 3) / 3 for i, m in enumerate(mu)) / sum(mu)


def test_over_the_mission_the_fuzzy_output_is_the_exact_one_to_its_last_place():
    names = ("d_fd", "y_flc", "frac_derivative", "e")
    with Simulation(depth_loop_system(), 0.01, record=[f"controller.{n}" for n in names]) as sim:
        r = sim.run(1440.0)
    d, y, frac, e = (r[f"controller.{n}"][1:].astype(L) for n in names)  # row k: sample k - 1
    d_range, k = L(CONTROLLER.variable("d_range").start), L(CONTROLLER.variable("k").start)
    xi = d / d_range
    assert float(np.abs(xi).max()) > 10 and float(np.abs(xi).min()) < 1e-3  # the end sets and the middle in use
    diff = np.abs(y - _exact_fuzzy(xi))
    assert float(diff.max()) <= 2 * EPS  # y is in [-1, 1]: two units of its last place at most
    assert np.all(diff <= EPS * (1 + 30 * np.abs(xi)))  # and less where xi is small
    exact_d = (frac + k * e) / np.sqrt(1 + k * k)
    assert np.all(np.abs(d - exact_d) <= 3 * EPS * (np.abs(frac) + k * np.abs(e)) + 1e-300)
