"""The rules between parameters, declared once (vdsiflc.fmu.rules): Python evaluates them as the
specification writes them, the C checks generated from them say what Python says, and no rule
is written by hand in fmu_src/. tests/test_declared_bounds.py holds them to the built FMUs."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vdsiflc.declarations import CONTROLLER, MISSION, PLANT
from vdsiflc.fmu.builder import fmi_headers_dir
from vdsiflc.fmu.c_interface import header, source
from vdsiflc.fmu.declaration import ModelDeclaration, Variable
from vdsiflc.fmu.rules import Rule
from vdsiflc.fmu.versions import FMI2
from vdsiflc.paths import FMU_SRC

C_DIR = Path(__file__).parent / "c"
DECLS = {"controller": CONTROLLER, "mission": MISSION, "plant": PLANT}


def _controller_reference(v: dict) -> list[str]:
    """docs/models.md's rules, written out independently of the declaration."""
    broken = [("x_e < x_p", not v["x_e"] < v["x_p"]), ("a1 <= b", v["a1"] > v["b"]), ("a2 <= b", v["a2"] > v["b"]),
              ("tau >= h", v["tau"] < v["h"]), ("memory", v["memory"] != 0 and v["memory"] < v["h"])]
    return [name for name, bad in broken if bad]


def _mission_reference(v: dict) -> list[tuple[str, int]]:
    ref = [v[f"ref_time[{k}]"] for k in range(1, v["n_ref"] + 1)]
    start = [v[f"window_start[{k}]"] for k in range(1, v["n_windows"] + 1)]
    end = [v[f"window_end[{k}]"] for k in range(1, v["n_windows"] + 1)]
    return ([("ref_time does not increase", k + 1) for k in range(1, len(ref)) if ref[k] <= ref[k - 1]]
            + [("window_start is not before", k + 1) for k in range(len(start)) if start[k] >= end[k]]
            + [("overlaps", k + 1) for k in range(1, len(start)) if end[k - 1] > start[k]])


def _cases(model: str, n: int, seed: int = 7) -> list[dict]:
    """Parameter sets on and near the rules' boundaries: values from small pools, so that ties
    (where < and <= differ) are frequent."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        if model == "controller":
            case = {name: float(rng.choice(pool)) for name, pool in (
                ("x_e", [0.01, 0.0199, 0.02]), ("x_p", [0.01, 0.02, 0.5]), ("a1", [9.0, 9.5, 10.1325]),
                ("a2", [9.0, 9.5, 10.1325]), ("b", [9.0, 9.5, 10.1325]), ("tau", [0.0099, 0.01, 0.02]),
                ("h", [0.005, 0.01, 0.02]), ("memory", [0.0, 0.0099, 0.01, 0.05]))}
        elif model == "mission":
            case = {"n_ref": int(rng.integers(1, 17)), "n_windows": int(rng.integers(0, 17))}
            for name in ("ref_time", "window_start", "window_end"):
                times = np.sort(rng.integers(0, 40, 16)) + rng.choice([0, 0, 0, -3, 0.5], 16)
                case |= {f"{name}[{k + 1}]": float(t) for k, t in enumerate(times)}
        else:
            case = {}
        cases.append(case)
    return cases


def _with_starts(decl: ModelDeclaration, values: dict) -> dict:
    return {v.name: v.start for v in decl.variables if v.causality == "parameter"} | values


def test_the_controllers_rules_break_where_the_specification_says():
    for values in _cases("controller", 400):
        names = [r.text for r in CONTROLLER.rules if r.broken(_with_starts(CONTROLLER, values))]
        assert [n.partition(" ")[0] if n.startswith("memory") else n for n in names] == [
            "memory" if n == "memory" else n for n in _controller_reference(values)], values


def test_the_missions_rules_break_at_every_breakpoint_the_specification_says():
    seen = 0
    for values in _cases("mission", 400):
        got = MISSION.broken_rules(values)
        expected = _mission_reference(_with_starts(MISSION, values))
        assert len(got) == len(expected), (values, got)
        for message, (words, k) in zip(got, expected, strict=True):
            assert message.startswith(f"breakpoint {k}: ") and words in message, (message, words, k)
        seen += bool(got)
    assert 50 < seen < 400  # both outcomes, often


def test_a_message_shows_its_values_as_c_shows_them():
    v = _with_starts(CONTROLLER, {"x_e": 1 / 3, "x_p": 1e-7})
    assert CONTROLLER.broken_rules(v) == ["x_e = 0.333333 must be smaller than x_p = 1e-07"]
    assert CONTROLLER.broken_rules({"memory": 0.001}) == [
        "memory = 0.001 s is shorter than one sample period h = 0.01 s"]
    assert CONTROLLER.broken_rules({"memory": 0.0}) == []  # full memory: the rule's exception


@pytest.fixture(scope="module")
def rule_programs(tmp_path_factory) -> dict[str, Path]:
    """tests/c/rule_checks.c against each FMU's generated interface, compiled once."""
    programs = {}
    for model, decl in DECLS.items():
        folder = tmp_path_factory.mktemp(model)
        (folder / "model_interface.h").write_text(header(decl, FMI2))
        (folder / "model_interface.c").write_text(source(decl, FMI2))
        programs[model] = folder / "rule_checks"
        subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", f"-I{folder}",
                        f"-I{fmi_headers_dir()}", f"-I{FMU_SRC / 'fmi'}", str(C_DIR / "rule_checks.c"),
                        str(folder / "model_interface.c"), "-lm", "-o", str(programs[model])],
                       check=True, capture_output=True, text=True)
    return programs


