"""What a verification leaves for machines: verdicts.json and a JUnit XML file.

verdicts.json: {"cases": [{name, number, start, faults, error, result}], "results": [{case, requirement,
verdict, expected, passed, first_violation: {time, value, bound} or null, margin, note}],
"summary": {...}}. It holds no timing, so the same plan gives the same file.

JUnit (as Jenkins and junitparser read it): a testsuite per case, a testcase per requirement
that applies to it; a verdict other than the expected one is a <failure> (with the time, the
value and the bound) or, when undecided, <skipped>; the suite's time is the case's wall time."""

from __future__ import annotations

import math
import os
from dataclasses import asdict
from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.base.output_file import head
from cosim.verify.campaign import statistical_results
from cosim.verify.runner import Outcome
from cosim.verify.testplan import TestPlan
from cosim.verify.verdicts import UNDECIDED, VERDICTS, Verdict, json_number, shown

JUNIT_GENERATOR = b"<!-- generator: cosim verify -->"  # how a JUnit file of ours is known again


def rows(plan: TestPlan, outcomes: list[Outcome]) -> list[dict]:
    """One row per (case, requirement that applies to it), in the plan's orders. A statistical
    requirement's row is a sample (expected: null): its test is over the cases (campaign)."""
    by_case = {o.case: o for o in outcomes}
    samples = {q.id for q in plan.requirements if q.statistical}
    out = []
    for case in plan.cases:
        outcome = by_case[case.name]
        for rid, verdict in outcome.verdicts:
            expected = None if rid in samples else case.expect.get(rid, "satisfied")
            out.append({"case": case.name, "requirement": rid, "verdict": verdict.verdict, "expected": expected,
                        "passed": expected is None or verdict.verdict == expected,
                        "first_violation": _violation(verdict), "margin": json_number(verdict.margin),
                        "note": verdict.note})
    return out


def _violation(verdict: Verdict) -> dict | None:
    v = verdict.first_violation
    if v is None:
        return None
    return {"time": json_number(v.time), "value": json_number(v.value), "bound": json_number(v.bound)}


def _fault(f) -> dict:
    d = asdict(f)
    d["end"] = None if math.isinf(f.end) else f.end
    return d


def verdicts_json(plan: TestPlan, outcomes: list[Outcome], planned: int | None = None) -> dict:
    """planned: the cases of the whole plan (a sequential campaign runs its first len(plan.cases))."""
    by_case = {o.case: o for o in outcomes}
    results = rows(plan, outcomes)
    planned = len(plan.cases) if planned is None else planned
    statistics = [{k: (json_number(v) if isinstance(v, float) else v) for k, v in s.items()}
                  for s in statistical_results(plan, outcomes, planned)]
    for s in statistics:
        s["interval"] = [json_number(x) for x in s["interval"]]
    counts = {v: sum(r["verdict"] == v for r in results) for v in VERDICTS}
    cases = []
    for case in plan.cases:
        o = by_case[case.name]
        error = None if o.error is None else {**asdict(o.error), "time": json_number(o.error.time)}
        cases.append({"name": case.name, "number": case.number, "start": case.start,
                      "faults": [_fault(f) for f in case.faults], "error": error, "result": o.kept})
    # paths relative to the plan's folder: the same plan gives the same file wherever it lies
    system = Path(os.path.relpath(plan.system_path, plan.path.parent)).as_posix()
    return {"plan": plan.path.name, "system": system, "stop_time": plan.stop_time, "step": plan.step,
            "method": plan.method, "cases": cases, "results": results, "statistics": statistics,
            "summary": {"cases": len(plan.cases), "cases_planned": planned, "results": len(results),
                        "verdicts": counts,
                        "not_as_expected": sum(not r["passed"] for r in [*results, *statistics]),
                        "passed": all(r["passed"] for r in [*results, *statistics])}}


