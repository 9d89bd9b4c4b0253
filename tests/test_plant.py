"""The plant-and-wave FMU (docs/models.md 1) against independent references: scipy's exact ZOH solver
for the vehicle, the closed-form variance and spectrum of the wave filter, and the open-loop
checks of docs/models.md 1; plus determinism of its seeded sea across runs, instances and saved states."""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import Slave, run_plant
from scipy import signal

from vdsiflc.declarations.plant import A_DSRV, B_DSRV

A = np.array(A_DSRV)
B = np.array(B_DSRV)
CALM = {"waves": False}


def lsim_zoh(u, h, x0=None):
    """scipy's exact zero-order-hold response at the communication points."""
    t = h * np.arange(len(u) + 1)
    sys = signal.StateSpace(A, B[:, None], np.eye(4), np.zeros((4, 1)))
    _, _, x = signal.lsim(sys, np.append(u, u[-1]), t, X0=np.zeros(4) if x0 is None else x0, interp=False)
    return x


@pytest.mark.parametrize("h", [0.01, 0.0137])
@pytest.mark.parametrize("shape", ["steps", "sine"])
def test_calm_response_matches_scipy_lsim(plant_dir, plant_md, h, shape):
    n = int(30.0 / h)
    t = h * np.arange(n)
    u = np.select([t < 5, t < 12, t < 20], [1.0, -2.0, 0.5], 0.0) if shape == "steps" else 1.5 * np.sin(0.7 * t)
    r = run_plant(plant_dir, plant_md, u, h, params=CALM)
    ref = lsim_zoh(u, h)
    for k, name in enumerate(("w", "q", "theta", "z")):
        err = np.max(np.abs(r[name] - ref[:, k]))
        assert err <= 1e-9 * np.max(np.abs(ref[:, k])), (name, err)
    np.testing.assert_array_equal(r["theta_deg"], np.degrees(r["theta"]))


def test_initial_state_is_a_parameter(plant_dir, plant_md):
    x0 = np.array([0.1, -0.02, 0.03, 12.0])
    u = np.zeros(500)
    r = run_plant(plant_dir, plant_md, u, 0.01, params={**CALM, **{f"x0[{i + 1}]": x0[i] for i in range(4)}})
    ref = lsim_zoh(u, 0.01, x0)
    np.testing.assert_allclose(np.c_[r["w"], r["q"], r["theta"], r["z"]], ref, rtol=0, atol=1e-9 * 12)


def test_another_vehicle_is_a_parameter_set(plant_dir, plant_md):
    A2 = A.copy()
    A2[1, 2] = -30.0
    B2 = B * 1.2
    params = {**CALM, "A[2,3]": -30.0, **{f"B[{i + 1}]": B2[i] for i in range(4)}}
    u = np.ones(1000)
    r = run_plant(plant_dir, plant_md, u, 0.01, params=params)
    sys = signal.StateSpace(A2, B2[:, None], np.eye(4), np.zeros((4, 1)))
    _, _, x = signal.lsim(sys, np.ones(1001), 0.01 * np.arange(1001), interp=False)
    np.testing.assert_allclose(r["z"], x[:, 3], rtol=0, atol=1e-9 * np.abs(x[:, 3]).max())


def test_internal_step_does_not_change_the_exact_solution(plant_dir, plant_md):
    u = np.sin(0.3 * 0.05 * np.arange(400))
    a = run_plant(plant_dir, plant_md, u, 0.05, params={**CALM, "h_int": 0.005})
    b = run_plant(plant_dir, plant_md, u, 0.05, params={**CALM, "h_int": 0.0013})  # 38 steps and a remainder
    np.testing.assert_allclose(a["z"], b["z"], rtol=0, atol=1e-11 * np.abs(a["z"]).max())


