"""Mission metrics of docs/models.md 3, from recorded signals (numpy arrays on one time grid).

- settling time (2 %): from the step to the time after which |e| stays within
  band * |z_ref - ref_before| until the step response ends: at the end of the block, or where
  the block's first internal-wave window opens (that disturbance is measured by the ISE of q,
  Table 7, not by the step response); inf if it never stays in the band. `band_of="final"`
  takes the band from the final depth |z_ref| instead (the textbook "2 % of the final value",
  one of the readings the reproduce report tests);
- ITAE: integral of (t - t0) |e| dt (trapezoidal); t0 = 0 for the mission;
- ISE of q over a window: integral of q^2 dt, over each internal-wave window (ise_q, Table 7's
  formula) and over each block (ise_q_blocks, Table 7's row labels);
- extremum: the signed value of largest magnitude.
"""

from __future__ import annotations

import math

import numpy as np


def _window(t: np.ndarray, a: float, b: float, closed_end: bool = False) -> np.ndarray:
    eps = 1e-9
    return (t >= a - eps) & ((t <= b + eps) if closed_end else (t < b - eps))


def settling_time(t, e, t_step: float, t_end: float, step_height: float, band: float = 0.02) -> float:
    """Time from t_step until |e| enters the band for good, within [t_step, t_end)."""
    m = _window(t, t_step, t_end)
    tt, ee = t[m], np.abs(e[m])
    outside = np.flatnonzero(ee > band * abs(step_height))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    return math.inf if last + 1 >= tt.size else float(tt[last + 1] - t_step)


def itae(t, e, t0: float = 0.0, t1: float | None = None) -> float:
    m = _window(t, t0, t[-1] if t1 is None else t1, closed_end=True)
    return float(np.trapezoid((t[m] - t0) * np.abs(e[m]), t[m]))


def ise(t, x, a: float, b: float) -> float:
    m = _window(t, a, b, closed_end=True)
    return float(np.trapezoid(x[m] ** 2, t[m]))


def extremum(t, x, a: float, b: float) -> float:
    m = _window(t, a, b)
    seg = x[m]
    return float(seg[np.argmax(np.abs(seg))])


def mission_metrics(result, scenario, band_of: str = "step") -> dict:
    """Per-block settling time and extrema, mission ITAE, ISE of q per internal-wave window,
    from a result with columns time, mission.z_ref, plant.z, plant.q, plant.theta. The settling
    band is 2 % of the step (band_of="step") or of the final depth (band_of="final")."""
    if band_of not in ("step", "final"):
        raise ValueError(f"band_of must be 'step' or 'final', not {band_of!r}")
    t = result["time"]
    e = result["mission.z_ref"] - result["plant.z"]
    theta_deg = np.degrees(result["plant.theta"])
    blocks = []
    for b in scenario.blocks:
        response_end = min([b.t_end] + [a for a, _ in scenario.windows if b.t_start < a < b.t_end])
        blocks.append({
            "block": b.index + 1, "t_step": b.t_start, "ref_before": b.ref_before, "z_ref": b.z_ref,
            "settling_time": (ts := settling_time(t, e, b.t_start, response_end,
                                                  b.z_ref - (b.ref_before if band_of == "step" else 0.0))),
            "settled": bool(math.isfinite(ts)),
            "q_extremum": extremum(t, result["plant.q"], b.t_start, b.t_end),
            "theta_extremum_deg": extremum(t, theta_deg, b.t_start, b.t_end),
        })
    total = itae(t, e)
    return {
        "blocks": blocks,
        "itae": total,
        "log_itae": math.log(total) if total > 0 else -math.inf,
        "ise_q": [{"window": [a, b], "ise": ise(t, result["plant.q"], a, b)} for a, b in scenario.windows],
        # the other reading of Table 7: its rows are labelled with the blocks (0-360 s, ...)
        "ise_q_blocks": [{"window": [b.t_start, b.t_end], "ise": ise(t, result["plant.q"], b.t_start, b.t_end)}
                         for b in scenario.blocks],
    }
