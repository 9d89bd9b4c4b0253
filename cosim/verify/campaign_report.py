"""The report's campaign section: per statistical requirement its estimate, interval, runs and
verdict, the distribution of its margins (histogram and empirical CDF) and its worst cases as
[[case]] blocks that reproduce them when pasted into a plan."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure as MplFigure

from cosim.base.document import Code, Document, Figure, Heading, Paragraph, Table
from cosim.verify.campaign import margins
from cosim.verify.cases import DRAWS, VALUELESS, Case
from cosim.verify.runner import Outcome
from cosim.verify.testplan import TestPlan
from cosim.verify.verdicts import shown


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                         ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value)


def case_block(case: Case, name: str | None = None) -> str:
    """The case as a [[case]] table: its start values (exact: floats by their shortest repr) and
    faults, so that a plan with it runs the same case."""
    lines = ["[[case]]", f"name = {_toml_value(name or case.name)}"]
    if case.start:
        lines.append("start = { " + ", ".join(f"{_toml_value(k)} = {_toml_value(v)}"
                                              for k, v in case.start.items()) + " }")
    for f in case.faults:  # only the keys its kind takes: a value unless stuck or nan, a seed if it draws
        lines += ["[[case.fault]]", f"variable = {_toml_value(f.variable)}", f"kind = {_toml_value(f.kind)}"]
        if f.kind not in VALUELESS:
            lines.append(f"value = {_toml_value(f.value)}")
        if f.kind in DRAWS:
            lines.append(f"seed = {_toml_value(f.seed)}")
        lines.append(f"start = {_toml_value(f.start)}")
        if math.isfinite(f.end):
            lines.append(f"end = {_toml_value(f.end)}")
    return "\n".join(lines)


def _margins_figure(path: Path, rid: str, values: np.ndarray) -> None:
    fig = MplFigure(figsize=(9, 3.4), layout="constrained")
    hist, cdf = fig.subplots(1, 2)
    hist.hist(values, bins=min(50, max(10, int(np.sqrt(values.size)))), color="#1f4e79")
    hist.set_xlabel("margin")
    hist.set_ylabel("runs")
    ordered = np.sort(values)
    cdf.step(ordered, np.arange(1, ordered.size + 1) / ordered.size, where="post", color="#1f4e79")
    cdf.set_xlabel("margin")
    cdf.set_ylabel("fraction of runs <= margin")
    for ax in (hist, cdf):
        ax.axvline(0.0, color="#c0392b", lw=1)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{rid}: margins over the runs (< 0: violated)", fontsize=10)
    png = io.BytesIO()
    fig.savefig(png, dpi=110, format="png")
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(png.getvalue())


def add_campaign(doc: Document, plan: TestPlan, outcomes: list[Outcome], data: dict, stage: Path) -> None:
    statistics = data["statistics"]
    if not statistics:
        return
    planned, ran = data["summary"]["cases_planned"], len(plan.cases)
    doc.add(Heading("Statistical requirements"), Paragraph(
        "Each is judged over the cases it applies to: satisfied when the lower bound of the exact "
        "(Clopper-Pearson) interval of P(satisfied) is at least the probability asked, violated when its upper "
        "bound is below it, undecided otherwise. A run that stopped before it could be judged counts as not "
        "satisfied." + (f" The campaign was sequential and decided after {ran} of {planned} cases "
                        f"({planned - ran} runs saved)." if ran < planned else "")),
        Table(["requirement", "asks", "runs", "satisfied", "estimate", "interval", "verdict", "as expected"],
              [[s["requirement"], f"P >= {shown(s['probability'])} at {shown(100 * s['confidence'])} %",
                str(s["runs"]), str(s["satisfied"]), shown(s["estimate"]),
                f"[{shown(s['interval'][0])}, {shown(s['interval'][1])}] ({shown(100 * s['level'])} %)",
                s["verdict"], "yes" if s["passed"] else f"NO: expected {s['expected']}"] for s in statistics]))
    by_index = {c.name: c for c in plan.cases}
    for s in statistics:
        q = next(q for q in plan.requirements if q.id == s["requirement"])
        found = margins(q, outcomes)
        doc.add(Heading(f"{q.id}: margins and worst cases", 3))
        if found:
            path = stage / "figures" / f"campaign-{re.sub(r'[^A-Za-z0-9._-]+', '_', q.id)}.png"
            _margins_figure(path, q.id, np.array([m for m, _ in found]))
            doc.add(Figure(path, f"{q.id}: histogram and empirical CDF of the margins of {len(found)} runs"))
        for k, w in enumerate(s["worst"], start=1):
            case = by_index[w["case"]]
            doc.add(Paragraph(f"Worst {k}: margin {shown(w['margin'])} ({w['case']})"),
                    Code(case_block(case, f"worst {k} of {q.id}: {case.name}")))
