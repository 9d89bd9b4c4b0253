"""docs/models.md 3 metrics on synthetic signals with known answers."""

import math

import numpy as np
import pytest

from cosim.base.refusal import Refusal
from vdsiflc.metrics import extremum, ise, itae, mission_metrics, settling_time
from vdsiflc.scenario import load_scenario

DT = 0.001


def test_settling_time_of_an_exponential_approach():
    t = np.arange(0, 100, DT)
    e = 20 * np.exp(-t / 5)
    assert settling_time(t, e, 0.0, 100.0, 20.0) == pytest.approx(5 * math.log(50), abs=DT)


def test_settling_time_is_the_last_entry_into_the_band():
    t = np.arange(0, 60, DT)
    e = np.where(t < 10, 5.0, 0.1)
    e = np.where((t > 30) & (t < 31), 1.0, e)  # a late excursion beyond 2 % of 20 m = 0.4 m
    assert settling_time(t, e, 0.0, 60.0, 20.0) == pytest.approx(31.0, abs=2 * DT)
    assert settling_time(t, e, 0.0, 30.0, 20.0) == pytest.approx(10.0, abs=2 * DT)  # window ends before it
    assert settling_time(t, np.full_like(t, 5.0), 0.0, 60.0, 20.0) == math.inf


def test_itae_ise_extremum_closed_forms():
    t = np.arange(0, 10 + DT / 2, DT)
    assert itae(t, np.full_like(t, 3.0)) == pytest.approx(3.0 * 10**2 / 2, rel=1e-12)
    assert itae(t, np.exp(-t)) == pytest.approx(1 - 11 * math.exp(-10), abs=1e-6)
    assert itae(t, np.exp(-(t - 4)) * (t >= 4), t0=4.0) == pytest.approx(1 - 7 * math.exp(-6), abs=1e-5)
    assert ise(t, np.sin(t), 0.0, math.pi) == pytest.approx(math.pi / 2, abs=1e-6)
    x = np.where(np.abs(t - 3) < DT / 2, -3.0, np.where(np.abs(t - 6) < DT / 2, 2.0, 0.1))
    assert extremum(t, x, 0, 10) == -3.0
    assert extremum(t, x, 5, 10) == 2.0


def test_mission_metrics_per_block_and_window():
    t = np.arange(0, 200 + DT / 2, DT)
    z = np.where(t < 100, 20 * (1 - np.exp(-t / 4)), 20 + 20 * (1 - np.exp(-(t - 100) / 8)))
    z = z + np.where((t > 60) & (t < 70), 3.0, 0.0)  # internal wave pushes the depth
    q = np.where((t > 60) & (t < 70), 0.2, 0.0) + np.where(np.abs(t - 100.5) < 0.5, -0.7, 0.0)
    r = np.zeros(len(t), dtype=[(n, "f8") for n in ("time", "mission.z_ref", "mission.strong", "plant.z", "plant.q",
                                                    "plant.theta")])
    r["time"], r["mission.z_ref"], r["plant.z"], r["plant.q"] = t, np.where(t < 100, 20.0, 40.0), z, q
    r["mission.strong"] = (t >= 60 - DT / 2) & (t < 70 - DT / 2)  # the window [60, 70) as the mission FMU gates it
    m = mission_metrics(r)  # the steps and the window from the signals alone
    assert [(b["t_step"], b["ref_before"], b["z_ref"]) for b in m["blocks"]] == [(0.0, 0.0, 20.0), (100.0, 20.0, 40.0)]
    assert [w["window"] for w in m["ise_q"]] == [[pytest.approx(60.0), pytest.approx(70.0)]]
    # block 1: the step response ends where the internal wave begins (60 s)
    assert m["blocks"][0]["settling_time"] == pytest.approx(4 * math.log(50), abs=2 * DT)
    assert m["blocks"][1]["settling_time"] == pytest.approx(8 * math.log(50), abs=2 * DT)
    assert m["blocks"][1]["q_extremum"] == -0.7
    assert m["ise_q"][0]["ise"] == pytest.approx(0.04 * 10, rel=1e-3)
    # ITAE = int t |e| dt in closed form: block 1, 20 e^(-t/4): 20 * 4^2 (the tail past 100 s
    # is e^-25); the wave's -3 m over [60, 70]: 3 (70^2 - 60^2) / 2; block 2, 20 e^(-(t-100)/8)
    # from 100 s: 20 (100 * 8 + 8^2)
    expected = 20 * 16 + 3 * (70**2 - 60**2) / 2 + 20 * (100 * 8 + 64)
    assert m["itae"] == pytest.approx(expected, rel=1e-3)
    assert math.exp(m["log_itae"]) == pytest.approx(expected, rel=1e-3)
    # Table 7's other reading: q^2 over each whole block, 0.2^2 * 10 s and 0.7^2 * 1 s
    assert [w["window"] for w in m["ise_q_blocks"]] == [[0.0, 100.0], [100.0, 200.0]]
    assert m["ise_q_blocks"][0]["ise"] == pytest.approx(0.04 * 10, rel=1e-3)
    assert m["ise_q_blocks"][1]["ise"] == pytest.approx(0.49 * 1, rel=1e-2)
    # a band of 2 % of the final depth: block 2 (to 40 m) settles into 0.8 m, 20 e^(-t/8) = 0.8
    final = mission_metrics(r, band_of="final")
    assert final["blocks"][0]["settling_time"] == m["blocks"][0]["settling_time"]  # 20 m: the step is the depth
    assert final["blocks"][1]["settling_time"] == pytest.approx(8 * math.log(25), abs=2 * DT)
    with pytest.raises(ValueError, match="band_of"):
        mission_metrics(r, band_of="peak")


