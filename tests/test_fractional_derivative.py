"""The Grunwald-Letnikov derivative of the controller FMU against closed forms (docs/models.md 2.2).

The error signal is made through the inputs: e = ref_now - z. With a fixed order (SIFLC mode,
alpha_siflc = alpha), `frac_derivative` after doStep(t_n) is D^alpha e(t_n)."""

import numpy as np
import pytest
from fmu_driver import run_controller
from scipy.special import binom, rgamma

ALPHAS = [0.3, 0.5, 0.8, 1.0, 1.1, 1.5, 1.9]


def frac(controller_dir, controller_md, alpha, z_ref, z, h, memory=0.0, mode=1, extra=None):
    params = {"mode": mode, "alpha_siflc": alpha, "memory": memory, **(extra or {})}
    r = run_controller(controller_dir, controller_md, z_ref, z, h=h, params=params,
                       outputs=("frac_derivative", "alpha"))
    return r["t"], r["frac_derivative"], r


def step_error(controller_dir, controller_md, alpha, h, T=3.0):
    """e = 1 from t = 0 (a reference step from z_initial = 0 to 1): D = t^-alpha / Gamma(1 - alpha)."""
    n = int(round(T / h)) + 1
    t, d, _ = frac(controller_dir, controller_md, alpha, 1.0, np.zeros(n), h)
    mask = t >= 1.0
    exact = t[mask] ** -alpha * rgamma(1 - alpha)
    return np.max(np.abs(d[mask] - exact))


def ramp_error(controller_dir, controller_md, alpha, h, T=3.0):
    """e = t (no reference step: z_ref = z_initial = 5, z = 5 - t): D = t^(1-alpha) / Gamma(2 - alpha)."""
    n = int(round(T / h)) + 1
    t = h * np.arange(n)
    t, d, _ = frac(controller_dir, controller_md, alpha, 5.0, 5.0 - t, h, extra={"z_initial": 5.0})
    mask = t >= 1.0
    exact = t[mask] ** (1 - alpha) * rgamma(2 - alpha)
    return np.max(np.abs(d[mask] - exact))


@pytest.mark.parametrize("alpha", ALPHAS)
def test_step_matches_closed_form_with_first_order_convergence(controller_dir, controller_md, alpha):
    errs = [step_error(controller_dir, controller_md, alpha, h) for h in (0.01, 0.005, 0.0025)]
    scale = rgamma(1 - alpha)  # size of the exact value at t = 1
    if alpha == 1.0:
        assert max(errs) < 1e-9  # alpha = 1 is the first difference: exact for a constant
        return
    assert errs[0] < 0.02 * max(abs(scale), 0.1)
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.7 < q < 2.3 for q in ratios), (errs, ratios)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_ramp_matches_closed_form_with_first_order_convergence(controller_dir, controller_md, alpha):
    errs = [ramp_error(controller_dir, controller_md, alpha, h) for h in (0.01, 0.005, 0.0025)]
    if alpha == 1.0:
        assert max(errs) < 1e-9
        return
    assert errs[0] < 0.01
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.7 < q < 2.3 for q in ratios), (errs, ratios)


def test_the_step_reverses_sign_for_orders_above_one(controller_dir, controller_md):
    """docs/models.md 2.2: the RL derivative of a step is negative for 1 < alpha < 2 (the 'propeller reversal')."""
    t, d, _ = frac(controller_dir, controller_md, 1.3, 1.0, np.zeros(200), 0.01)
    assert np.all(d[1:] < 0) and d[0] > 0


