"""The `vdsiflc` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.base import command_line
from cosim.base.number_text import option_number
from cosim.base.refusal import Refusal
from vdsiflc._version import __version__
from vdsiflc.fmu.builder import WIN64_CC, fmu_platforms, win64_compiler
from vdsiflc.fmu.versions import FMI_VERSIONS
from vdsiflc.paths import OUTPUT_ROOT
from vdsiflc.product_fmus import DEFAULT_OUT, build_all
from vdsiflc.tuning.config import DEFAULT_CONFIG, DEFAULT_GENS, DEFAULT_POP, DEFAULT_SEED

integer = option_number("Integer")


def _cmd_build(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    fmus = [path for version in FMI_VERSIONS for path in build_all(Path(args.out), args.force, version).values()]
    if not win64_compiler():
        print(f"note: no Windows binaries: the cross compiler {WIN64_CC} is not installed "
              "(Debian: apt-get install gcc-mingw-w64-x86-64)", file=sys.stderr)
    failed = False
    for path in fmus:
        problems = validate_fmu(str(path))
        print(f"{path}  [{', '.join(fmu_platforms(path))}]")
        for p in problems:
            print(f"  invalid: {p}", file=sys.stderr)
        failed |= bool(problems)
    return 1 if failed else 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from vdsiflc.commands.simulate import simulate

    simulate(args.scenario, args.params, args.set, args.step, Path(args.out), baseline=not args.no_baseline,
             fmi_version=args.fmi, formats=("csv", "mat") if args.format == "mat" else ("csv",))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from vdsiflc.commands.export import export

    out = Path(args.out)
    files = export(out, args.scenario, args.params, progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(f"{out}: {len(files)} files; read {out / 'README.md'}")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from vdsiflc.commands.tune import tune

    if args.resume:
        fixed = [f"--{name}" for name in ("config", "pop", "gens", "seed") if getattr(args, name) is not None]
        if fixed:
            raise Refusal(f"{', '.join(fixed)}: a resumed run keeps the settings it was started with")
    default = lambda value, fallback: fallback if value is None else value
    tune(default(args.config, DEFAULT_CONFIG), default(args.pop, DEFAULT_POP), default(args.gens, DEFAULT_GENS),
         default(args.seed, DEFAULT_SEED),
         args.workers, args.dask, Path(args.out), Path(args.resume) if args.resume else None, force=args.force)
    return 0


def _cmd_pick(args: argparse.Namespace) -> int:
    from vdsiflc.commands.pick import parse_pairs, pick, pick_output, write_pick

    out = Path(args.out) if args.out else Path(args.run_dir) / "picked.ssv"
    pick_output(Path(args.run_dir), out, "--out" if args.out else "--out (default RUN_DIR/picked.ssv)").check()
    row = pick(Path(args.run_dir), args.index, parse_pairs(args.weights, "weights") or None,
               parse_pairs(",".join(args.max), "max"))
    write_pick(Path(args.run_dir), row, out)
    print(", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in row.items()))
    print(out)
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from vdsiflc.commands.reproduce import reproduce

    reproduce(Path(args.out), quick=args.quick, tune_dir=Path(args.tune_dir) if args.tune_dir else None,
              progress=lambda line: print(line, file=sys.stderr, flush=True))
    return 0


def _build_parser(sub) -> None:
    p = sub.add_parser("build", help="build the FMI 2.0 and FMI 3.0 FMUs (only what changed), validate them, "
                       "print their paths")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"output folder (default: {DEFAULT_OUT})")
    p.add_argument("--force", action="store_true", help="rebuild even if nothing changed")
    p.set_defaults(func=_cmd_build)


def _simulate_parser(sub) -> None:
    p = sub.add_parser("simulate", help="run a mission (default: the paper's) and compare with SIFLC-B")
    p.add_argument("--scenario", default="paper_mission", help="scenario name in models/scenarios/ or a .toml file")
    p.add_argument("--params", action="extend", nargs="+", default=[], metavar="FILE.ssv",
                   help="controller parameter set(s) over Pareto solution 1, applied in order")
    p.add_argument("--set", action="extend", nargs="+", default=[], metavar="NAME=VALUE",
                   help="a start value over the scenario's: a controller parameter (NAME or controller.NAME), "
                   "plant.NAME or mission.NAME (docs/scenarios.md); each name once")
    p.add_argument("--step", type=option_number(positive=True), default=0.01,
                   help="communication step [s] (default 0.01)")
    p.add_argument("--out", default=str(OUTPUT_ROOT / "simulate"), help="output folder")
    p.add_argument("--no-baseline", action="store_true", help="run VD-SIFLC only")
    p.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2,
                   help="run the FMI 2.0 (default) or the FMI 3.0 FMUs: the same numbers")
    p.add_argument("--format", choices=("csv", "mat"), default="csv",
                   help="mat: also write the results as MATLAB .mat files (results.mat, results_siflc_b.mat)")
    p.set_defaults(func=_cmd_simulate)


def _export_parser(sub) -> None:
    p = sub.add_parser("export", help="write what a supplier hands over: the FMUs, uuv_depth_loop.ssp, cross-check "
                       "results, SHA256SUMS and a README")
    p.add_argument("--out", default=str(OUTPUT_ROOT / "export"), help="output folder (default: build/export; "
                   "an earlier export there is replaced)")
    p.add_argument("--scenario", default="paper_mission", help="scenario name in models/scenarios/ or a .toml file")
    p.add_argument("--params", action="extend", nargs="+", default=[], metavar="FILE.ssv",
                   help="controller parameter set(s) over Pareto solution 1, applied in order")
    p.set_defaults(func=_cmd_export)


def _tune_parser(sub) -> None:
    p = sub.add_parser("tune", help="NSGA-II tuning of the controller's parameters (a Pareto set)")
    p.add_argument("--config", help="tuning configuration: a name in models/tuning/ or a .toml file "
                   f"(default: {DEFAULT_CONFIG})")
    p.add_argument("--pop", type=integer, help=f"population size (default {DEFAULT_POP})")
    p.add_argument("--gens", type=integer, help=f"generations (default {DEFAULT_GENS})")
    p.add_argument("--seed", type=integer, help=f"random seed of NSGA-II, 0 to 2^32 - 1 (default {DEFAULT_SEED})")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--workers", type=integer, default=None,
                       help="local worker processes (default and at most: the machine's cores)")
    group.add_argument("--dask", metavar="ADDRESS", help="a Dask scheduler address, or 'local' for a LocalCluster")
    p.add_argument("--out", default=str(OUTPUT_ROOT / "tune"), help="run folder")
    p.add_argument("--resume", metavar="DIR", help="resume the run in DIR from its last checkpoint")
    p.add_argument("--force", action="store_true", help="replace an earlier run in --out")
    p.set_defaults(func=_cmd_tune)


def _pick_parser(sub) -> None:
    p = sub.add_parser("pick", help="choose a solution from a tuning run's Pareto set; writes its .ssv")
    p.add_argument("run_dir")
    choice = p.add_mutually_exclusive_group(required=True)
    choice.add_argument("--index", type=integer, help="the solution's number (column # of pareto.csv)")
    choice.add_argument("--weights", help="weights on the normalised objectives, e.g. ts=1,itae=1,q=2")
    choice.add_argument("--max", action="append", default=[], help="upper bounds, e.g. q=0.8 (repeatable)")
    p.add_argument("--out", help="where to write the .ssv (default RUN_DIR/picked.ssv)")
    p.set_defaults(func=_cmd_pick)


def _reproduce_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="the paper's figures and tables from the FMUs, next to the published numbers")
    p.add_argument("--out", default=str(OUTPUT_ROOT / "reproduce"), help="report folder")
    p.add_argument("--quick", action="store_true", help="a reduced NSGA-II run (under two minutes in all)")
    p.add_argument("--tune-dir", help="take Table 5 from this vdsiflc tune run instead of running NSGA-II")
    p.set_defaults(func=_cmd_reproduce)


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vdsiflc", description=__doc__)
    parser.add_argument("--version", action="version", version=f"vdsiflc {__version__}")
    command_line.debug_option(parser)
    sub = parser.add_subparsers(dest="command", required=True)
    _build_parser(sub)
    _simulate_parser(sub)
    _export_parser(sub)
    _tune_parser(sub)
    _pick_parser(sub)
    _reproduce_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return command_line.run("vdsiflc", parser(), argv, _dispatch, lambda args: f"vdsiflc {args.command}",
                            loggers=("vdsiflc", "cosim"))


def _dispatch(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")  # the commands write figures to files; no window
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
