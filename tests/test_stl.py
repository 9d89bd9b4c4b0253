"""The stl requirement kind (cosim.verify.stl): its robustness held to rtamt's discrete-time
offline monitor on random formulas over random signals (to 1e-12, at every sample, the end of
the trace included), its parser's precedence and error messages, and its verdicts on synthetic
runs (satisfied, violated with the first violation, undecided when the run stopped early), then
once through a real plan."""

from __future__ import annotations

import json
import math
import random

import numpy as np
import pytest
import synthetic_runs
from synthetic_runs import run_of

from cosim.verify import stl
from cosim.verify.requirements import KINDS, RequirementError, Stl
from cosim.verify.verdicts import SATISFIED, UNDECIDED, VIOLATED, RunError

PREDICATES = ["x <= {c}", "y >= {c}", "abs(x - y) < {c}", "x + (2 * y) > {c}", "{c} < x", "((x * y) - 0.5) <= {c}"]


def random_formula(rng: random.Random, depth: int, n: int, until_max: int) -> str:
    """A fully parenthesised formula (rtamt's precedence is not ours) over x and y: bounds up to
    15 samples, sometimes past the trace's end (n samples); until's up to until_max (rtamt's
    bounded until costs O(n b^2))."""
    if depth == 0 or rng.random() < 0.2:
        return rng.choice(PREDICATES).format(c=round(rng.uniform(-1.5, 1.5), 2))
    sub = lambda: random_formula(rng, depth - 1, n, until_max)
    k = rng.randrange(10)
    if k < 4:
        return f"(not ({sub()}))" if k == 0 else f"(({sub()}) {('and', 'or', 'implies')[k - 1]} ({sub()}))"
    unbounded = rng.random() < 0.2
    a = rng.randint(0, 15)
    if k < 7:
        op = "always" if k < 5 or k == 6 and rng.random() < 0.5 else "eventually"
        b = a + (rng.randint(0, 15) if rng.random() < 0.8 else rng.randint(n - 10, n + 30))
        return f"({op}({sub()}))" if unbounded else f"({op}[{a},{b}]({sub()}))"
    a = min(a, until_max)
    b = rng.randint(a, until_max)
    return f"(({sub()}) until ({sub()}))" if unbounded else f"(({sub()}) until[{a},{b}] ({sub()}))"


