"""What a verification leaves for people: report.md and a self-contained report.html, from one
document (cosim.base.document): the outcome, the requirements, the requirements-by-cases table, the
tightest margin of each requirement, the cases' faults and errors, and the figures."""

from __future__ import annotations

import math
from pathlib import Path

from cosim.base.document import Bullets, Document, Figure, Heading, Paragraph, Table
from cosim.base.number_text import format_number
from cosim.verify.campaign_report import add_campaign
from cosim.verify.outputs import rows
from cosim.verify.runner import Outcome
from cosim.verify.testplan import TestPlan
from cosim.verify.verdicts import SATISFIED, UNDECIDED, VIOLATED, shown

MARK = {SATISFIED: "satisfied", VIOLATED: "violated", UNDECIDED: "undecided"}  # the verdicts, in order
MAX_ROWS = 100  # a campaign's tables list at most this many cases: verdicts.json has every one


def _cell(r: dict) -> str:
    """A table cell that a reader cannot misread: the verdict, whether it was the one expected
    (an expected violation is a pass of the test, and says so), the margin and where it broke."""
    if r["expected"] is None:  # a run of a statistical requirement: a sample, judged over the cases
        text = f"{r['verdict']} (a sample)"
    elif r["passed"]:
        text = "pass" if r["verdict"] == SATISFIED else f"{r['verdict']}, as expected"
    else:
        text = f"NOT AS EXPECTED: {r['verdict']}, expected {r['expected']}"
    details = [f"margin {shown(r['margin'])}"] if r["margin"] is not None else []
    if r["first_violation"] is not None:
        details.append(f"first at {shown(r['first_violation']['time'])} s")
    return f"{text} ({', '.join(details)})" if details else text


def build(plan: TestPlan, outcomes: list[Outcome], figures: dict, wall: float, command: str,
          scenarios: dict[str, str], data: dict, stage: Path) -> Document:
    """figures: (case, requirement id) -> the PNG drawn for it; scenarios: case -> its OSP
    scenario file, or why it has none (cosim.verify.osp); data: verdicts.json's; stage: the
    folder the report goes into (the campaign's figures are drawn there)."""
    results = rows(plan, outcomes)
    failed = [r for r in results if not r["passed"]]
    doc = Document(f"Verification: {plan.path.name}")
    wrong = data["summary"]["not_as_expected"]
    headline = "ALL AS EXPECTED" if data["summary"]["passed"] else (
        f"{wrong} OF {len(results) + len(data['statistics'])} NOT AS EXPECTED")
    counts = ", ".join(f"{sum(r['verdict'] == v for r in results)} {v}" for v in MARK)
    doc.add(Paragraph(plan.description or f"The requirements of {plan.path.name} over {plan.system_path.name}."),
            Paragraph(f"{headline}: "
                      f"{len(plan.cases)} cases x {len(plan.requirements)} requirements, {len(results)} verdicts "
                      f"({counts}); "
                      f"{format_number(plan.stop_time)} s in steps of {format_number(plan.step)} s "
                      f"({plan.method}), {wall:.1f} s wall time."),
            Paragraph(f"Command: {command}"))
    doc.add(Heading("Requirements"),
            Table(["id", "kind", "what it asks", "cases"],
                  [[q.id, q.kind or type(q).__name__.lower(), q.text, ", ".join(q.cases)] for q in plan.requirements]))
    ids = [q.id for q in plan.requirements]
    by = {(r["case"], r["requirement"]): r for r in results}
    doc.add(Heading("Verdicts"),
            Paragraph("Each cell: the verdict and whether it is the one the case expects ('pass': satisfied as "
                      "expected; 'violated, as expected': a fault case that broke the requirement as it must; "
                      "'NOT AS EXPECTED': a failed test), then the margin (how far from failing, in the "
                      "requirement's unit: >= 0 satisfied; negative by as much as the worst break) and the time of "
                      "the first violation. '-': the requirement does not apply."),
            *_verdict_table(plan, ids, by, {r["case"] for r in failed}))
    if failed:
        doc.add(Heading("Not as expected"),
                Bullets([f"{r['case']} / {r['requirement']}: {r['verdict']} (expected {r['expected']}): {r['note']}"
                         for r in failed[:MAX_ROWS]]
                        + ([f"... and {len(failed) - MAX_ROWS} more (verdicts.json has every one)"]
                           if len(failed) > MAX_ROWS else [])))
    add_campaign(doc, plan, outcomes, data, stage)
    doc.add(Heading("Tightest margins"), Table(["requirement", "smallest margin", "in case", "verdicts"],
                                               [_tightest(rid, results) for rid in ids]))
    _cases_section(doc, plan, outcomes)
    if scenarios:
        doc.add(Heading("The faults in libcosim"), Paragraph(
            "The cases whose faults an OSP scenario expresses have one; loaded into libcosim's scenario manager "
            "before the first step, it gives this verification's results in Jacobi mode."),
                Table(["case", "OSP scenario"], [[case, file] for case, file in scenarios.items()]))
    if figures:
        doc.add(Heading("Violations"))
        for (case, rid), path in figures.items():
            r = by[(case, rid)]
            doc.add(Figure(Path(path), f"{rid} on {case}: {r['note']}"))
    return doc


def _verdict_table(plan: TestPlan, ids: list[str], by: dict, failing: set[str]) -> list:
    """The requirements-by-cases table; a campaign's (over MAX_ROWS cases) shows only the cases
    with a verdict not as expected, the first MAX_ROWS of them: verdicts.json has every one."""
    cases = list(plan.cases)
    note = []
    if len(cases) > MAX_ROWS:
        shown_cases = [c for c in cases if c.name in failing][:MAX_ROWS]
        note = [Paragraph(f"{len(cases)} cases: the table shows the {len(shown_cases)} with a verdict not as "
                          f"expected (at most {MAX_ROWS}); verdicts.json has every case's.")]
        cases = shown_cases
    return [*note, Table(["case", *ids], [[c.name, *(_cell(by[(c.name, i)]) if (c.name, i) in by else "-"
                                                      for i in ids)] for c in cases])]


def _tightest(rid: str, results: list[dict]) -> list[str]:
    mine = [r for r in results if r["requirement"] == rid]
    margins = [r for r in mine if r["margin"] is not None and r["verdict"] == SATISFIED]
    counts = ", ".join(f"{n} {v}" for v in MARK if (n := sum(r["verdict"] == v for r in mine)))
    if not margins:
        return [rid, "-", "-", counts]
    low = min(margins, key=lambda r: r["margin"])
    return [rid, shown(low["margin"]), low["case"], counts]


def _cases_section(doc: Document, plan: TestPlan, outcomes: list[Outcome]) -> None:
    by_case = {o.case: o for o in outcomes}
    faulted = [c for c in plan.cases if c.faults]
    if faulted:
        doc.add(Heading("Faults"), Paragraph(
            "A fault changes what crosses a connection: the FMUs' own values are what the requirements read; "
            "what the fault delivered is recorded as delivered:<variable> beside them."),
            Table(["case", "variable", "kind", "value", "seed", "active"],
                  [[c.name, f.variable, f.kind, shown(f.value), str(f.seed),
                    f"{shown(f.start)} s to {'the end' if math.isinf(f.end) else f'{shown(f.end)} s'}"]
                   for c in faulted for f in c.faults]))
    errors = [(c.name, by_case[c.name].error) for c in plan.cases if by_case[c.name].error is not None]
    if errors:
        doc.add(Heading("Runs that stopped on an error"),
                Bullets([f"{name}: at t = {shown(e.time)} s, {e.kind}: {e.message}" for name, e in errors]))
