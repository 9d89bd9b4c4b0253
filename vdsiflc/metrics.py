"""Mission metrics of docs/models.md 3, from the signals a run recorded (numpy arrays on one
time grid) and from nothing else: the reference steps are where the recorded mission.z_ref
changes, the internal-wave windows where the recorded mission.strong is on, the first step
starts from the vehicle's recorded initial depth. So the metrics describe what ran, whatever
set the mission's breakpoints or the start depth (a scenario, --set, a parameter file).

- settling time (2 %): from the step to the time after which |e| stays within
  band * |z_ref - ref_before| until the step response ends: at the end of the block, or where
  the block's first internal-wave window opens (that disturbance is measured by the ISE of q,
  Table 7, not by the step response); inf if it never stays in the band. The paper does not
  say where it stops reading; `settling_time_to_block_end` reads to the block's end, through
  its internal wave; `band_of="final"`
  takes the band from the final depth |z_ref| instead (the textbook "2 % of the final value",
  one of the readings the reproduce report tests);
- ITAE: integral of (t - t0) |e| dt (trapezoidal); t0 = 0 for the mission;
- ISE of q over a window: integral of q^2 dt, over each internal-wave window (ise_q, Table 7's
  formula) and over each block (ise_q_blocks, Table 7's row labels);
- extremum: the signed value of largest magnitude.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
from dataclasses import dataclass
from functools import cache
from typing import NamedTuple

import numpy as np

from cosim.base.refusal import Refusal
from cosim.timeline import TIME_TOLERANCE, time_tolerance

TIME_DIGITS = round(-math.log10(TIME_TOLERANCE))  # a duration is rounded to the time tolerance


def _window(t: np.ndarray, a: float, b: float, closed_end: bool = False) -> slice:
    """The samples of [a, b) (or [a, b]), bounds within cosim's time tolerance included, as a
    slice of t, which is ascending (every result's time column is): the same samples a boolean
    mask would select, as a view (no copy, and a binary search instead of two passes)."""
    ta, tb = time_tolerance(a), time_tolerance(b)
    first = int(np.searchsorted(t, a - ta, side="left"))
    end = int(np.searchsorted(t, b + tb, side="right")) if closed_end else int(np.searchsorted(t, b - tb, side="left"))
    return slice(first, max(first, end))


def settling_time(t, e, t_step: float, t_end: float, step_height: float, band: float = 0.02) -> float:
    """Time from t_step until |e| enters the band for good, within [t_step, t_end); to the time
    tolerance (the times of two grid points differ by a whole number of steps, not by
    29.900000000000034)."""
    m = _window(t, t_step, t_end)
    tt, ee = t[m], np.abs(e[m])
    outside = np.flatnonzero(ee > band * abs(step_height))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    return math.inf if last + 1 >= tt.size else round(float(tt[last + 1] - t_step), TIME_DIGITS)


def itae(t, e, t0: float = 0.0, t1: float | None = None) -> float:
    m = _window(t, t0, t[-1] if t1 is None else t1, closed_end=True)
    return float(np.trapezoid((t[m] - t0) * np.abs(e[m]), t[m]))


def ise(t, x, a: float, b: float) -> float:
    m = _window(t, a, b, closed_end=True)
    return float(np.trapezoid(x[m] ** 2, t[m]))


def extremum(t, x, a: float, b: float) -> float:
    return _largest(x[_window(t, a, b)])


def _largest(seg: np.ndarray) -> float:
    """The signed value of largest magnitude (the first, if several)."""
    return float(seg[np.argmax(np.abs(seg))])


@dataclass(frozen=True)
class Block:
    """One reference step as it ran: from t_start (the step) to t_end, ref_before -> z_ref."""

    index: int
    t_start: float
    t_end: float
    ref_before: float
    z_ref: float


def reference_blocks(result) -> list[Block]:
    """The steps of the recorded mission.z_ref: one from t = 0 (from the recorded initial depth
    plant.z to the first reference) and one at every change of the reference."""
    t, z_ref = result["time"], result["mission.z_ref"]
    starts = [0, *(np.flatnonzero(np.diff(z_ref)) + 1).tolist()]
    ends = [*starts[1:], len(t) - 1]
    befores = [float(result["plant.z"][0]), *(float(z_ref[i - 1]) for i in starts[1:])]
    return [Block(k, float(t[a]), float(t[b]), zb, float(z_ref[a]))
            for k, (a, b, zb) in enumerate(zip(starts, ends, befores, strict=True))]


def gate_windows(result) -> list[tuple[float, float]]:
    """The internal-wave windows as recorded: [first time mission.strong is on, first time it is
    off again] (the end of the run if it stays on)."""
    t, gate = result["time"], result["mission.strong"] > 0
    if not gate.any():  # no window (a tuning run's case): one pass instead of four
        return []
    on = np.concatenate([[False], gate, [False]])
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(edges[::2], edges[1::2], strict=False)]


def _blocks(result, e: np.ndarray, windows: list[tuple[float, float]], band_of: str, readings: bool) -> list[dict]:
    """Per reference step: its settling time (to the first internal-wave window inside it) and
    the extrema of q and theta in degrees; with readings, also the settling time read to the
    block's end."""
    t, q, theta = result["time"], result["plant.q"], result["plant.theta"]
    blocks = []
    for b in reference_blocks(result):
        response_end = min([b.t_end] + [a for a, _ in windows if b.t_start < a < b.t_end])
        height = b.z_ref - (b.ref_before if band_of == "step" else 0.0)
        block = {"block": b.index + 1, "t_step": b.t_start, "ref_before": b.ref_before, "z_ref": b.z_ref,
                 "settling_time": (ts := settling_time(t, e, b.t_start, response_end, height))}
        if readings:  # the same read to the block's end, through its internal wave: the other reading
            block["settling_time_to_block_end"] = settling_time(t, e, b.t_start, b.t_end, height)
        block["settled"] = bool(math.isfinite(ts))
        block["q_extremum"] = extremum(t, q, b.t_start, b.t_end)
        block["theta_extremum_deg"] = _largest(np.degrees(theta[_window(t, b.t_start, b.t_end)]))
        blocks.append(block)
    return blocks


def step_metrics(result) -> dict:
    """What a tuning candidate is judged by, the numbers mission_metrics gives for them: per
    block its settling time (2 % of the step) and extrema of q and theta in degrees, and the
    mission ITAE; without the other readings and the ISE (a tuning evaluation's cost)."""
    e = result["mission.z_ref"] - result["plant.z"]
    return {"blocks": _blocks(result, e, gate_windows(result), "step", readings=False),
            "itae": itae(result["time"], e)}


def mission_metrics(result, *, band_of: str = "step") -> dict:
    """Per-block settling time and extrema, mission ITAE, ISE of q per internal-wave window,
    from a result with columns time, mission.z_ref, mission.strong, plant.z, plant.q, plant.theta.
    The settling band is 2 % of the step (band_of="step") or of the final depth (band_of="final")."""
    if band_of not in ("step", "final"):
        raise Refusal(f"band_of must be 'step' or 'final', not {band_of!r}")
    t = result["time"]
    e = result["mission.z_ref"] - result["plant.z"]
    windows = gate_windows(result)
    blocks = _blocks(result, e, windows, band_of, readings=True)
    total = itae(t, e)
    return {
        "blocks": blocks,
        "itae": total,
        "log_itae": math.log(total) if total > 0 else -math.inf,
        "ise_q": [{"window": [a, b], "ise": ise(t, result["plant.q"], a, b)} for a, b in windows],
        # the other reading of Table 7: its rows are labelled with the blocks (0-360 s, ...)
        "ise_q_blocks": [{"window": [b["t_step"], end], "ise": ise(t, result["plant.q"], b["t_step"], end)}
                         for b, end in zip(blocks, [*(b["t_step"] for b in blocks[1:]), float(t[-1])], strict=True)],
    }


class StepSummary(NamedTuple):
    """What a tuning evaluation reads of a run: max |z_ref - z| over it (nan if one is nan), and
    step_metrics' numbers for the candidate: the slowest block's settling time, the ITAE, and
    the largest |q| and |theta| in degrees of any block."""

    max_error: float
    settling_time: float
    itae: float
    q_max: float
    theta_max_deg: float


SUMMARY_COLUMNS = ("time", "mission.z_ref", "mission.strong", "plant.z", "plant.q", "plant.theta")


def step_summary(result) -> StepSummary:
    """The StepSummary of a run, in one compiled pass over its columns (vdsiflc/_metrics.c: the
    bits of step_metrics, 0.3 ms less of a 4 ms tuning run); by step_metrics itself wherever
    the pass cannot stand for it: not built, a column not float64, a NaN among q or theta, a
    grid finer than the time tolerance, a step at the last sample."""
    fast = _compiled_summary(result)
    return fast if fast is not None else _reference_summary(result)


def _reference_summary(result) -> StepSummary:
    m = step_metrics(result)
    return StepSummary(float(np.max(np.abs(result["mission.z_ref"] - result["plant.z"]))),
                       max(b["settling_time"] for b in m["blocks"]), m["itae"],
                       max(abs(b["q_extremum"]) for b in m["blocks"]),
                       max(abs(b["theta_extremum_deg"]) for b in m["blocks"]))


@cache
def _compiled_pass():
    """vdsiflc_step_metrics of the installed extension vdsiflc._metrics, or None."""
    spec = importlib.util.find_spec("vdsiflc._metrics")
    if spec is None or not spec.origin:
        return None
    run = ctypes.CDLL(spec.origin).vdsiflc_step_metrics
    i64, p = ctypes.c_int64, ctypes.POINTER
    run.argtypes = [i64, p(ctypes.c_void_p), p(i64), ctypes.c_double, ctypes.c_double, i64, p(i64), p(i64),
                    p(ctypes.c_double)]
    run.restype = i64
    return run


_SETTLED_AT_ONCE, _NEVER_SETTLED = -1, -2  # _metrics.c's settle codes
_ITAE_FROM = 0.0 - TIME_TOLERANCE  # itae()'s window from t0 = 0: t >= t0 - time_tolerance(t0)


def _compiled_summary(result) -> StepSummary | None:
    run = _compiled_pass()
    if run is None:
        return None
    cols = [result[name] for name in SUMMARY_COLUMNS]
    t, n = cols[0], len(cols[0])
    if n < 2 or any(c.dtype != np.float64 or c.ndim != 1 or len(c) != n for c in cols):
        return None
    pointers = (ctypes.c_void_p * len(cols))(*(c.ctypes.data for c in cols))
    strides = (ctypes.c_int64 * len(cols))(*(c.strides[0] for c in cols))
    out = (ctypes.c_double * 5)()
    cap = 16
    while True:
        starts, settles = (ctypes.c_int64 * cap)(), (ctypes.c_int64 * cap)()
        blocks = run(n, pointers, strides, 0.0, _ITAE_FROM, cap, starts, settles, out)
        if blocks <= cap:
            break
        cap = blocks
    max_error, itae_value, q_max, theta_max, min_dt = out
    t_first, t_last = float(t[0]), float(t[-1])
    finest = 2 * TIME_TOLERANCE * max(1.0, abs(t_first), abs(t_last))  # time_tolerance at either end, twice
    if blocks < 1 or math.isnan(q_max) or math.isnan(theta_max) or not min_dt > finest:
        return None

    def settled(start: int, code: int) -> float:
        if code == _SETTLED_AT_ONCE:
            return 0.0
        return math.inf if code == _NEVER_SETTLED else round(float(t[code] - t[start]), TIME_DIGITS)

    settling = max(settled(starts[k], settles[k]) for k in range(blocks))
    return StepSummary(max_error, settling, itae_value, q_max, theta_max)
