"""A co-simulation system: FMU components with start values, connections from outputs to
inputs, and system inputs that the caller supplies as signals.

Built in Python or read from an SSP system structure file (`cosim.ssp.read_ssd`), with the
same meaning. Components may be FMI 2.0 or FMI 3.0 FMUs, mixed. `System.check()` compares the
system with each FMU's model description and reports every unknown name, wrong causality and
type mismatch before anything runs.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from fmpy import read_model_description

from cosim.base.number_text import NumberTextError, format_number, parse_number, parse_value
from cosim.base.refusal import Refusal


class SystemDescriptionError(Refusal):
    """The system is inconsistent with its FMUs or its file; `problems` lists every finding."""

    def __init__(self, problems: list[str], headline: str = "the system is not consistent with its FMUs"):
        self.problems, self.headline = problems, headline
        super().__init__(f"{headline}:\n  " + "\n  ".join(problems))

Port = tuple[str, str]  # (component name, variable name)

# FMI 3.0 names its types by width; cosim speaks of the kinds both versions share.
_KINDS = {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Int32": "Integer", "Boolean": "Boolean"}
INT32 = (-2**31, 2**31 - 1)
_ELEMENT = re.compile(r"^(.+)\[([0-9]+(?:,[0-9]+)*)\]$")


def kind(variable) -> str:
    """'Real', 'Integer' or 'Boolean' for an FMI 2.0 or FMI 3.0 variable (else its own type name)."""
    return _KINDS.get(variable.type, variable.type)


def _bound(x) -> float | None:
    return None if x is None or x == "" else float(x)


def checked_value(type_kind: str, lo, hi, value, where: str, shown: str | None = None):
    """value as a variable of kind 'Real', 'Integer' or 'Boolean' with bounds [lo, hi] (None or
    '' for none) takes it, or SystemDescriptionError naming `where`. An Integer takes whole
    numbers only (1.0 is 1, 1.5 is refused, never truncated), a Boolean true/false or 1/0, a
    Real a finite number; each inside its declared range. `shown`: the value as the user gave
    it (the text of an option), for the message; default its repr."""
    def refuse(why: str):
        text = repr(value) if shown is None else shown
        text = text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"
        raise SystemDescriptionError([f"{where} = {text}: {why}"], "a start value cannot be used")

    if type_kind == "Boolean":
        if isinstance(value, bool):
            return value
        if isinstance(value, (int, float)) and value in (0, 1):
            return bool(value)
        refuse("a Boolean is true or false (or 1 or 0)")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        refuse(f"{with_article(type_kind)} is a number")
    if type_kind == "Integer":
        if isinstance(value, float) and not value.is_integer():
            refuse("an Integer takes whole numbers only")
        value = int(value)
        if not INT32[0] <= value <= INT32[1]:  # what fmi2Integer and FMI 3.0's Int32 hold
            refuse(f"outside the range of an Integer [{INT32[0]}, {INT32[1]}]")
    elif type_kind == "Real":
        try:
            value = float(value)
        except OverflowError:  # a TOML or JSON integer of any length
            refuse("beyond the range of a double")
        if not math.isfinite(value):
            refuse("not a finite number")
    else:
        refuse(f"variables of type {type_kind} cannot be given a start value")
    lo, hi = _bound(lo), _bound(hi)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        refuse(f"outside the declared range [{'-inf' if lo is None else format_number(lo)}, "
               f"{'inf' if hi is None else format_number(hi)}]")
    return value


def value_from_text(type_kind: str, lo, hi, text: str, where: str):
    """Text (an option, a CSV cell) as a value of the variable's kind and range: a number by
    cosim.base.number_text' grammar for a Real or an Integer, true/false (or 1/0) for a Boolean, then
    checked_value; the message shows the text as given."""
    t = text.strip()
    value: int | float | bool | str
    try:
        if type_kind in ("Real", "Integer") and t.lower() not in ("true", "false"):
            value = parse_number(t)
        else:
            value = parse_value(type_kind, t)
    except NumberTextError as exc:
        raise SystemDescriptionError([f"{where} = {t}: {exc}"], "a start value cannot be used") from None
    return checked_value(type_kind, lo, hi, value, where, shown=t)


def with_article(word: str) -> str:
    """'an input', 'an output', 'a parameter', 'an Integer', 'a Real': a causality or a kind in a message."""
    return f"{'an' if word[:1].lower() in 'aeiou' else 'a'} {word}"


def parse_port(text: str) -> Port:
    """'controller.u' -> ('controller', 'u'); variable names may contain dots and brackets."""
    comp, sep, var = text.partition(".")
    if not sep or not comp or not var:
        raise Refusal(f"{text!r} is not of the form component.variable")
    return comp, var


@dataclass
class Component:
    name: str
    fmu: Path
    start_values: dict[str, float | int | bool] = field(default_factory=dict)
    # how messages name the FMU: an .ssp's member, not the folder it was unpacked into
    shown: str | None = field(default=None, compare=False, repr=False)

    @cached_property
    def model_description(self):
        where = f"component {self.name}: FMU {self.shown or self.fmu}"
        if not Path(self.fmu).is_file():
            raise SystemDescriptionError([f"{where} not found"])
        try:
            return read_model_description(str(self.fmu))
        except Exception as exc:  # not a zip, no modelDescription.xml, not XML, not FMI: in fmpy's own words
            raise SystemDescriptionError([f"{where} cannot be read as an FMU ({type(exc).__name__}: {exc})"]) from None

    @cached_property
    def variables(self) -> dict:
        return {v.name: v for v in self.model_description.modelVariables}

    @cached_property
    def fmi_version(self) -> int:
        return int(self.model_description.fmiVersion.split(".")[0])

    def element(self, name: str):
        """(variable, None) for a variable of this FMU; (variable, position) for an element
        A[i,j] of an FMI 3.0 array variable A (1-based indices, row-major position), so that
        the structured names of FMI 2.0 work for both versions; None if there is no such name."""
        if name in self.variables:
            return self.variables[name], None
        m = _ELEMENT.match(name)
        v = self.variables.get(m.group(1)) if m else None
        if m is None or v is None or not v.dimensions or any(d.start is None for d in v.dimensions):
            return None
        shape = [int(d.start) for d in v.dimensions]
        index = [int(i) for i in m.group(2).split(",")]
        if len(index) != len(shape) or not all(1 <= i <= n for i, n in zip(index, shape, strict=True)):
            return None
        position = 0
        for i, n in zip(index, shape, strict=True):
            position = position * n + i - 1
        return v, position


@dataclass(frozen=True)
class Connection:
    source: Port
    target: Port

    def __str__(self) -> str:
        return f"{'.'.join(self.source)} -> {'.'.join(self.target)}"


@dataclass(frozen=True)
class Experiment:
    """A system's default experiment: times in seconds; step = the fixed communication step."""

    start_time: float = 0.0
    stop_time: float | None = None
    step: float | None = None


