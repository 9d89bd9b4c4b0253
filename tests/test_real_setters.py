"""Every Real (FMI 3.0: Float64) of every product FMU, set in every state of co-simulation to
its bounds, just past them, to a NaN and to the infinities: accepted exactly where the model
description's own rules say (the FMI standard's: outputs, locals and constants never; a fixed
parameter until initialisation ends; tunable parameters and inputs always; the value finite and
within [min, max]), read back unchanged where accepted. The wrappers decide the common case on a
fast path (a generated table, variable_info.h's FastRow) and every refusal on the general one;
this holds the table to the XML, through the FMUs' C functions as fmpy calls them."""

from __future__ import annotations

import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from test_fmi_robustness import Fmi2, Fmi3

from vdsiflc.product_fmus import build_all

MODELS = ("vdsiflc_controller", "vdsiflc_plant", "vdsiflc_mission")
STATES = ("instantiated", "initialization", "step")


def pairs(models=MODELS) -> list[tuple[int, str]]:
    return [(v, m) for v in (2, 3) for m in models]


def pair_id(p) -> str:
    return f"fmi{p[0]}-{p[1][8:]}"


@pytest.fixture(params=pairs(), ids=pair_id)
def instance(request, tmp_path):
    version, model = request.param
    fmu = build_all(fmi_version=version)[model]
    if version == 2:
        folder = extract(str(fmu), str(tmp_path))
        s = Fmi2(folder, read_model_description(folder), "setters")
    else:
        s = Fmi3(fmu, tmp_path)
    yield s
    s.free()


def enter(s, state: str) -> None:
    """Put the instance in `state` from wherever it is (an error state included)."""
    f = s.fmu
    f.reset()
    if state == "instantiated":
        return
    if state == "step":
        s.initialised()
    elif s.version == "2.0":
        f.setupExperiment(startTime=0.0, stopTime=10.0)
        f.enterInitializationMode()
    else:
        f.enterInitializationMode(startTime=0.0, stopTime=10.0)


def bound(text, default: float) -> float:
    return default if text in (None, "") else float(text)


def allowed(v, state: str, x: float) -> bool:
    """The model description's answer: may v be set to x in state?"""
    if v.causality not in ("parameter", "input") or v.variability == "constant":
        return False
    if v.variability == "fixed" and state == "step":
        return False
    return math.isfinite(x) and bound(v.min, -math.inf) <= x <= bound(v.max, math.inf)


def candidates(v) -> list[float]:
    lo, hi = bound(v.min, -math.inf), bound(v.max, math.inf)
    inside = [x for x in (lo, hi) if math.isfinite(x)] or [0.0]
    outside = [math.nextafter(x, -math.inf) for x in (lo,) if math.isfinite(x)]
    outside += [math.nextafter(x, math.inf) for x in (hi,) if math.isfinite(x)]
    return [*inside, *outside, math.nan, math.inf, -math.inf]


def test_every_real_is_settable_exactly_where_the_model_description_says(instance):
    s = instance
    reals = [v for v in s.md.modelVariables
             if v.type == s.real and v.causality != "independent" and not getattr(v, "dimensions", None)]
    assert len(reals) >= 3
    setter = s.fmu.setReal if s.version == "2.0" else s.fmu.setFloat64
    checked = accepted = 0
    for state in STATES:
        enter(s, state)
        for v in reals:
            for x in candidates(v):
                expected = allowed(v, state, x)
                try:
                    setter([v.valueReference], [x])
                    ok = True
                except FMICallException as exc:
                    assert exc.status == 3
                    ok = False
                assert ok == expected, (s.version, s.md.modelName, state, v.name, v.causality, v.variability, x)
                checked += 1
                if ok:
                    accepted += 1
                    if state == "step":  # read back as set (after initialisation: nothing to refresh)
                        assert s.reals([v.valueReference]) == [x]
                else:
                    enter(s, state)  # a refusal leaves the instance in its error state
    assert accepted and accepted < checked  # both kinds met


@pytest.mark.parametrize("instance", pairs(MODELS[:2]), ids=pair_id, indirect=True)  # the mission has no inputs
def test_a_call_that_mixes_an_accepted_and_a_refused_value_changes_nothing(instance):
    s = instance
    settable = [v for v in s.md.modelVariables if v.type == s.real
                and (v.causality == "input" or (v.causality == "parameter" and v.variability == "tunable"))]
    b = next(v for v in settable if v.min is not None or v.max is not None)
    a = next(v for v in settable if v is not b)
    bad = (math.nextafter(float(b.max), math.inf) if b.max is not None else math.nextafter(float(b.min), -math.inf))
    setter = s.fmu.setReal if s.version == "2.0" else s.fmu.setFloat64
    s.initialised()
    before = s.reals([a.valueReference, b.valueReference])
    assert allowed(a, "step", before[0] + 1.0) and not allowed(b, "step", bad)
    with pytest.raises(FMICallException):
        setter([a.valueReference, b.valueReference], [before[0] + 1.0, bad])
    assert s.reals([a.valueReference, b.valueReference]) == before  # read in the error state
