"""vdsiflc/_metrics.c, the tuning evaluation's one compiled pass, against its reference:
step_metrics in numpy, to the bit, on real runs and on hand-made signals that reach every
branch (steps, internal-wave windows inside a block and at its start, a block that never
settles, one that never leaves the band, more blocks than the first buffer holds), and the
cases it leaves to the reference (NaN, a grid finer than the time tolerance, not float64)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdsiflc.metrics import (
    SUMMARY_COLUMNS,
    StepSummary,
    _compiled_pass,
    _compiled_summary,
    _reference_summary,
    step_summary,
)
from vdsiflc.objectives import candidate_metrics


def test_the_pass_is_built():
    assert _compiled_pass() is not None  # pip install -e . compiled vdsiflc/_metrics.c


def same(a: StepSummary, b: StepSummary) -> bool:
    return all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b, strict=True))


def columns(t, z_ref, z, strong=None, q=None, theta=None) -> dict[str, np.ndarray]:
    n = len(t)
    strong = np.zeros(n) if strong is None else strong
    q = np.sin(t / 3) if q is None else q
    theta = 0.2 * np.cos(t / 7) if theta is None else theta
    return dict(zip(SUMMARY_COLUMNS, map(np.asarray, (t, z_ref, strong, z, q, theta)), strict=True))


def frame_views(cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The same columns as views into one row-major frame, as Simulation.run(columns=True) gives them."""
    frame = np.column_stack([cols[c] for c in SUMMARY_COLUMNS] + [np.zeros(len(cols["time"]))])
    return {c: frame[:, k] for k, c in enumerate(SUMMARY_COLUMNS)}


def mission(n_steps: int = 3, h: float = 0.01, block: float = 30.0, window: tuple | None = (12.0, 15.0)):
    t = np.arange(round(n_steps * block / h) + 1) * h
    k = np.minimum(t // block, n_steps - 1)
    z_ref = 10.0 + 5.0 * k
    t_in = t - k * block
    before = np.where(k == 0, 0.0, z_ref - 5.0)
    z = z_ref - (z_ref - before) * np.exp(-t_in / 2.5)
    strong = np.zeros_like(t) if window is None else ((t_in >= window[0]) & (t_in < window[1])).astype(float)
    return columns(t, z_ref, z, strong)


@pytest.mark.parametrize("case", ["one step", "windows", "window at a block's start", "never settles",
                                  "never leaves the band", "many blocks", "frame views", "structured"])
def test_the_pass_gives_the_references_bits(case):
    cols = {"one step": lambda: mission(1, window=None), "windows": lambda: mission(4),
            "window at a block's start": lambda: mission(3, window=(0.0, 5.0)),
            "never settles": lambda: mission(2, window=None, block=3.0),
            "never leaves the band": lambda: columns(np.arange(1001) * 0.1, np.full(1001, 5.0), np.full(1001, 5.0)),
            "many blocks": lambda: mission(40, block=2.0, window=(1.0, 1.5)),
            "frame views": lambda: frame_views(mission(3)),
            "structured": lambda: mission(3)}[case]()
    if case == "structured":
        r = np.zeros(len(cols["time"]), dtype=[(c, "f8") for c in SUMMARY_COLUMNS])
        for c in SUMMARY_COLUMNS:
            r[c] = cols[c]
        cols = r
    fast, ref = _compiled_summary(cols), _reference_summary(cols)
    assert fast is not None and same(fast, ref), (fast, ref)
    if case == "never settles":
        assert fast.settling_time == math.inf
    if case == "never leaves the band":
        assert fast.settling_time == 0.0 and fast.itae == 0.0


@settings(max_examples=150, deadline=None)
@given(st.integers(2, 3000), st.lists(st.integers(1, 2999), max_size=6), st.lists(st.integers(0, 2999), max_size=8),
       st.integers(0, 2**32 - 1), st.sampled_from([0.01, 0.1, 0.02]), st.sampled_from([0.0, 1e-3, 0.5]))
def test_random_signals_give_the_references_bits(n, steps, gate_edges, seed, h, noise):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * h
    z_ref = np.full(n, 10.0)
    for i in sorted(s for s in steps if s < n - 1):  # a step at the last sample is the reference's to refuse
        z_ref[i:] = z_ref[i - 1] + rng.choice([-5.0, 2.5, 7.0])
    z = z_ref - 3.0 * np.exp(-t / 3.0) + noise * rng.standard_normal(n)
    strong = np.zeros(n)
    edges = sorted(e for e in gate_edges if e < n)
    for a, b in zip(edges[::2], edges[1::2], strict=False):
        strong[a:b] = 1.0
    cols = columns(t, z_ref, z, strong, rng.standard_normal(n), rng.standard_normal(n))
    fast, ref = _compiled_summary(cols), _reference_summary(cols)
    assert fast is not None and same(fast, ref), (fast, ref)


def test_what_the_pass_leaves_to_the_reference():
    good = mission(2)
    nan_q = {**good, "plant.q": np.where(np.arange(len(good["time"])) == 7, np.nan, good["plant.q"])}
    fine = {**good, "time": good["time"] * 1e-9}
    single = {k: v.astype(np.float32) if k == "plant.z" else v for k, v in good.items()}
    for cols in (nan_q, fine, single):
        assert _compiled_summary(cols) is None
        assert same(step_summary(cols), _reference_summary(cols))
    last_step = {**good, "mission.z_ref": np.concatenate([good["mission.z_ref"][:-1], [99.0]])}
    assert _compiled_summary(last_step) is None  # the reference's extremum of an empty block refuses it
    with pytest.raises(ValueError):
        step_summary(last_step)


def test_a_non_finite_error_is_its_max():
    good = mission(2)
    for bad, want in ((np.nan, math.isnan), (np.inf, lambda x: x == math.inf)):
        z = good["plant.z"].copy()
        z[100] = bad
        s = step_summary({**good, "plant.z": z})
        assert want(s.max_error) and want(_reference_summary({**good, "plant.z": z}).max_error)


def test_candidate_metrics_of_a_run(tmp_path):
    from vdsiflc.depth_loop import DepthLoop
    from vdsiflc.scenario import load_scenario

    with DepthLoop() as loop:
        for scenario in ("tuning", "paper_mission"):
            s = load_scenario(scenario)
            r, cols = loop.run(s), loop.run(s, columns=True)
            assert same(_compiled_summary(cols), _reference_summary(r))
            m = candidate_metrics(r)
            assert m == candidate_metrics(cols) and m["settling_time"] > 0 and m["itae"] > 0