@dataclass
class System:
    name: str = "system"
    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    inputs: dict[str, list[Port]] = field(default_factory=dict)  # system input -> the ports it feeds
    order: list[str] | None = None  # Gauss-Seidel order; None: derived (cosim.algorithm.derive_order)
    experiment: Experiment = field(default_factory=Experiment)
    # what must live as long as the system: the folder an .ssp archive was unpacked into
    resources: object = field(default=None, repr=False, compare=False)

    def add_component(self, name: str, fmu: str | Path, **start_values) -> Component:
        if name in self.components:
            raise Refusal(f"component {name!r} exists already")
        self.components[name] = Component(name, Path(fmu), dict(start_values))
        return self.components[name]

    def connect(self, source: str, target: str) -> None:
        self.connections.append(Connection(parse_port(source), parse_port(target)))

    def add_input(self, name: str, *targets: str) -> None:
        self.inputs.setdefault(name, []).extend(parse_port(t) for t in targets)

    def _variable(self, port: Port, problems: list[str], what: str):
        comp, var = port
        if comp not in self.components:
            problems.append(f"{what}: no component {comp!r}")
            return None
        try:
            found = self.components[comp].element(var)
        except SystemDescriptionError as exc:
            problems.extend(p for p in exc.problems if p not in problems)
            return None
        if found is None:
            problems.append(f"{what}: {comp} has no variable {var!r}")
            return None
        return found[0]

    def check(self) -> None:
        """Raise SystemDescriptionError listing every inconsistency; return quietly if none."""
        problems: list[str] = []
        for comp in self.components.values():
            try:
                _ = comp.variables  # reads the model description: is the FMU there?
            except SystemDescriptionError as exc:
                problems.extend(exc.problems)
                continue
            for name, value in comp.start_values.items():
                v = self._variable((comp.name, name), problems, f"start value {comp.name}.{name}")
                if v is not None and v.causality not in ("parameter", "input"):
                    problems.append(f"start value {comp.name}.{name}: {with_article(v.causality)} cannot be given "
                                    "a start value")
                elif v is not None:
                    try:
                        checked_value(kind(v), v.min, v.max, value, f"start value {comp.name}.{name}")
                    except SystemDescriptionError as exc:
                        problems.extend(exc.problems)
        fed: dict[Port, str] = {}
        for c in self.connections:
            src = self._variable(c.source, problems, f"connection {c}")
            dst = self._variable(c.target, problems, f"connection {c}")
            if src is not None and src.causality != "output":
                problems.append(f"connection {c}: {'.'.join(c.source)} is {with_article(src.causality)}, not an output")
            if dst is not None and dst.causality != "input":
                problems.append(f"connection {c}: {'.'.join(c.target)} is {with_article(dst.causality)}, not an input")
            if src is not None and dst is not None and kind(src) != kind(dst):
                problems.append(f"connection {c}: type mismatch, {src.type} -> {dst.type}")
            if src is not None and kind(src) != "Real":
                problems.append(f"connection {c}: only Real connections are supported")
            if any(v is not None and v.dimensions for v in (src, dst)):
                problems.append(f"connection {c}: only scalar variables can be connected, not arrays")
            if c.target in fed:
                problems.append(f"connection {c}: {'.'.join(c.target)} is already fed by {fed[c.target]}")
            fed[c.target] = ".".join(c.source)
        for name, targets in self.inputs.items():
            for port in targets:
                v = self._variable(port, problems, f"system input {name}")
                if v is not None and (v.causality != "input" or kind(v) != "Real" or v.dimensions):
                    problems.append(f"system input {name}: {'.'.join(port)} is not a Real input")
                if port in fed:
                    problems.append(f"system input {name}: {'.'.join(port)} is already fed by {fed[port]}")
                fed[port] = f"system input {name}"
        if self.order is not None:
            if sorted(self.order) != sorted(self.components):
                problems.append(f"order {self.order} does not list each component exactly once")
        if problems:
            raise SystemDescriptionError(problems)
