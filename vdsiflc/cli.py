"""The `vdsiflc` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.master import CosimError
from vdsiflc.builder import DEFAULT_OUT, BuildError, build_all


def _cmd_build(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    fmus = build_all(Path(args.out), force=args.force)
    failed = False
    for path in fmus.values():
        problems = validate_fmu(str(path))
        print(path)
        for p in problems:
            print(f"  invalid: {p}", file=sys.stderr)
        failed |= bool(problems)
    return 1 if failed else 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from vdsiflc.simulate import simulate

    simulate(args.scenario, args.params, args.set, args.step, Path(args.out), baseline=not args.no_baseline)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vdsiflc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("build", help="build the FMUs (only what changed), validate them, print their paths")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"output folder (default: {DEFAULT_OUT})")
    p.add_argument("--force", action="store_true", help="rebuild even if nothing changed")
    p.set_defaults(func=_cmd_build)
    p = sub.add_parser("simulate", help="run a mission (default: the paper's) and compare with SIFLC-B")
    p.add_argument("--scenario", default="paper_mission", help="scenario name in models/scenarios/ or a .toml file")
    p.add_argument("--params", action="append", default=[], metavar="FILE.ssv",
                   help="controller parameter set(s) over Pareto solution 1 (repeatable, applied in order)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="one start value: a controller parameter, or plant.NAME (repeatable)")
    p.add_argument("--step", type=float, default=0.01, help="communication step [s] (default 0.01)")
    p.add_argument("--out", default=str(DEFAULT_OUT.parent / "simulate"), help="output folder")
    p.add_argument("--no-baseline", action="store_true", help="run VD-SIFLC only")
    p.set_defaults(func=_cmd_simulate)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (BuildError, FileNotFoundError, ValueError, CosimError) as exc:
        print(f"vdsiflc: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