@pytest.mark.parametrize("alpha", [0.5, 0.8, 1.1, 1.5])
@pytest.mark.parametrize("memory", [0.5, 2.0])
def test_memory_window_error_obeys_the_short_memory_bound(controller_dir, controller_md, alpha, memory):
    """Short-memory principle (Podlubny 1999, 7.3): for |e| <= M the truncation error of a window
    of N samples is at most M h^-alpha |w_N(alpha - 1)| ~ M L^-alpha / |Gamma(1 - alpha)|.
    Tested on a bounded, non-constant signal and on the step, which attains the bound."""
    h, n = 0.01, 600
    t = h * np.arange(n)
    N = int(round(memory / h))
    bound = h ** -alpha * abs(binom(alpha - 1, N))  # |sum_{j>N} w_j(alpha)| = |w_N(alpha - 1)|
    assert bound == pytest.approx(memory ** -alpha * abs(rgamma(1 - alpha)), rel=0.1)

    wave = 5.0 - 3.0 * np.sin(1.3 * t) * np.cos(0.4 * t)  # e = 3 sin cos, |e| <= 3
    _, full, _ = frac(controller_dir, controller_md, alpha, 5.0, wave, h, extra={"z_initial": 5.0})
    _, short, _ = frac(controller_dir, controller_md, alpha, 5.0, wave, h, memory=memory,
                       extra={"z_initial": 5.0})
    diff = np.abs(full - short)
    assert np.all(diff[: N + 1] < 1e-9)  # identical while the window holds the whole history
    assert diff.max() <= 3.0 * bound * (1 + 1e-9)

    # For the step the truncation error has a closed form: the partial sums of the weights,
    # sum_{j=0..m} w_j(alpha) = (-1)^m binom(alpha - 1, m), so the omitted part at sample i
    # is h^-alpha ((-1)^i binom(alpha - 1, i) - (-1)^N binom(alpha - 1, N)); it tends to the bound.
    _, full, _ = frac(controller_dir, controller_md, alpha, 1.0, np.zeros(n), h)
    _, short, _ = frac(controller_dir, controller_md, alpha, 1.0, np.zeros(n), h, memory=memory)
    i = np.arange(N + 1, n)
    partial = lambda m: (-1.0) ** m * binom(alpha - 1, m)
    exact = h ** -alpha * (partial(i) - partial(N))
    np.testing.assert_allclose(full[N + 1:] - short[N + 1:], exact, rtol=1e-7, atol=1e-10)
    assert np.abs(full - short).max() <= bound * (1 + 1e-9)


def test_variable_order_mode_uses_the_same_derivative(controller_dir, controller_md):
    """With alpha1 = alpha2 = alpha3 = alpha, VD-SIFLC's D^alpha is SIFLC's with alpha_siflc = alpha."""
    z = 20.0 * (1 - np.exp(-0.05 * np.arange(800) * 0.01))
    _, vd, _ = frac(controller_dir, controller_md, 0.7, 20.0, z, 0.01, memory=3.0, mode=0,
                    extra={"alpha1": 0.7, "alpha2": 0.7, "alpha3": 0.7})
    _, si, _ = frac(controller_dir, controller_md, 0.7, 20.0, z, 0.01, memory=3.0, mode=1)
    np.testing.assert_array_equal(vd, si)


@pytest.mark.parametrize("alpha", [0.6, 1.0, 1.3])
def test_derivative_of_the_measured_depth(controller_dir, controller_md, alpha):
    """fd_input = 1: the derivative takes -z, not e, so a reference step gives no kick. Held to
    the Grunwald-Letnikov sum of -z with scipy's binomials, samples before the first zero."""
    h, n = 0.01, 400
    t = h * np.arange(n)
    z = 3.0 * (1 - np.exp(-0.4 * t)) + 0.2 * np.sin(1.3 * t)
    z_ref = np.where(t < 1.0, 0.0, 5.0)
    _, d, _ = frac(controller_dir, controller_md, alpha, z_ref, z, h, extra={"fd_input": 1})
    w = (-1.0) ** np.arange(n) * binom(alpha, np.arange(n))
    exact = np.array([h ** -alpha * np.dot(w[:i + 1], -z[i::-1]) for i in range(n)])
    np.testing.assert_allclose(d, exact, rtol=1e-12, atol=1e-12 * np.abs(exact).max())
    _, d_e, _ = frac(controller_dir, controller_md, alpha, z_ref, z, h)  # the error's: -z's plus the kick
    kick = np.array([h ** -alpha * np.dot(w[:i + 1], z_ref[i::-1]) for i in range(n)])
    np.testing.assert_allclose(d_e - d, kick, rtol=0, atol=1e-10 * np.abs(kick).max())