@pytest.mark.parametrize("model", list(DECLS))
def test_the_generated_c_checks_say_what_python_says(model, rule_programs):
    decl = DECLS[model]
    cases = _cases(model, 600) + [{}]  # the declared starts keep every rule
    lines = [" ".join(f"{k}={v!r}" for k, v in c.items()) for c in cases]
    out = subprocess.run([str(rule_programs[model])], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, check=True).stdout.splitlines()
    assert len(out) == len(cases)
    for values, line in zip(cases, out, strict=True):
        merged = _with_starts(decl, values)
        at_init = decl.broken_rules(values)
        before_step = [why for r in decl.tunable_rules() for why in r.broken(merged)]
        # C stops at the first broken rule; Python lists them all, in the same order
        assert line.split("\t") == [at_init[0] if at_init else "ok", before_step[0] if before_step else "ok"]
    assert out[-1] == "ok\tok"


def test_which_rules_are_checked_before_every_step():
    """A master may change tunable parameters between steps; h and memory are fixed."""
    assert [r.text for r in CONTROLLER.tunable_rules()] == ["x_e < x_p", "a1 <= b", "a2 <= b"]
    assert MISSION.tunable_rules() == [] and PLANT.rules == ()


def test_no_rule_is_written_by_hand_in_the_c_sources():
    c_text = "\n".join(p.read_text() for p in FMU_SRC.rglob("*.[ch]"))
    for decl in DECLS.values():
        for rule in decl.rules:
            words = max(re.split(r"\{\w+\}", rule.message), key=len).strip()
            assert len(words) > 10 and words not in c_text, words


def _declaration(*rules: Rule) -> ModelDeclaration:
    table = tuple(Variable(f"t[{k}]", "Real", "parameter", "fixed", "a table", start=float(k)) for k in (1, 2, 3))
    return ModelDeclaration(
        "m", "m", "m", "0", (Variable("a", "Real", "parameter", "tunable", "a", start=0.0),
                             Variable("n", "Integer", "parameter", "fixed", "n", start=2, min=0, max=3),
                             Variable("big", "Integer", "parameter", "fixed", "n", start=2, min=0, max=4),
                             Variable("y", "Real", "output", "discrete", "y"), *table),
        (), (), (), False, 0.1, 1.0, rules=rules)


@pytest.mark.parametrize("make,words", [
    (lambda: Rule("a", "=<", "a", "a"), "operator '=<'"),
    (lambda: Rule("t[k]", "<", "a", "t"), "no range for k"),
    (lambda: Rule("a", "<", "0", "a = {a}, b = {b}"), "['b']"),
    (lambda: _declaration(Rule("a", "<", "nope", "a")), "'nope', not a parameter"),
    (lambda: _declaration(Rule("a", "<", "y", "a")), "'y', not a parameter"),
    (lambda: _declaration(Rule("t[k]", "<", "t[k-1]", "k", over=(1, "n"))), "t[k-1] is not an element"),
    (lambda: _declaration(Rule("t[k]", "<", "a", "k", over=(1, "big"))), "t[k] is not an element"),
    (lambda: _declaration(Rule("t[k]", "<", "a", "k", over=(1, "a"))), "not an Integer parameter"),
])
def test_a_rule_that_does_not_fit_is_refused_when_it_is_declared(make, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        make()


def test_a_rule_over_a_table_reads_inside_it():
    decl = _declaration(Rule("t[k-1]", "<", "t[k]", "t {k} does not increase", over=(2, "n")),
                        Rule("t[k]", "<=", "a", "t[{k}] exceeds a = {a}", over=(1, "n")))
    assert decl.broken_rules({}) == ["t[1] exceeds a = 0", "t[2] exceeds a = 0"]  # n = 2: t[3] unread
    assert decl.broken_rules({"a": 5.0}) == []
    assert decl.broken_rules({"a": 5.0, "t[2]": 0.5, "n": 3}) == ["t 2 does not increase"]