def test_metrics_start_from_the_recorded_start_depth_and_reference():
    """What ran, not what a scenario said: a vehicle that starts at 5 m makes a 15 m first step,
    and a reference that changes at 30 s, not at a scenario's time, starts its block there."""
    t = np.arange(0, 60 + DT / 2, DT)
    r = np.zeros(len(t), dtype=[(n, "f8") for n in ("time", "mission.z_ref", "mission.strong", "plant.z", "plant.q",
                                                    "plant.theta")])
    r["time"], r["mission.z_ref"] = t, np.where(t < 30, 20.0, 30.0)
    r["plant.z"] = np.where(t < 30, 20 - 15 * np.exp(-t), 30 - 10 * np.exp(-(t - 30)))
    blocks = mission_metrics(r)["blocks"]
    assert [(b["t_step"], b["ref_before"], b["z_ref"]) for b in blocks] == [(0.0, 5.0, 20.0), (30.0, 20.0, 30.0)]
    # 2 % of a 15 m step: 15 e^-t = 0.3 (not 2 % of 20 m from 0 m); 2 % of 10 m: 10 e^-t = 0.2
    assert blocks[0]["settling_time"] == pytest.approx(math.log(50), abs=2 * DT)
    assert blocks[1]["settling_time"] == pytest.approx(math.log(50), abs=2 * DT)


def test_scenarios_load():
    paper = load_scenario("paper_mission")
    assert paper.depths == (20, 40, 20, 40) and paper.times == (0, 360, 720, 1080) and paper.stop_time == 1440
    assert paper.plant_start_values() == {"seed": 2022, "x0[4]": 0.0, "waves": True}
    assert paper.strong.sample(np.array([199.0, 200.0, 259.0, 260.0, 560.0])).tolist() == [0, 1, 1, 0, 1]
    assert load_scenario("tuning").stop_time == 120
    with pytest.raises(Refusal, match="known: paper_mission, tuning"):
        load_scenario("nope")


def test_a_window_is_the_samples_a_boolean_mask_selects():
    # the grids a run records (start + h * arange), bounds on, between and within the tolerance of
    # grid points: the slice of a binary search selects exactly the samples of the mask
    from cosim.timeline import time_tolerance
    from vdsiflc.metrics import _window

    rng = np.random.default_rng(7)
    for start, h, n in ((0.0, 0.01, 12001), (3.0, 0.1, 501), (0.0, 1e-3, 4000)):
        t = start + h * np.arange(n)
        for _ in range(200):
            i, j = sorted(rng.integers(0, n, 2))
            a, b = t[i] + rng.choice([0.0, 0.5 * h, 1e-12, -1e-12]), t[j] + rng.choice([0.0, 0.5 * h, 1e-12, -1e-12])
            for closed in (False, True):
                ta, tb = time_tolerance(a), time_tolerance(b)
                mask = (t >= a - ta) & ((t <= b + tb) if closed else (t < b - tb))
                assert np.array_equal(t[_window(t, a, b, closed)], t[mask]), (start, h, a, b, closed)


def test_a_candidates_metrics_are_those_of_the_mission_metrics():
    from vdsiflc.metrics import step_metrics

    t = np.arange(0, 200 + DT / 2, DT)
    z = np.where(t < 100, 20 * (1 - np.exp(-t / 4)), 20 + 20 * (1 - np.exp(-(t - 100) / 8)))
    r = np.zeros(len(t), dtype=[(n, "f8") for n in ("time", "mission.z_ref", "mission.strong", "plant.z", "plant.q",
                                                    "plant.theta")])
    r["time"], r["mission.z_ref"], r["plant.z"] = t, np.where(t < 100, 20.0, 40.0), z
    r["plant.q"], r["plant.theta"] = np.sin(t / 3), 0.3 * np.cos(t / 7)
    r["mission.strong"] = (t >= 60) & (t < 70)
    full, lean = mission_metrics(r), step_metrics(r)
    assert lean["itae"] == full["itae"]
    keys = ("settling_time", "q_extremum", "theta_extremum_deg")
    assert [{k: b[k] for k in keys} for b in lean["blocks"]] == [{k: b[k] for k in keys} for b in full["blocks"]]
    assert full["blocks"][0]["theta_extremum_deg"] == pytest.approx(0.3 * 180 / math.pi)
