"""`cosim`: run any SSP system (.ssd or .ssp) of FMI 2.0 / 3.0 co-simulation FMUs, in the
style of `fmpy simulate`. Start, stop and step default to the file's DefaultExperiment and
fixed-step annotation; results go to a CSV file (fmpy's format: 'time', then one column per
recorded variable). `cosim verify PLAN.toml` runs a test plan instead (cosim verify --help), and
`cosim falsify PLAN.toml --requirement ID` searches its [search] ranges for a violation (cosim falsify --help)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cosim.algorithm import GAUSS_SEIDEL, JACOBI
from cosim.base import command_line
from cosim.base.budget import ResourceError, require_disk, require_memory
from cosim.base.number_text import format_number, option_number
from cosim.base.output_file import OutputFile, inputs_of
from cosim.base.progress import Progress
from cosim.base.refusal import Refusal
from cosim.results import csv_size, load_csv, save_csv, written_as_results
from cosim.simulation import Simulation, step_count
from cosim.ssp import read_system
from cosim.system import System, SystemDescriptionError, kind, parse_port, value_from_text, with_article
from cosim.timeline import Timeline


class UsageError(Refusal):
    """A command-line value that cannot be used; the message names the option."""


def typed_value(system: System, key: str, text: str, option: str = "--start"):
    """'comp.var=TEXT' -> the value in the variable's own type (cosim.system.value_from_text: a
    value the type cannot hold exactly, 1.5 for an Integer or 'yes' for a Boolean, is refused;
    numbers by cosim.base.number_text' grammar)."""
    comp, var = parse_port(key)
    if comp not in system.components:
        raise UsageError(f"{option} {key}={text}: no component {comp!r} (components: {', '.join(system.components)})")
    found = system.components[comp].element(var)
    if found is None:
        raise UsageError(f"{option} {key}={text}: {comp} has no variable {var!r}")
    variable, _ = found
    if variable.causality not in ("parameter", "input"):
        raise UsageError(f"{option} {key}={text}: {key} is {with_article(variable.causality)}, "
                         f"which takes no start value (parameters and inputs do)")
    try:
        return value_from_text(kind(variable), variable.min, variable.max, text, f"{option} {key}")
    except SystemDescriptionError as exc:
        raise UsageError("; ".join(exc.problems)) from None