def test_open_loop_dive_of_spec_1(plant_dir, plant_md):
    """docs/models.md 1: a constant u = +1 dives at about +0.78 m/s with theta about -2.1 deg."""
    w, q, theta = np.linalg.solve(A[:3, :3], -B[:3])  # the steady state of A's first three rows
    dz = w - 4.11 * theta
    r = run_plant(plant_dir, plant_md, np.ones(6000), 0.01, params=CALM)
    assert r["q"][-1] == pytest.approx(q, abs=1e-9) and r["w"][-1] == pytest.approx(w, rel=1e-6)
    assert r["theta_deg"][-1] == pytest.approx(np.degrees(theta), rel=1e-6)
    assert (r["z"][-1] - r["z"][-101]) / 1.0 == pytest.approx(dz, rel=1e-6)
    assert dz == pytest.approx(0.78, abs=0.01) and np.degrees(theta) == pytest.approx(-2.1, abs=0.05)


def test_a_steady_current_adds_to_the_depth_rate(plant_dir, plant_md):
    """current c enters dz/dt only: with u = 0 the vehicle sinks at c (z = c t, nothing else moves);
    with a command it adds c t to scipy's response; d reports it beside the waves."""
    c = 0.05
    drift = run_plant(plant_dir, plant_md, np.zeros(1000), 0.01, params={**CALM, "current": c})
    np.testing.assert_allclose(drift["z"], c * drift["t"], rtol=1e-12, atol=1e-15)
    assert np.all(drift["w"] == 0) and np.all(drift["theta"] == 0) and np.all(drift["d"] == c)
    u = np.sin(0.7 * 0.01 * np.arange(3000))
    r = run_plant(plant_dir, plant_md, u, 0.01, params={**CALM, "current": -c})
    ref = lsim_zoh(u, 0.01)
    np.testing.assert_allclose(r["z"], ref[:, 3] - c * r["t"], rtol=0, atol=1e-9 * np.abs(ref[:, 3]).max())
    np.testing.assert_allclose(r["q"], ref[:, 1], rtol=0, atol=1e-9 * np.abs(ref[:, 1]).max())
    sea = run_plant(plant_dir, plant_md, u, 0.01, strong=1.0, params={"seed": 4, "current": c},
                    outputs=("d", "d_wave", "d_strong"))
    np.testing.assert_allclose(sea["d"], sea["d_wave"] + sea["d_strong"] + c, rtol=0, atol=1e-15)


def test_actuator_limit(plant_dir, plant_md):
    u = np.r_[np.full(300, 5.0), np.full(300, -4.0)]
    clipped = run_plant(plant_dir, plant_md, u, 0.01, params={**CALM, "u_max": 2.0})
    plain = run_plant(plant_dir, plant_md, np.clip(u, -2, 2), 0.01, params=CALM)
    np.testing.assert_array_equal(clipped["z"], plain["z"])
    assert set(clipped["u_applied"][1:]) == {2.0, -2.0}
    assert run_plant(plant_dir, plant_md, u, 0.01, params=CALM)["u_applied"].max() == 5.0  # no limit by default


@pytest.mark.parametrize("h", [0.01, 0.0137])
def test_stern_plane_servo_matches_scipy(plant_dir, plant_md, h):
    """servo_tau > 0: delta' = (u - delta) / tau drives the vehicle (B delta), from delta = 0; held
    to scipy's ZOH solution of the five-state system, limit included. servo_tau = 0 leaves the
    vehicle on the command (delta mirrors it)."""
    tau, n = 0.2, int(20.0 / h)
    t = h * np.arange(n)
    u = np.select([t < 3, t < 8], [0.6, -0.9], 0.2)
    r = run_plant(plant_dir, plant_md, u, h, params={**CALM, "servo_tau": tau, "u_max": 0.5},
                  outputs=("w", "q", "theta", "z", "delta", "u_applied"))
    a5 = np.zeros((5, 5))
    a5[:4, :4], a5[:4, 4], a5[4, 4] = A, B, -1 / tau
    b5 = np.r_[np.zeros(4), 1 / tau][:, None]
    held = np.clip(u, -0.5, 0.5)
    _, _, x = signal.lsim(signal.StateSpace(a5, b5, np.eye(5), np.zeros((5, 1))), np.append(held, held[-1]),
                          h * np.arange(n + 1), X0=np.zeros(5), interp=False)
    for k, name in enumerate(("w", "q", "theta", "z", "delta")):
        assert np.max(np.abs(r[name] - x[:, k])) <= 1e-9 * np.max(np.abs(x[:, k])), name
    np.testing.assert_array_equal(r["u_applied"][1:], held)
    lag_free = run_plant(plant_dir, plant_md, u, h, params=CALM, outputs=("z", "delta", "u_applied"))
    np.testing.assert_array_equal(lag_free["delta"], lag_free["u_applied"])
    assert np.max(np.abs(lag_free["z"] - lsim_zoh(u, h)[:, 3])) <= 1e-9 * 20