def junit_xml(plan: TestPlan, outcomes: list[Outcome], statistics: list[dict] = ()) -> bytes:
    """A testsuite per case (its requirements that are not statistical), and one for the
    statistical requirements, a testcase each."""
    by_case = {o.case: o for o in outcomes}
    results = [r for r in rows(plan, outcomes) if r["expected"] is not None]
    by_suite: dict[str, list[dict]] = {}
    for r in results:
        by_suite.setdefault(r["case"], []).append(r)
    root = ET.Element("testsuites", name=plan.path.stem)
    totals = dict(tests=0, failures=0, skipped=0, errors=0, time=0.0)
    if statistics:
        _statistics_suite(root, plan, statistics, totals)
    for case in plan.cases:
        o = by_case[case.name]
        mine = by_suite.get(case.name, [])
        if not mine:
            continue
        failures = sum(not r["passed"] and r["verdict"] != UNDECIDED for r in mine)
        skipped = sum(not r["passed"] and r["verdict"] == UNDECIDED for r in mine)
        suite = ET.SubElement(root, "testsuite", name=case.name, tests=str(len(mine)), failures=str(failures),
                              errors="0", skipped=str(skipped), time=f"{o.seconds:.3f}")
        for r in mine:
            _testcase(suite, plan, case.name, r)
        for key, value in (("tests", len(mine)), ("failures", failures), ("skipped", skipped), ("time", o.seconds)):
            totals[key] += value
    for key, value in totals.items():
        root.set(key, f"{value:.3f}" if key == "time" else str(value))
    ET.indent(root)
    declaration, _, body = ET.tostring(root, encoding="utf-8", xml_declaration=True).partition(b"\n")
    return b"\n".join([declaration, JUNIT_GENERATOR, body]) + b"\n"


def _statistics_suite(root: ET.Element, plan: TestPlan, statistics: list[dict], totals: dict) -> None:
    failures = sum(not s["passed"] and s["verdict"] != UNDECIDED for s in statistics)
    skipped = sum(not s["passed"] and s["verdict"] == UNDECIDED for s in statistics)
    suite = ET.SubElement(root, "testsuite", name="statistical requirements", tests=str(len(statistics)),
                          failures=str(failures), errors="0", skipped=str(skipped), time="0.000")
    for s in statistics:
        test = ET.SubElement(suite, "testcase", classname=f"{plan.path.stem}.statistical", name=s["requirement"],
                             time="0")
        low, high = (shown(x) for x in s["interval"])
        text = (f"P(satisfied) >= {shown(s['probability'])} at {shown(100 * s['confidence'])} % confidence: "
                f"{s['satisfied']} of {s['runs']} runs satisfied, interval [{low}, {high}]: {s['verdict']}")
        if s["passed"]:
            ET.SubElement(test, "system-out").text = text
        elif s["verdict"] == UNDECIDED:
            ET.SubElement(test, "skipped", message=f"undecided (expected {s['expected']}): {text}")
        else:
            ET.SubElement(test, "failure", type=s["verdict"], message=f"{s['verdict']} (expected {s['expected']})"
                          ).text = text
    for key, value in (("tests", len(statistics)), ("failures", failures), ("skipped", skipped)):
        totals[key] += value


def written_junit(path) -> bool:
    """Whether path is a JUnit file cosim verify wrote (its generator comment, after the XML
    declaration): the file rule's test before --junit replaces a file (cosim.base.output_file)."""
    lines = head(Path(path), 512).split(b"\n")
    return len(lines) > 2 and lines[0].startswith(b"<?xml") and lines[1] == JUNIT_GENERATOR


def _testcase(suite: ET.Element, plan: TestPlan, case: str, r: dict) -> None:
    test = ET.SubElement(suite, "testcase", classname=f"{plan.path.stem}.{case}", name=r["requirement"], time="0")
    if r["passed"]:
        if r["verdict"] != "satisfied":
            ET.SubElement(test, "system-out").text = f"{r['verdict']}, as expected: {r['note']}"
        return
    v = r["first_violation"]
    if r["verdict"] == UNDECIDED:
        ET.SubElement(test, "skipped", message=f"undecided (expected {r['expected']}): {r['note']}")
        return
    where = "" if v is None else (f" at t = {shown(v['time'])} s, value {shown(v['value'])}"
                                  + (f", bound {shown(v['bound'])}" if v["bound"] is not None else ""))
    failure = ET.SubElement(test, "failure", type=r["verdict"],
                            message=f"{r['verdict']} (expected {r['expected']}){where}")
    failure.text = r["note"]
