"""Difference (a), VD-SIFLC's pitch angle (-7.41 deg against Table 6's -10.63 at a matching q):
the readings of the loop that act on its first second, each giving (a)'s numbers with SIFLC-A's
K_s root-found under the same reading (docs/paper.md). The cheap and general ones are options of
the FMUs: a stern-plane servo lag (plant servo_tau), the DSRV's 30 deg travel (plant u_max), the
derivative of -z instead of e (controller fd_input) and the sample period (controller h, the loop
stepped at it). Oustaloup's derivative runs in the Python loop model (loop_model.py), held to the
FMU loop by tests/test_loop_model.py, so that a refuted reading adds no code to the controller."""

from __future__ import annotations

import math

import numpy as np

from vdsiflc.analysis.findings import MEASURED, Hypothesis
from vdsiflc.analysis.loop_model import Oustaloup, PlantFMU, run_loop
from vdsiflc.analysis.root_runs import siflc_a
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics

SERVO_LAGS = (0.05, 0.1, 0.2, 0.3)  # s: the first-order stern-plane servo's time constant
TRAVEL = math.radians(30.0)  # rad: the DSRV's stern-plane travel (MSS DSRV.m)
SAMPLE_PERIODS = (0.001, 0.002, 0.005, 0.02)  # s: the controller's h, the loop stepped at it
# (band [rad/s], N): FOMCON's default first, then a narrower band, and fewer and more sections
OUSTALOUP = (((1e-3, 1e3), 5), ((1e-2, 1e2), 5), ((1e-3, 1e3), 2), ((1e-3, 1e3), 9))


def _span(xs) -> str:
    return f"{min(xs):g}-{max(xs):g}"


def reverses(r) -> bool:
    """Whether the command reverses in the first 2 s after the mission's first step (after its
    first sample): the paper's 'orders above 1 reverse the propeller'."""
    early = (r["time"] > 0.015) & (r["time"] < 2.0)
    return bool(np.min(r["controller.u"][early]) < 0)


def _numbers(loop: DepthLoop, mission, params: dict, values, vd_run) -> list[float]:
    """(a)'s numbers for VD-SIFLC's run `vd_run` under a reading, with SIFLC-A (order 1, K_s
    root-found to that run's mission ITAE) run by `loop` under the same parameters."""
    vd = mission_metrics(vd_run)
    _, a = siflc_a(loop, mission, params, vd["itae"])
    return values(a, vd)


def _fmu_readings(loop: DepthLoop, mission, params: dict, values, progress) -> tuple[list[Hypothesis], dict]:
    progress(f"(a) VD-SIFLC's first second: a stern-plane servo lag of {_span(SERVO_LAGS)} s, each with its SIFLC-A")
    lag = [Hypothesis(f"stern-plane servo lag {tau:g} s", "the paper's plant (section 2.2.2) has no actuator "
                      "dynamics; a real stern plane lags its command, which widens the first swing of q",
                      _numbers(loop, mission, p, values, loop.run(mission, p)))
           for tau in SERVO_LAGS for p in [{**params, "plant.servo_tau": tau}]]
    progress("(a) VD-SIFLC's first second: the 30 deg travel, the derivative of -z")
    p_travel = {**params, "plant.u_max": TRAVEL}
    travel = Hypothesis(f"stern-plane travel limited to 30 deg (u_max = {TRAVEL:.4f} rad)", "the DSRV's stern "
                        "plane travels +-30 deg (MSS DSRV.m), while our commands reach about 4.6 rad",
                        _numbers(loop, mission, p_travel, values, loop.run(mission, p_travel)))
    p_z = {**params, "fd_input": 1}
    run_z = loop.run(mission, p_z)
    minus_z = Hypothesis("the fractional derivative of -z, not of e (fd_input = 1)", "the fractional PD form "
                         "without a set-point kick; the paper writes d_FD on the error",
                         _numbers(loop, mission, p_z, values, run_z))
    periods = []
    for h in SAMPLE_PERIODS:
        progress(f"(a) VD-SIFLC's first second: the sample period h = {h * 1e3:g} ms "
                 f"({mission.stop_time / h:.0f} steps a mission run)")
        with DepthLoop(step=h, record=MEASURED) as at_h:
            p_h = {**params, "h": h}
            periods.append(Hypothesis(f"sample period h = {h * 1e3:g} ms", "the paper gives no sample period "
                                      "(ours: 10 ms); the Grunwald-Letnikov weights and the first second's shape "
                                      "depend on it", _numbers(at_h, mission, p_h, values, at_h.run(mission, p_h))))
    groups = {"a stern-plane servo lag of 0.05-0.3 s": lag, "the 30 deg travel": [travel], "the derivative of -z":
              [minus_z], "the sample period 1-20 ms": periods}
    return [*lag, travel, minus_z, *periods], {"reverses_minus_z": reverses(run_z), "groups": groups}


def _oustaloup_readings(loop: DepthLoop, mission, params: dict, values, literal_run, progress) -> list[Hypothesis]:
    plant = PlantFMU()
    try:
        out = []
        for i, (band, n) in enumerate(OUSTALOUP):
            progress(f"(a) VD-SIFLC's first second: Oustaloup's derivative, {band[0]:g}-{band[1]:g} rad/s, N = {n} "
                     "(the Python loop model)")
            run = run_loop(plant, mission, literal_run, params,
                           derivative=lambda orders, h, band=band, n=n: Oustaloup(orders, h, band, n))
            out.append(Hypothesis(
                f"Oustaloup's derivative, {band[0]:g}-{band[1]:g} rad/s, N = {n}" + (" (FOMCON's default)" if i == 0
                                                                                    else ""),
                "the paper names no tool; in MATLAB/Simulink, where such controllers are commonly built, FOMCON's "
                "oustapp realises s^alpha as s^floor(alpha) (here the backward difference) times Oustaloup's filter "
                "of the fractional part (2N + 1 sections, zero-order hold at h), one block per order, switched. "
                "Order 1 (alpha1, SIFLC-A) is then the backward difference, as in ours. Run in the Python loop model, "
                "not the FMU",
                _numbers(loop, mission, params, values, run)))
        return out
    finally:
        plant.close()


def theta_readings(loop: DepthLoop, mission, params: dict, values, literal_run,
                   progress=lambda line: None) -> tuple[list[Hypothesis], dict]:
    """The readings as hypotheses of (a), `values(siflc_a_metrics, vdsiflc_metrics)` giving its
    numbers, and the facts their notes state. `literal_run` is VD-SIFLC's default run (the mission
    signals of the Python loop model, and the reversal of the literal command). progress(line)
    hears of each group of readings as it starts."""
    fmu, facts = _fmu_readings(loop, mission, params, values, progress)
    oustaloup = _oustaloup_readings(loop, mission, params, values, literal_run, progress)
    groups = {**facts.pop("groups"), "Oustaloup's derivative (4 bands and N)": oustaloup}
    # per group: VD-SIFLC's q and theta of step 1 and their ratio, (a)'s numbers 5-7, by reading
    summary = {g: [{"reading": h.label, "q": h.values[4], "theta_deg": h.values[5], "theta_per_q": h.values[6]}
                   for h in hs] for g, hs in groups.items()}
    return [*fmu, *oustaloup], {**facts, "reverses_literal": reverses(literal_run), "theta_readings": summary}
