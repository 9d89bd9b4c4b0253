"""What a case leaves in the output folder besides its verdicts, made where the case ran: its
run as CSV (as --results asks) and a figure per violated requirement that has one. Only these
bytes travel back to the process that writes the folder, never the run's rows, so what is held
at once does not grow with the plan (cosim.verify.verification)."""

from __future__ import annotations

import io
import os
import re
import tempfile

from cosim.results import save_csv
from cosim.verify.cases import Case
from cosim.verify.figures import draw, has_figure
from cosim.verify.requirements import Requirement
from cosim.verify.verdicts import VIOLATED, Run, Verdict

RESULTS = ("failing", "all", "none")  # which cases' runs are kept as CSV (a mission is ~25 MB of text)


def file_stem(case) -> str:
    """A case's files are named by its number in the plan (whatever --cases ran), then its name
    made safe: '003-sensor_bias'."""
    slug = re.sub(r"[^A-Za-z0-9._=-]+", "_", case.name).strip("_")[:80] or "case"
    return f"{case.number:03d}-{slug}"


def result_file(case) -> str:
    """The CSV of a case's run, in the output folder."""
    return f"results/{file_stem(case)}.csv"


def figure_file(case, requirement_id: str) -> str:
    return f"figures/{file_stem(case)}-{requirement_id}.png"


def as_expected(case: Case, verdicts: list[tuple[str, Verdict]]) -> bool:
    return all(v.verdict == case.expect.get(rid, "satisfied") for rid, v in verdicts)


def _csv(run: Run) -> bytes:
    """The run as the CSV cosim writes (cosim.results.save_csv: one formatter for every file)."""
    fd, name = tempfile.mkstemp(suffix=".csv")
    os.close(fd)
    try:
        save_csv(run.result, name)
        with open(name, "rb") as f:
            return f.read()
    finally:
        os.unlink(name)


def case_files(case: Case, requirements: tuple[Requirement, ...], run: Run, verdicts: list[tuple[str, Verdict]],
               keep: str, sources: dict) -> dict[str, bytes]:
    """Path in the output folder -> content: the CSV if `keep` (RESULTS) asks for it, and the
    figures of the violations."""
    files = {}
    if keep == "all" or (keep == "failing" and not as_expected(case, verdicts)):
        files[result_file(case)] = _csv(run)
    by_id = {q.id: q for q in requirements}
    for rid, verdict in verdicts:
        if verdict.verdict == VIOLATED and has_figure(by_id[rid], case):
            png = io.BytesIO()
            draw(png, by_id[rid], verdict, run, case, sources)
            files[figure_file(case, rid)] = png.getvalue()
    return files