def rtamt_robustness(text: str, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    rtamt = pytest.importorskip("rtamt")  # the test extra's: without it, only the tests that need it skip
    spec = rtamt.StlDiscreteTimeSpecification()  # sampled each second: bounds in samples
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = text
    spec.parse()
    return np.array([v for _, v in spec.evaluate({"time": list(range(len(x))), "x": list(x), "y": list(y)})])


@pytest.mark.parametrize("seed, n, until_max, count", [(1, 300, 12, 80), (2, 300, 12, 80), (3, 40, 50, 100)])
def test_the_robustness_is_rtamts_at_every_sample_of_random_formulas(seed, n, until_max, count):
    rng = random.Random(seed)
    draws = np.random.default_rng(seed)
    for _ in range(count):
        text = random_formula(rng, 3, n, until_max)
        x, y = draws.normal(size=n), draws.normal(size=n)
        ours = stl.robustness(stl.parse(text), {"x": x, "y": y}, 1.0)
        np.testing.assert_allclose(ours, rtamt_robustness(text, x, y), rtol=0, atol=1e-12, err_msg=text)
        start = rng.randrange(n // 2)  # the verdict: the trace cut to what the formula reads, from the window's start
        run = run_of(np.arange(n) * 1.0, n - 1, x=x, y=y)
        v = Stl(id="R", formula=text, window=(float(start), n - 1.0)).evaluate(run)
        rho = stl.robustness(stl.parse(text), {"x": x[start:], "y": y[start:]}, 1.0)[0]
        assert v.margin == pytest.approx(rho, abs=1e-12) and (v.verdict == SATISFIED) == (rho >= 0), text


def test_what_a_stopped_run_could_still_become_is_bounded_by_the_interval():
    rng, draws = random.Random(5), np.random.default_rng(5)
    for _ in range(100):
        formula = stl.parse(random_formula(rng, 3, 60, 20))
        x, y = draws.normal(size=60), draws.normal(size=60)
        known = {"x": x[:30], "y": y[:30]}  # stopped after 30 of 60 samples
        upper = stl.robustness(formula, known, 1.0, length=60, side=1)
        lower = stl.robustness(formula, known, 1.0, length=60, side=-1)
        for scale in (0.1, 1.0, 1e6):
            rest = {name: np.concatenate([v[:30], scale * draws.normal(size=30)]) for name, v in known.items()}
            rho = stl.robustness(formula, rest, 1.0)
            assert np.all(lower <= rho) and np.all(rho <= upper), formula.text


def test_the_end_of_the_trace_cuts_each_window_as_rtamt_does():
    x = np.array([3.0, 1.0, 4.0, 1.0, 5.0])
    rob = lambda text: stl.robustness(stl.parse(text), {"x": x}, 1.0)
    np.testing.assert_array_equal(rob("always[1,2](x >= 0)"), [1, 1, 1, 5, math.inf])  # none left: +inf
    np.testing.assert_array_equal(rob("eventually[1,2](x >= 0)"), [4, 4, 5, 5, -math.inf])  # none left: -inf
    np.testing.assert_array_equal(rob("always(x >= 0)"), [1, 1, 1, 1, 5])
    # p = x - 2 = [1, -1, 2, -1, 3], q = x - 5 = [-2, -4, -1, -4, 0]; at 3 only m = 1 is left: min(q4, p3)
    np.testing.assert_array_equal(rob("(x >= 2) until[1,3] (x >= 5)"), [-1, -1, -1, -1, -math.inf])
    for text in ("always[1,2](x >= 0)", "eventually[1,2](x >= 0)", "(x >= 2) until[1,3] (x >= 5)"):
        np.testing.assert_array_equal(rob(text), rtamt_robustness(text, x, x))


def test_bounds_are_seconds_rounded_to_samples_of_the_step():
    draws = np.random.default_rng(7)
    x, y = draws.normal(size=200), draws.normal(size=200)
    seconds = stl.parse("always[0.03,0.07](x < 1) or ((x > y) until[0.01,0.05] (y > 0.5))")
    samples = stl.parse("always[3,7](x < 1) or ((x > y) until[1,5] (y > 0.5))")
    ours = stl.robustness(seconds, {"x": x, "y": y}, 0.01)
    np.testing.assert_array_equal(ours, stl.robustness(samples, {"x": x, "y": y}, 1.0))
    rounded = stl.parse("always[0.026,0.074](x < 1) or ((x > y) until[0.0149,0.0451] (y > 0.5))")
    np.testing.assert_array_equal(stl.robustness(rounded, {"x": x, "y": y}, 0.01), ours)  # to the nearest sample


@pytest.mark.parametrize("loose, parenthesised", [
    ("not x < 1 and y < 2 or x < 3 implies y < 4", "(((not (x < 1)) and (y < 2)) or (x < 3)) implies (y < 4)"),
    ("always[0,3] x < 1 and y < 2", "(always[0,3](x < 1)) and (y < 2)"),
    ("x < 1 until[0,2] y > 0 and x > -1", "((x < 1) until[0,2] (y > 0)) and (x > -1)"),
    ("x < 0 or y < 0 and x > 0.5", "(x < 0) or ((y < 0) and (x > 0.5))"),
    ("x > 0.2 and y < 0.1 until[0,3] y > 0.5 or x < -1",
     "((x > 0.2) and ((y < 0.1) until[0,3] (y > 0.5))) or (x < -1)"),
    ("-x + 2 * y - 1 >= abs(x) * 0.5", "((0 - x) + (2 * y)) - 1 >= (abs(x) * 0.5)"),
    ("eventually not always x < 0", "eventually(not (always(x < 0)))"),
])
def test_precedence_is_the_usual_one_and_rtamts(loose, parenthesised):
    draws = np.random.default_rng(3)
    values = {"x": draws.normal(size=50), "y": draws.normal(size=50)}
    ours = stl.robustness(stl.parse(loose), values, 1.0)
    np.testing.assert_array_equal(ours, stl.robustness(stl.parse(parenthesised), values, 1.0))
    if "-x" not in loose:  # rtamt's parser reads no unary minus
        np.testing.assert_array_equal(ours, rtamt_robustness(loose, values["x"], values["y"]))


def test_names_with_dots_the_delivered_prefix_and_quotes():
    f = stl.parse('abs(plant.z - mission.z_ref) <= 0.5 and delivered:controller.z < `odd name[1]` '
                  'or "always" > plant.and and plant.z > 0')
    assert f.signals() == ["plant.z", "mission.z_ref", "delivered:controller.z", "odd name[1]", "always", "plant.and"]


@pytest.mark.parametrize("text, problem", [
    ("always[0,10(abs(e) <= 0.5)", "at 12: expected ']' to close the '[' at 7, found '('"),
    ("always[0,10](abs(e) <= 0.5", "at 27: expected ')' to close the '(' at 13, found the end of the formula"),
    ("always[5,2](x < 1)", "at 7: [5, 2]: the upper bound is below the lower"),
    ("eventually[-1,2](x < 1)", "at 12: the bound -1 is negative"),
    ("x < 1 and", "at 10: expected a name, a number, abs(...), '-' or '(', found the end of the formula"),
    ("x == 1", "at 3: unexpected '=': the comparisons are <, <=, > and >="),
    ("x < 1 < 2", "at 7: a comparison cannot be compared again"),
    ("x + (y < 1) > 0", "at 5: '+' takes a term (a value), not a formula"),
    ("always(x)", "at 7: 'always' takes a formula (a comparison such as x <= 1), not a term"),
    ("plant.z", "at 1: a requirement takes a formula"),
    ("x < 1 y > 2", "at 7: expected the end of the formula (an operator is missing?), found 'y'"),
    ("x < `open", "at 5: unexpected '`': a quoted name is not closed"),
    ("x.y[1] < 0", "at 4: a name with other characters is quoted, `name` or \"name\", found '['"),
    ("x < 1 and y ~ 2", "at 13: unexpected '~': a name with other characters is quoted"),
    ("x < 1 until y < 1 until x > 0", "at 19: write (p until q) until r or p until (q until r)"),
    ("x < 1 implies y < 1 implies x > 0", "at 21: write (p implies q) implies r or p implies (q implies r)"),
    ("x < 1e400", "at 5: 1e400 is not a finite number"),
    ("(" * 50 + "x" + ")" * 50 + " < 1", "nested more than 40 deep"),
])
def test_a_formula_that_cannot_be_read_names_the_place_and_why(text, problem):
    found = stl.problems(text)
    assert len(found) == 1 and found[0].startswith("formula: at ") and problem in found[0], found


def test_every_problem_of_a_requirement_is_listed():
    with pytest.raises(RequirementError) as caught:
        KINDS["stl"](id="S", formula="always[-1,2](x < 1) and eventually[3,1](y > 2)")
    assert caught.value.problems == ["formula: at 8: the bound -1 is negative",
                                     "formula: at 35: [3, 1]: the upper bound is below the lower"]
    assert Stl(id="S", formula="always(abs(plant.z - mission.z_ref) <= 0.5)").signals() == ["plant.z", "mission.z_ref"]


# ------------------------------------------------------------------ verdicts on runs

H = 0.01


def grid(stop):
    return synthetic_runs.grid(stop, H)


def stopped(at):
    return RunError("model error", "plant", None, at, f"plant: fmi2DoStep returned Error at t = {at}")


def judge(formula, run, window=None):
    return Stl(id="S", formula=formula, window=window).evaluate(run)


def test_satisfied_with_the_robustness_as_margin():
    t = grid(20)
    v = judge("always[0,10](abs(e) <= 0.5)", run_of(t, 20, e=0.3 * np.sin(t)))
    assert v.verdict == SATISFIED and v.first_violation is None
    assert v.margin == pytest.approx(0.5 - 0.3 * np.abs(np.sin(t[t <= 10])).max(), abs=1e-15)


def test_a_top_level_always_is_violated_at_the_first_sample_its_body_is_negative():
    t = grid(10)
    v = judge("always(abs(e) <= 0.9)", run_of(t, 10, e=np.sin(t)))
    k = int(np.flatnonzero(np.abs(np.sin(t)) > 0.9)[0])
    assert v.verdict == VIOLATED and v.margin == pytest.approx(0.9 - np.abs(np.sin(t)).max())
    assert v.first_violation.time == t[k] and v.first_violation.value == pytest.approx(0.9 - abs(np.sin(t[k])))
    assert v.first_violation.bound == 0.0 and "the body of always" in v.note


def test_another_formula_is_violated_at_the_windows_start_and_the_window_is_the_trace():
    t = grid(10)
    run = run_of(t, 10, x=t)
    v = judge("eventually[0,2](x > 5)", run, window=(1.0, 9.0))
    assert v.verdict == VIOLATED and v.first_violation.time == pytest.approx(1.0)
    assert v.margin == pytest.approx(3.0 - 5.0)  # the greatest x in [1, 3]
    assert judge("eventually[0,2](x > 5)", run, window=(4.0, 9.0)).margin == pytest.approx(1.0)
    assert judge("always(x < 9.5)", run, window=(0.0, 9.0)).verdict == SATISFIED  # the trace ends at 9 s
    vacuous = judge("always[20,30](x < 0)", run)
    assert vacuous.verdict == SATISFIED and vacuous.margin == math.inf and "vacuous" in vacuous.note


def test_undecided_when_the_run_stopped_before_what_the_formula_reads():
    t = grid(4)  # the run stopped at 4 s of 10
    run = run_of(t, 10, stopped(4.0), x=np.minimum(t, 1.0))
    v = judge("always(x < 2)", run)
    assert v.verdict == UNDECIDED and v.margin == pytest.approx(1.0) and "at most" in v.note
    assert judge("eventually[0,8](x > 5)", run).verdict == UNDECIDED  # the rest could still reach 5
    assert judge("always[0,3](x < 2)", run).verdict == SATISFIED  # all it reads was reached
    broken = judge("always(x < 0.5)", run)  # already broken, whatever came after
    assert broken.verdict == VIOLATED and broken.first_violation.time == pytest.approx(0.51)
    assert judge("not eventually[0,8](x > 0.5)", run).verdict == VIOLATED  # x > 0.5 was reached: no future helps
    assert judge("always(x < 2)", run, window=(5.0, 10.0)).verdict == UNDECIDED  # never reached at all


def test_a_nan_in_what_the_formula_reads_breaks_it():
    t = grid(10)
    x = np.sin(t)
    x[321] = np.nan
    v = judge("not always(x > 5)", run_of(t, 10, x=x))
    assert v.verdict == VIOLATED and v.margin == -math.inf and v.first_violation.time == pytest.approx(3.21)
    assert judge("always[0,3](x < 5)", run_of(t, 10, x=x)).verdict == SATISFIED  # it reads to 3 s only


def test_through_a_plan_with_cosim_verify(fmus, tmp_path):
    from cosim.cli import main
    from cosim.verify.testplan import PlanError, read_plan
    from vdsiflc.commands.export import export as run_export

    out = tmp_path / "export"
    run_export(out)
    top = 'system = "uuv_depth_loop.ssp"\nstop_time = 4.0\nstep = 0.01\n'
    near = '[[requirement]]\nid = "NEAR"\nkind = "stl"\nformula = "always[0,2](abs(plant.z - mission.z_ref) <= 100)"\n'
    far = '[[requirement]]\nid = "FAR"\nkind = "stl"\nformula = \'always(`plant.z` < -1000)\'\n'
    (out / "bad.toml").write_text(top + far.replace("always(", "always[0,1(").replace("plant.z`", "plant.nope`"))
    with pytest.raises(PlanError) as caught:
        read_plan(out / "bad.toml")
    assert [p.split(": ", 1)[1] for p in caught.value.problems] == [
        "requirement[0] (FAR): formula: at 11: expected ']' to close the '[' at 7, found '('"]
    (out / "bad.toml").write_text(top + far.replace("plant.z`", "plant.nope`"))
    with pytest.raises(PlanError, match="plant has no variable 'nope'"):
        read_plan(out / "bad.toml")
    (out / "plan.toml").write_text(top + near + far)
    assert main(["verify", str(out / "plan.toml"), "--workers", "1", "--out", str(out / "v"), "--results", "none"]) == 1
    results = {r["requirement"]: r for r in json.loads((out / "v" / "verdicts.json").read_text())["results"]}
    assert results["NEAR"]["verdict"] == SATISFIED and 0 < results["NEAR"]["margin"] <= 100
    assert results["FAR"]["verdict"] == VIOLATED and results["FAR"]["first_violation"]["time"] == 0.0