def wave_spectrum(f, S=0.01, sigma=0.5, zeta=0.1, w0=1.2):
    """One-sided PSD per Hz of white noise of intensity S through K s / (s^2 + 2 zeta w0 s + w0^2)."""
    s = 2j * np.pi * f
    K = 2 * zeta * w0 * sigma
    return 2 * S * np.abs(K * s / (s**2 + 2 * zeta * w0 * s + w0**2)) ** 2


@pytest.fixture(scope="module")
def long_sea(plant_dir, plant_md):
    """20,000 s of sea sampled at 10 Hz, internal wave gated on throughout."""
    n = 200_000
    return run_plant(plant_dir, plant_md, np.zeros(n), 0.1, strong=1.0, params={"seed": 7},
                     outputs=("d", "d_wave", "d_strong"))


def test_wave_standard_deviation_matches_the_closed_form(long_sea):
    unit = np.sqrt(0.1 * 1.2 * 0.01)  # sqrt(zeta w0 S)
    assert np.std(long_sea["d_wave"]) == pytest.approx(0.5 * unit, rel=0.03)
    assert np.std(long_sea["d_strong"]) == pytest.approx(5.0 * unit, rel=0.03)
    assert np.std(long_sea["d"]) == pytest.approx(np.hypot(0.5, 5.0) * unit, rel=0.03)
    # the two processes are independent
    assert abs(np.corrcoef(long_sea["d_wave"], long_sea["d_strong"])[0, 1]) < 0.03
    np.testing.assert_allclose(long_sea["d"], long_sea["d_wave"] + long_sea["d_strong"], rtol=0, atol=1e-15)


def test_wave_spectrum_follows_the_filter(long_sea):
    f, p = signal.welch(long_sea["d_wave"], fs=10.0, nperseg=4096)
    theory = wave_spectrum(f)
    band = theory > 0.25 * theory.max()  # around the peak at w0 / 2 pi = 0.19 Hz
    assert f[band].min() < 1.2 / (2 * np.pi) < f[band].max() and band.sum() >= 8
    ratio = p[band] / theory[band]
    assert np.median(ratio) == pytest.approx(1.0, abs=0.08)
    assert np.all((ratio > 0.5) & (ratio < 1.6)), ratio
    power = np.trapezoid(p[band], f[band]) / np.trapezoid(theory[band], f[band])
    assert power == pytest.approx(1.0, abs=0.06)
    assert f[np.argmax(p)] == pytest.approx(1.2 / (2 * np.pi), abs=0.01)


def test_noise_intensity_scales_the_sea(plant_dir, plant_md):
    """noise_psd = 1 is the same sea 10 times stronger (std 0.173 m/s instead of 0.0173)."""
    u = np.zeros(3000)
    base = run_plant(plant_dir, plant_md, u, 0.1, params={"seed": 3}, outputs=("d_wave",))["d_wave"]
    loud = run_plant(plant_dir, plant_md, u, 0.1, params={"seed": 3, "noise_psd": 1.0}, outputs=("d_wave",))["d_wave"]
    np.testing.assert_allclose(loud, 10 * base, rtol=1e-9, atol=1e-15)


