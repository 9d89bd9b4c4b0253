"""The fuzzy controller (docs/models.md 2.3) against scikit-fuzzy, and the order selector (2.4) and the
scale-factor selector (2.5) against direct evaluations of the formulas of docs/models.md and its numbers."""

import numpy as np
import skfuzzy as fuzz
from fmu_driver import run_controller

SOL1 = dict(k=1.5124, b=10.1324, a1=4.0732, a2=1.1467, alpha3=1.0973, T_PWM=0.2, D_PWM=33.3214)


def skfuzzy_flc(xi):
    """docs/models.md 2.3 built from scikit-fuzzy's membership functions; weighted average of singletons."""
    third = 1.0 / 3.0
    with np.errstate(over="ignore"):  # sigmf's exp overflows to a membership of 0, as it should
        mu = _memberships(xi, third)
    singletons = np.array([-1, -2 * third, -third, 0.0, third, 2 * third, 1.0])
    return (singletons[:, None] * mu).sum(axis=0) / mu.sum(axis=0)


def _memberships(xi, third):
    return np.array([
        fuzz.sigmf(xi, -5 / 6, -27.6),                  # LNL
        fuzz.trimf(xi, [-1.0, -2 * third, -third]),     # LNM
        fuzz.trimf(xi, [-2 * third, -third, 0.0]),      # LNS
        fuzz.trimf(xi, [-third, 0.0, third]),           # LZ
        fuzz.trimf(xi, [0.0, third, 2 * third]),        # LPS
        fuzz.trimf(xi, [third, 2 * third, 1.0]),        # LPM
        fuzz.sigmf(xi, 5 / 6, 27.6),                    # LPL
    ])


def test_fuzzy_output_matches_scikit_fuzzy_over_a_sweep(controller_dir, controller_md):
    # SIFLC with alpha = 1 and a slowly varying error: d_fd sweeps about +-1.6 L.
    n = 4001
    e = np.linspace(-95.0, 95.0, n)
    r = run_controller(controller_dir, controller_md, 0.0, -e, params={"mode": 1, "K_s": 7.5})
    xi = r["d_fd"] / 50.0
    assert xi.min() < -1.5 and xi.max() > 1.5
    np.testing.assert_allclose(r["y_flc"], skfuzzy_flc(xi), rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["u"], 7.5 * r["y_flc"], rtol=1e-15)
    assert np.all(np.abs(r["y_flc"]) <= 1.0 + 1e-15)
    # the fractional distance itself: (D e + k e) / sqrt(1 + k^2), D e the first difference
    d = np.diff(e, prepend=0.0) / 0.01
    np.testing.assert_allclose(r["d_fd"], (d + 1.5124 * e) / np.sqrt(1 + 1.5124**2), rtol=1e-9)


def spec_scale(x, b, a1, a2, k1=10.0, m1=5.0, k2=100.0, m2=0.3, x_p=0.02, x_e=0.003):
    s = lambda v: v / (1 + np.abs(v))
    return np.where(x > x_p, 0.5 * (b - a1) * s(-k1 * x + m1) + 0.5 * (b + a1),
                    np.where(x > x_e, 0.5 * (b - a2) * s(-k2 * x + m2) + 0.5 * (b + a2), b))


def scale_at(controller_dir, controller_md, x, params=None):
    """The scale factor for relative errors x: a step from z_initial = -1 to z_ref = 0 gives
    |ref_now - ref_before| = 1 and e = -z exactly, so x = |z|."""
    x = np.asarray(x, float)
    r = run_controller(controller_dir, controller_md, 0.0, x,
                       params={"z_initial": -1.0, **SOL1, **(params or {})},
                       outputs=("scale", "e", "u", "y_flc"))
    np.testing.assert_array_equal(np.abs(r["e"]), x)
    return r


def test_scale_factor_jumps_where_spec_says(controller_dir, controller_md):
    # docs/models.md 2.5, Pareto solution 1: r_c(0.0201) = 9.61, r_c(0.02) = 2.81, r_c(0.0031) = 5.60,
    # r_c(0.003) = 10.13
    r = scale_at(controller_dir, controller_md, [0.0201, 0.02, 0.0031, 0.003])
    np.testing.assert_allclose(r["scale"], [9.61, 2.81, 5.60, 10.13], atol=0.005)
    np.testing.assert_allclose(r["u"], r["scale"] * r["y_flc"], rtol=1e-15)


def test_scale_factor_follows_the_softsign_formula(controller_dir, controller_md):
    x = np.concatenate([np.linspace(0, 0.05, 501), np.linspace(0.05, 3, 300)])
    r = scale_at(controller_dir, controller_md, x)
    np.testing.assert_allclose(r["scale"], spec_scale(x, SOL1["b"], SOL1["a1"], SOL1["a2"]), rtol=1e-14)