def _start_values(system: System, items: list[str]) -> dict:
    values, given = {}, {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise UsageError(f"--start {item!r}: expected component.variable=value")
        key = key.strip()
        if key in given:
            raise UsageError(f"--start {key} is given twice ({given[key]}, {item}): give each name once")
        given[key] = item
        values[key] = typed_value(system, key, text.strip())
    return values


def _inputs(system: System, path: str | None) -> dict[str, Timeline]:
    """Signals from a CSV file (time first): a column names a system input, or an input
    'comp.var' that no connection feeds, which then becomes a system input. Values hold from
    their row's time until the next row (two rows with one time: a step there)."""
    if path is None:
        return {}
    need = "a header (time, then one column per signal) and at least one row of numbers"
    try:
        lines = [line for line in Path(path).read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"--input-file {path}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if len(lines) < 2:
        raise UsageError(f"--input-file {path}: {'empty' if not lines else 'a header and no rows'}; it needs {need}")
    try:
        table = load_csv(path)
    except (OSError, ValueError, IndexError, TypeError) as exc:
        raise UsageError(f"--input-file {path}: cannot be read as CSV ({exc}); it needs {need}") from None
    names = table.dtype.names or ()
    if len(names) < 2 or table.size < 1:
        raise UsageError(f"--input-file {path}: it needs {need}")
    fed = {c.target for c in system.connections} | {p for ports in system.inputs.values() for p in ports}
    signals = {}
    for name in names[1:]:
        if name not in system.inputs:
            try:
                port = parse_port(name)
            except ValueError:
                raise UsageError(f"--input-file {path}: column {name!r} is neither a system input "
                                 f"({', '.join(system.inputs) or 'none'}) nor component.variable") from None
            if port in fed:
                raise UsageError(f"--input-file {path}: column {name!r}: {name} is fed by a connection already")
            system.add_input(name, name)
        try:
            signals[name] = Timeline(tuple(np.atleast_1d(table[names[0]]).tolist()),
                                     tuple(np.atleast_1d(table[name]).tolist()))
        except ValueError as exc:
            raise UsageError(f"--input-file {path}: column {name!r}: {exc}") from exc
    return signals


def run(args: argparse.Namespace) -> Path:
    system = read_system(args.file)
    x = system.experiment
    start = x.start_time if args.start_time is None else args.start_time
    stop = args.stop_time if args.stop_time is not None else x.stop_time
    step = args.step if args.step is not None else x.step
    if stop is None:
        raise UsageError(f"{args.file} has no DefaultExperiment stopTime: give --stop-time")
    if step is None:
        raise UsageError(f"{args.file} has no fixed-step annotation (osp:FixedStepAlgorithm or "
                         "oms:FixedStepMaster): give --step")
    if stop <= start:
        raise UsageError(f"--stop-time {format_number(stop)} is not after the start time {format_number(start)}")
    options = f"--step {format_number(step)} from {format_number(start)} s to --stop-time {format_number(stop)} s"
    try:
        n_steps = step_count(start, stop, step)
    except ValueError as exc:
        raise UsageError(f"{options}: {exc}") from None
    output = result_file(args, system)
    out = output.check()  # before anything else: a refused file is named first
    start_values = _start_values(system, args.start)
    inputs = _inputs(system, args.input_file)
    with Simulation(system, step, method=args.method, record=args.record or None) as sim:
        try:
            require_memory(sim.memory_needed(n_steps), f"a run of {n_steps} steps")
            require_disk(out.parent, csv_size(n_steps + 1, len(sim.record) + len(sim.record_inputs) + 1),
                         f"the result file of {n_steps + 1} rows")
            progress = Progress(f"{system.name}: {n_steps} steps of {format_number(step)} s")
            result = sim.run(stop, start_time=start, inputs=inputs, start_values=start_values, progress=progress)
            progress.done()
        except ResourceError as exc:
            raise UsageError(f"{options}: {exc}: use a larger --step, a shorter run or fewer --record "
                             "variables") from None
    with output.write() as tmp:  # a complete file or none, never over one that is not ours
        save_csv(result, tmp)
    return Path(output.path)


def result_file(args: argparse.Namespace, system: System) -> OutputFile:
    """--output-file (default <stem>_out.csv here) under the file rule: never the system file, the
    input file or an FMU of the run, never a file that is not a result CSV (cosim.base.output_file)."""
    path = Path(args.output_file or f"{Path(args.file).stem}_out.csv")
    option = "--output-file" if args.output_file else "the result file (--output-file's default)"
    fmus = [] if getattr(system, "resources", None) is not None else [c.fmu for c in system.components.values()]
    return OutputFile(path, option, "a result CSV", written_as_results, inputs_of([args.file, args.input_file, *fmus]),
                      "cosim")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cosim", description=__doc__)
    p.add_argument("--version", action="version", version=f"cosim (vdsiflc {command_line.distribution_version()})")
    command_line.debug_option(p)
    p.add_argument("file", help="the system: an SSP archive (.ssp) or a system structure file (.ssd)")
    p.add_argument("--start-time", type=option_number(), help="start time [s] (default: the file's DefaultExperiment, "
                   "else 0)")
    p.add_argument("--stop-time", type=option_number(), help="stop time [s] (default: the file's DefaultExperiment)")
    p.add_argument("--step", type=option_number(positive=True),
                   help="communication step [s] (default: the file's fixed-step annotation)")
    p.add_argument("--method", choices=(GAUSS_SEIDEL, JACOBI), default=GAUSS_SEIDEL,
                   help="Gauss-Seidel in the file's component order (default), or Jacobi")
    p.add_argument("--start", action="extend", nargs="+", default=[], metavar="COMP.VAR=VALUE",
                   help="start values, over the file's parameter bindings")
    p.add_argument("--record", action="extend", nargs="+", default=[], metavar="COMP.VAR",
                   help="variables to record (default: every scalar Real output, and the system inputs)")
    p.add_argument("--input-file", help="CSV of input signals: time, then a column per system input or "
                   "unconnected component input (comp.var)")
    p.add_argument("--output-file", help="result CSV (default: <file stem>_out.csv in this folder)")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["verify"]:  # `cosim verify PLAN`: requirement-based tests (cosim.verify)
        from cosim.verify.cli import main as verify_main

        return verify_main(argv[1:])
    if argv[:1] == ["falsify"]:  # `cosim falsify PLAN --requirement ID`: the worst case of a requirement
        from cosim.verify.falsify_cli import main as falsify_main

        return falsify_main(argv[1:])
    return command_line.run("cosim", parser(), argv, _simulate, lambda args: "cosim")


def _simulate(args: argparse.Namespace) -> int:
    print(run(args))
    return 0
