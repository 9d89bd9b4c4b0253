"""`cosim verify PLAN.toml`: run a test plan's cases and judge its requirements (docs/verify.md).
Exit 0 when every verdict is the one expected (satisfied, unless the case expects otherwise),
1 when any is not, 2 for a plan or an option that cannot be used."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from cosim.cli import error_text, show_messages
from cosim.errors import CosimError
from cosim.files import FolderRefused
from cosim.interrupts import interrupt_signal, interrupt_text, terminate_as_interrupt
from cosim.numbers import option_number
from cosim.resources import ResourceError
from cosim.scratch import temporary_root
from cosim.streams import finish, guarded, say
from cosim.system import SystemDescriptionError
from cosim.verify.testplan import PlanError, read_plan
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
    return p


def main(argv: list[str]) -> int:
    with guarded():
        args = parser().parse_args(argv)
        show_messages(("cosim",), "cosim verify")
        summary = None
        try:
            out = Path(args.out or f"{Path(args.plan).stem}_verify")
            with terminate_as_interrupt(), temporary_root("cosim verify"):
                plan = read_plan(args.plan).select(args.cases)
                summary = verify(plan, out, args.workers, args.dask, Path(args.junit) if args.junit else None,
                                 shlex.join(["cosim", "verify", *argv]), results=args.results)
            _print_summary(summary, args.junit)
            finish()
        except PlanError as exc:
            say(f"cosim verify: {exc}")
            return 2
        except (SystemDescriptionError, CosimError, FolderRefused, ResourceError, ValueError, OSError,
                RuntimeError) as exc:
            say(f"cosim verify: {error_text(exc)}")
            return 2
        except KeyboardInterrupt as exc:
            written = f"the results in {summary.out} are complete" if summary else "nothing written"
            say(f"cosim verify: {interrupt_text(exc)}; {written}")
            return 128 + interrupt_signal(exc)
    return 0 if summary.passed else 1


def _print_summary(summary, junit: str | None) -> None:
    s = summary.verdicts["summary"]
    counts = ", ".join(f"{s['verdicts'][v]} {v}" for v in VERDICTS)
    outcome = "all as expected" if summary.passed else f"{s['not_as_expected']} not as expected"
    print(f"{s['results']} verdicts over {s['cases']} cases ({counts}): {outcome}")
    for name in ("report.html", "report.md", "verdicts.json", "junit.xml"):
        print(summary.out / name)
    if junit:
        print(junit)
