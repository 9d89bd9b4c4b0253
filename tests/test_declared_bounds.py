"""Declared bounds are the accepted domain: FMI 2.0's min and max are inclusive, so each
parameter set to its declared min, then to its max (one at a time, the rest at their
defaults), initialises and steps. Only the cross-parameter rules may refuse, with their own
message; just outside a bound the domain check refuses. Every variable reads as a finite
number, as importers require (OMSimulator refuses an infinite value)."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmu_driver import Slave

CROSS_PARAMETER_RULES = ("must be smaller than x_p", "must not exceed b", "must be at least one sample period",
                         "is shorter than one sample period")


def bounded(md):
    for v in md.modelVariables:
        if v.causality != "parameter" or v.type not in ("Real", "Integer"):
            continue
        for which in ("min", "max"):
            if getattr(v, which) is not None:
                yield v, which, float(getattr(v, which))


def run_with(unzipdir, md, name, value):
    s = Slave(str(unzipdir), md)
    try:
        s.set(**{name: value})
        s.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        for i in range(5):
            s.fmu.doStep(currentCommunicationPoint=i * 0.01, communicationStepSize=0.01)
        values = s.fmu.getReal([v.valueReference for v in md.modelVariables if v.type == "Real"])
        return None, values
    except FMICallException:
        return " | ".join(m for status, _, m in s.messages if status == 3), None
    finally:
        s.free()


@pytest.mark.parametrize("model", ["controller", "plant"])
def test_every_declared_bound_is_accepted(model, controller_dir, controller_md, plant_dir, plant_md):
    unzipdir, md = (controller_dir, controller_md) if model == "controller" else (plant_dir, plant_md)
    refused, cases = [], list(bounded(md))
    assert len(cases) >= 10
    for v, which, value in cases:
        error, values = run_with(unzipdir, md, v.name, value)
        if error is None:
            assert all(math.isfinite(x) for x in values), (v.name, which)
            continue
        assert "outside its domain" not in error, (v.name, which, error)
        assert any(rule in error for rule in CROSS_PARAMETER_RULES), (v.name, which, error)
        refused.append((v.name, which))
    # exactly what the rules say with the others at their defaults: tau >= h = 0.01, a1 = 4.07 <= b,
    # x_e = 0.003 < x_p
    assert set(refused) == ({("tau", "min"), ("b", "min"), ("x_p", "min")} if model == "controller" else set())


@pytest.mark.parametrize("model", ["controller", "plant"])
def test_just_outside_a_bound_is_refused_by_the_domain_check(model, controller_dir, controller_md, plant_dir,
                                                             plant_md):
    unzipdir, md = (controller_dir, controller_md) if model == "controller" else (plant_dir, plant_md)
    for v, which, value in bounded(md):
        outside = value - 1 if v.type == "Integer" and which == "min" else value + 1 if v.type == "Integer" else \
            np.nextafter(value, -math.inf if which == "min" else math.inf)
        s = Slave(str(unzipdir), md)
        try:
            with pytest.raises(FMICallException):
                s.set(**{v.name: outside})
            assert any("outside its domain" in m for _, _, m in s.messages), (v.name, which, s.messages)
        finally:
            s.free()


@pytest.mark.parametrize("model", ["controller", "plant"])
def test_every_start_value_and_bound_is_finite(model, controller_md, plant_md):
    md = controller_md if model == "controller" else plant_md
    for v in md.modelVariables:
        for attr in ("start", "min", "max"):
            text = getattr(v, attr)
            if text is not None and v.type == "Real":
                assert math.isfinite(float(text)), (v.name, attr, text)


RULE_CASES = {  # parameter sets on each side of each declared rule (the others at their defaults)
    "controller": [{"x_e": 0.02}, {"x_e": 0.0199}, {"a1": 10.1324}, {"a1": 10.1325}, {"a2": 10.1324},
                   {"a2": 10.1325}, {"tau": 0.01}, {"tau": 0.0099}, {"memory": 0.01}, {"memory": 0.0099},
                   {"memory": 0.0}, {"b": 9.0, "a1": 9.0, "a2": 9.5}, {"x_p": 0.01, "x_e": 0.01}],
    "mission": [{"ref_time[2]": 0.0}, {"ref_time[2]": 1e-6}, {"window_start[1]": 260.0},
                {"window_start[1]": 259.0}, {"window_end[1]": 561.0}, {"window_end[1]": 560.0},
                {"n_ref": 1, "ref_time[2]": -5.0}, {"n_windows": 0, "window_end[1]": 0.0}],
}


@pytest.mark.parametrize("model", ["controller", "mission"])
def test_the_declared_rules_are_the_fmus_rules(model, controller_dir, controller_md, fmus, tmp_path):
    """Each rule between parameters declared in vdsiflc/declarations (checked before anything is
    instantiated) refuses exactly what the built FMU refuses, in the FMU's words: the C checks
    generated from the same data (tests/test_rules.py) are the ones compiled in."""
    from fmpy import extract, read_model_description

    from vdsiflc.declarations import CONTROLLER, MISSION

    decl = {"controller": CONTROLLER, "mission": MISSION}[model]
    if model == "controller":
        unzipdir, md = controller_dir, controller_md
    else:
        unzipdir = extract(str(fmus["vdsiflc_mission"]), str(tmp_path / "mission"))
        md = read_model_description(unzipdir)
    outcomes = set()
    for values in RULE_CASES[model]:
        declared = decl.broken_rules(values)
        s = Slave(str(unzipdir), md)
        try:
            s.set(**values)
            s.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
            s.fmu.enterInitializationMode()
            s.fmu.exitInitializationMode()
            s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
            refused = None
        except FMICallException:
            refused = " | ".join(m for status, _, m in s.messages if status == 3)
        finally:
            s.free()
        assert bool(declared) == bool(refused), (values, declared, refused)
        # the FMU stops at the first broken rule; Python lists every one, in the same order
        assert declared[0] in refused if refused else True, (values, declared, refused)
        outcomes.add(bool(declared))
    assert outcomes == {True, False}