def test_scale_lag_is_a_first_order_lag(controller_dir, controller_md):
    """scale_tau > 0: from b at rest, towards a constant target R as R + (b - R) exp(-(n + 1) h / tau)."""
    n = 300
    r = scale_at(controller_dir, controller_md, np.full(n, 0.5), params={"scale_tau": 0.7})
    target = spec_scale(np.array(0.5), SOL1["b"], SOL1["a1"], SOL1["a2"])
    expect = target + (SOL1["b"] - target) * np.exp(-0.01 * np.arange(1, n + 1) / 0.7)
    np.testing.assert_allclose(r["scale"], expect, rtol=1e-12)


def spec_order(t, t_c, tau=1.0, T=0.2, D=33.3214, a=(1.0, 1.3, 1.0973)):
    """docs/models.md 2.4: alpha and y_PWM at times t for a single t_c."""
    since = t - t_c
    pwm = (np.mod(since, T) < D / 100 * T).astype(float)
    inside = (since >= 0) & (since <= tau + 1e-9)
    alpha = np.where(inside, np.where(pwm > 0, a[0], a[1]), a[2])
    return alpha, pwm


def test_order_selector_after_reference_steps(controller_dir, controller_md):
    """A step at t = 0 and another at t = 3 s with the depth held: one window after each."""
    h, n = 0.01, 600
    t = h * np.arange(n)
    z_ref = np.where(t < 3.0, 20.0, 40.0)
    r = run_controller(controller_dir, controller_md, z_ref, np.zeros(n), params=SOL1,
                       outputs=("alpha", "pwm"))
    t_c = np.where(t < 3.0, 0.0, 3.0)
    # count samples, as the FMU does, so the PWM phase is free of time round-off
    since = h * (np.arange(n) - np.round(t_c / h))
    alpha, pwm = spec_order(since, 0.0)
    np.testing.assert_array_equal(r["pwm"], pwm)
    np.testing.assert_array_equal(r["alpha"], alpha)
    assert set(r["alpha"][:101]) == {1.0, 1.3} and set(r["alpha"][101:300]) == {1.0973}


def test_a_large_disturbance_opens_a_new_window(controller_dir, controller_md):
    """r = ||e(t)| - |e(t - tau)|| / |ref_now - ref_before| rising above r_min more than tau after
    t_c is a new t_c; the same jump within tau of t_c is not."""
    h, n = 0.01, 800
    t = h * np.arange(n)
    z = np.where(t < 2.0, 0.0, 20.0)          # arrive at the reference at t = 2 s: r > r_min
    z = np.where(t >= 5.0, 25.0, z)           # pushed 5 m off at t = 5 s: r = 0.25 > 0.1
    r = run_controller(controller_dir, controller_md, 20.0, z, params=SOL1, outputs=("alpha", "pwm"))
    idx = np.arange(n)
    # t_c = 0 (reference step); 2 s (arrival: e drops 20 -> 0 while e(t - tau) = 20, r = 1);
    # r stays above r_min until 3 s, then 0; 5 s (the push: r = 5 / 20 rises again)
    expected_tc = np.select([t < 2.0, t < 5.0], [0.0, 2.0], 5.0)
    since = h * (idx - np.round(expected_tc / h))
    alpha, pwm = spec_order(since, 0.0)
    np.testing.assert_array_equal(r["alpha"], alpha)
    np.testing.assert_array_equal(r["pwm"], pwm)

    z_soon = np.where(t < 0.5, 0.0, 5.0)      # a jump 0.5 s after t_c: inside tau, no new window
    r = run_controller(controller_dir, controller_md, 20.0, z_soon, params=SOL1, outputs=("alpha",))
    np.testing.assert_array_equal(r["alpha"][101:], 1.0973)


def test_siflc_mode_switches_the_selectors_off(controller_dir, controller_md):
    n = 300
    r = run_controller(controller_dir, controller_md, 20.0, np.linspace(0, 15, n),
                       params={"mode": 1, "K_s": 12.0, "alpha_siflc": 0.9}, outputs=("alpha", "pwm", "scale"))
    assert np.all(r["alpha"] == 0.9) and np.all(r["pwm"] == 0.0) and np.all(r["scale"] == 12.0)


def test_first_command_is_ready_after_initialisation(controller_dir, controller_md):
    """exitInitializationMode already shows the command for [t0, t0 + h]; doStep(t0) gives the same."""
    r = run_controller(controller_dir, controller_md, 20.0, np.zeros(5), params=SOL1)
    for name in ("u", "e", "frac_derivative", "alpha", "scale"):
        assert r["initial"][name] == r[name][0]
    assert r["initial"]["e"] == 20.0 and r["initial"]["u"] != 0.0