def test_gate_scales_the_internal_wave(plant_dir, plant_md):
    n = 2000
    t = 0.01 * np.arange(n)
    gate = np.where((t > 5) & (t < 12), 1.0, np.where(t > 15, 0.4, 0.0))
    r = run_plant(plant_dir, plant_md, np.zeros(n), 0.01, strong=gate, outputs=("d", "d_wave", "d_strong"))
    np.testing.assert_allclose(r["d"][1:], r["d_wave"][1:] + gate * r["d_strong"][1:], rtol=0, atol=1e-15)
    calm = run_plant(plant_dir, plant_md, np.zeros(n), 0.01, strong=0.0, outputs=("d_wave", "d_strong"))
    np.testing.assert_array_equal(calm["d_wave"], r["d_wave"])  # the sea does not depend on the gate
    np.testing.assert_array_equal(calm["d_strong"], r["d_strong"])


def test_same_seed_same_sea_other_seed_other_sea(plant_dir, plant_md):
    u = np.sin(0.01 * np.arange(1500))
    a = run_plant(plant_dir, plant_md, u, 0.01, strong=1.0, params={"seed": 11})
    b = run_plant(plant_dir, plant_md, u, 0.01, strong=1.0, params={"seed": 11})
    c = run_plant(plant_dir, plant_md, u, 0.01, strong=1.0, params={"seed": 12})
    for name in ("z", "q", "d"):
        np.testing.assert_array_equal(a[name], b[name])
    assert np.max(np.abs(a["d"] - c["d"])) > 1e-3


def step_plant(s, first, last, h=0.01):
    out = []
    for i in range(first, last):
        s.fmu.setReal([s.vr["u"], s.vr["strong"]], [np.sin(0.01 * i), 1.0 if i > 100 else 0.0])
        s.fmu.doStep(i * h, h)
        out.append(s.get("z", "q", "d"))
    return np.array(out)


def test_saved_state_carries_the_generator(plant_dir, plant_md):
    a, b = Slave(str(plant_dir), plant_md, "a"), Slave(str(plant_dir), plant_md, "b")
    try:
        for s in (a, b):
            s.set(seed=5)
            s.fmu.setupExperiment(startTime=0.0)
            s.fmu.enterInitializationMode()
            s.fmu.exitInitializationMode()
        step_plant(a, 0, 300)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        first = step_plant(a, 300, 700)
        a.fmu.setFMUstate(state)
        np.testing.assert_array_equal(step_plant(a, 300, 700), first)
        step_plant(b, 0, 10)
        b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
        np.testing.assert_array_equal(step_plant(b, 300, 700), first)
        bad = bytearray(blob)
        bad[-40] ^= 1
        with pytest.raises(FMICallException):
            b.fmu.deSerializeFMUstate(bytes(bad))
        assert any("checksum" in m for _, _, m in b.messages)
    finally:
        a.free()
        b.free()


@pytest.mark.parametrize("name,value,words", [
    ("strong", 1.5, "'strong' = 1.5 is outside its domain [0, 1]"),
    ("u", float("nan"), "'u' = nan is not a finite number"),
    ("u", float("inf"), "not a finite number"),
    ("h_int", 0.0, "'h_int' = 0 is outside its domain [1e-06, 10]"),
    ("u_max", float("inf"), "'u_max' = inf is not a finite number"),
    ("zeta", -0.1, "'zeta'"),
    ("seed", -1, "'seed' = -1 is outside"),
    ("current", 12.0, "'current' = 12 is outside its domain [-10, 10]"),
    ("current", float("nan"), "'current' = nan is not a finite number"),
])
def test_plant_refuses_bad_values(plant_dir, plant_md, name, value, words):
    s = Slave(str(plant_dir), plant_md)
    try:
        with pytest.raises(FMICallException):
            s.set(**{name: value})
        assert any(words in m for _, _, m in s.messages), s.messages
    finally:
        s.free()


def test_unlimited_actuator_is_the_default_and_can_be_restored(plant_dir, plant_md):
    """No limit is u_max = 1e60 (Modelica.Constants.inf), the default: finite, so that every
    importer can read it, and larger than any command."""
    assert plant_md.modelVariables[[v.name for v in plant_md.modelVariables].index("u_max")].start == "1e+60"
    s = Slave(str(plant_dir), plant_md)
    try:
        s.set(u_max=3.0)
        s.set(u_max=1e60)
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        s.set(u=1e6)
        s.fmu.exitInitializationMode()
        assert s.get("u_applied") == [1e6]
    finally:
        s.free()
