"""`cosim verify PLAN.toml`: run a test plan's cases and judge its requirements (docs/verify.md).
Exit 0 when every verdict is the one expected (satisfied, unless the case expects otherwise),
1 when any is not, 2 for a plan or an option that cannot be used."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from cosim.base import command_line
from cosim.base.number_text import option_number
from cosim.verify import estimate
from cosim.verify.testplan import read_plan
from cosim.verify.verdicts import VERDICTS
from cosim.verify.verification import RESULTS, verify


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim verify", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("plan", help="the test plan (TOML)")
    p.add_argument("--out", help="the folder for verdicts.json, junit.xml, report.md/.html, results/ "
                   "(default: <plan stem>_verify in this folder)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=option_number("Integer", minimum=1),
                       help="processes to run cases in (default: the machine's cores; 1: in this process)")
    where.add_argument("--dask", metavar="ADDR", help="a Dask scheduler address, or 'local' for a LocalCluster")
    p.add_argument("--junit", help="also write the JUnit XML here (a CI server's test report)")
    p.add_argument("--cases", metavar="GLOB", action="append",
                   help="run only the cases whose names match this glob (repeat for more)")
    p.add_argument("--results", choices=RESULTS, default="failing",
                   help="which cases' runs to keep as results/*.csv: those with a verdict not as expected "
                   "(default), all, or none")
    p.add_argument("--max-time", type=estimate.max_time, default=estimate.MAX_TIME, metavar="DURATION",
                   help="refuse a plan whose estimate (measured before it runs) is longer: seconds, or with "
                   "s, min or h (default: 1h)")
    command_line.debug_option(p)
    return p


def main(argv: list[str]) -> int:
    return command_line.run("cosim verify", parser(), argv, lambda args: _verify(args, argv),
                            lambda args: "cosim verify")


def _verify(args: argparse.Namespace, argv: list[str]) -> int:
    plan = read_plan(args.plan).select(args.cases)
    out = Path(args.out or f"{Path(args.plan).stem}_verify")
    summary = verify(plan, out, args.workers, args.dask, Path(args.junit) if args.junit else None,
                     shlex.join(["cosim", "verify", *argv]), results=args.results, max_time=args.max_time)
    _print_summary(summary, args.junit)
    return 0 if summary.passed else 1


def _print_summary(summary, junit: str | None) -> None:
    s = summary.verdicts["summary"]
    counts = ", ".join(f"{s['verdicts'][v]} {v}" for v in VERDICTS)
    outcome = "all as expected" if summary.passed else f"{s['not_as_expected']} not as expected"
    print(f"{s['results']} verdicts over {s['cases']} cases ({counts}): {outcome}")
    if s["cases"] < s["cases_planned"]:
        print(f"a sequential campaign: decided after {s['cases']} of {s['cases_planned']} cases "
              f"({s['cases_planned'] - s['cases']} runs saved)")
    for t in summary.verdicts["statistics"]:
        low, high = t["interval"]
        print(f"{t['requirement']}: {t['verdict']}{'' if t['passed'] else ' (NOT AS EXPECTED)'}: "
              f"{t['satisfied']} of {t['runs']} runs satisfied, P(satisfied) in [{low:.4g}, {high:.4g}] "
              f"at {100 * t['level']:.4g} %, asked >= {t['probability']:.4g}")
    for name in ("report.html", "report.md", "verdicts.json", "junit.xml"):
        print(summary.out / name)
    if junit:
        print(junit)
