"""Declaring an FMU's interface once, in Python (the pythonfmu idea, for C models).

A `ModelDeclaration` lists every variable with its type, causality, variability, start
value, range, unit and description, and the rules between parameters that the C model
enforces. Everything else is derived from it: the value references (the position in the
list), the FMI 2.0 and FMI 3.0 modelDescription.xml (`vdsiflc.fmu.description2`,
`description3`), the C interface the model includes (`vdsiflc.fmu.c_interface`) and the GUID
and FMI 3.0 instantiation token, hashes of the interface, so that the same declaration always
gives the same identity. Nothing here is specific to one FMI version (`vdsiflc.fmu.versions`).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import uuid
from dataclasses import asdict, dataclass
from typing import Literal

from cosim.base.number_text import format_number
from vdsiflc.fmu.rules import Rule

VarType = Literal["Real", "Integer", "Boolean"]
Causality = Literal["parameter", "input", "output", "local"]
Variability = Literal["constant", "fixed", "tunable", "discrete", "continuous"]

def log_categories(events: str) -> tuple[tuple[str, str], ...]:
    """The log categories of an FMU built on fmu_src/fmi/: `events` says what the model logs as events."""
    return (("logEvents", events), ("logStatusWarning", "warnings"),
            ("logStatusError", "errors, with the variable or argument at fault"), ("logCalls", "every FMI call"))


def c_identifier(name: str) -> str:
    """A dotted name as one C identifier: `plant.A` becomes `plant__A` (a single underscore could
    join two names that differ: `a_b.c` and `a.b_c`); `der(z)` becomes `der__z`."""
    return name.replace(".", "__").replace("der(", "der__").replace(")", "")


_TYPES = ("Real", "Integer", "Boolean")
_CAUSALITIES = ("parameter", "input", "output", "local")
_VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")
# A structured FMI name: identifiers joined by dots (a part of a composed model: controller.k),
# the last one optionally indexed (A[1,2]).
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*(\[[0-9]+(,[0-9]+)*\])?$"
                   r"|^der\([A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*\)$")  # a state's derivative: der(z)
_INDEXED = re.compile(r"^([\w.]+)\[([0-9,]+)\]$")


@dataclass(frozen=True)
class Variable:
    """One scalar variable. `min`/`max` are inclusive, as FMI's are: every value in [min, max]
    is accepted by the FMU (docs/fmus.md). No bound (None) means unbounded.
    A value is always finite: an importer must be able to read every variable as a number,
    so a bound or a start value cannot be infinite (a limit that can be switched off is
    written as a large finite default, documented as 'no limit')."""

    name: str
    type: VarType
    causality: Causality
    variability: Variability
    description: str
    start: float | int | bool | None = None
    min: float | None = None
    max: float | None = None
    unit: str | None = None
    display_unit: str | None = None  # how an importer shows it, e.g. rad shown in deg

    def __post_init__(self) -> None:
        if self.display_unit and not self.unit:
            raise ValueError(f"{self.name}: a display unit needs a unit")
        if not _NAME.match(self.name):
            raise ValueError(f"variable name {self.name!r} is not a structured FMI name")
        if self.type not in _TYPES:
            raise ValueError(f"{self.name}: type {self.type!r} is not one of {_TYPES}")
        if self.causality not in _CAUSALITIES:
            raise ValueError(f"{self.name}: causality {self.causality!r} is not one of {_CAUSALITIES}")
        if self.variability not in _VARIABILITIES:
            raise ValueError(f"{self.name}: variability {self.variability!r} is not one of {_VARIABILITIES}")
        if self.type != "Real" and self.variability == "continuous":
            raise ValueError(f"{self.name}: a {self.type} cannot be continuous")
        if self.causality in ("parameter", "input") and self.start is None:
            raise ValueError(f"{self.name}: a {self.causality} needs a start value")
        if self.causality == "output" and self.start is not None:
            raise ValueError(f"{self.name}: outputs are calculated and take no start value")
        if self.type == "Boolean" and (self.min is not None or self.max is not None):
            raise ValueError(f"{self.name}: a Boolean has no range")
        for what, bound in (("min", self.min), ("max", self.max)):
            if bound is not None and not math.isfinite(bound):
                raise ValueError(f"{self.name}: {what} = {bound} is not finite (leave it out for no bound)")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"{self.name}: min = {self.min} exceeds max = {self.max}")
        if self.start is not None and self.type != "Boolean":
            start = float(self.start)
            if not math.isfinite(start):
                raise ValueError(f"{self.name}: start value {self.start} is not finite")
            if not self.in_range(start):
                raise ValueError(f"{self.name}: start value {self.start} is outside {self.domain_text()}")

    @property
    def indexed(self) -> tuple[str, tuple[int, ...]] | None:
        """("A", (1, 2)) for the structured name A[1,2] (1-based indices); None for a plain name."""
        m = _INDEXED.match(self.name)
        return (m.group(1), tuple(int(i) for i in m.group(2).split(","))) if m else None

    @property
    def c_name(self) -> str:
        """The name in C (the VR_ constant): `A[1,2]` becomes `A_1_2`, `plant.z` `plant__z`."""
        return re.sub(r"[\[\],]+", "_", c_identifier(self.name)).rstrip("_")

    @property
    def lower(self) -> float:
        return -math.inf if self.min is None else self.min

    @property
    def upper(self) -> float:
        return math.inf if self.max is None else self.max

    def in_range(self, value: float) -> bool:
        return math.isfinite(value) and self.lower <= value <= self.upper

    def domain_text(self) -> str:
        """[min, max] as a person reads it: whole numbers without a point (a seed's [0, 2147483647],
        which :g showed as 2.14748e+09), others in their shortest exact form; -inf or inf without a bound."""
        return f"[{format_number(self.lower)}, {format_number(self.upper)}]"


@dataclass(frozen=True)
class ModelDeclaration:
    """The interface of one FMU and what the builder needs to compile it."""

    model_identifier: str  # the C/shared-library name, also the .fmu file name
    model_name: str
    description: str
    version: str
    variables: tuple[Variable, ...]
    sources: tuple[str, ...]  # the model's C sources, relative to fmu_src/ (the wrapper is added per FMI version)
    headers: tuple[str, ...]  # headers the model's sources include besides the wrapper's, relative to fmu_src/
    log_categories: tuple[tuple[str, str], ...]
    can_handle_variable_step: bool
    default_step: float
    default_stop: float
    documentation: tuple[str, ...] = ()  # paragraphs for documentation/index.html (not part of the GUID)
    # Structured names that FMI 3.0 shows as one array variable (Dimension), with its
    # description: ("A", "state matrix ..."). Their elements must agree on everything but the
    # description. In FMI 2.0, and for every group not listed, the elements stay scalars.
    arrays: tuple[tuple[str, str], ...] = ()
    # Between parameters (vdsiflc.fmu.rules): checked by the generated C and before instantiation
    # in Python. Not part of the GUID: they constrain values, not the interface.
    rules: tuple[Rule, ...] = ()
    # C files the builder writes into sources/ beside model_interface.h/.c, as (name, text): the
    # sources are compiled, the headers only included (a model composed of others: vdsiflc.loop_fmu).
    generated_sources: tuple[tuple[str, str], ...] = ()
    generated_headers: tuple[tuple[str, str], ...] = ()
    # Model Exchange: the continuous states as (state variable, its derivative variable), in the
    # order of the state vector; none: co-simulation only. Part of the interface (the GUID).
    states: tuple[tuple[str, str], ...] = ()
    # Model Exchange: the outputs that depend on an input at the same instant, (output, inputs):
    # every other output depends on the states only (its ModelStructure dependencies).
    feedthrough: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def __post_init__(self) -> None:
        names = [v.name for v in self.variables]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"{self.model_identifier}: duplicate variable names {dupes}")
        c_names = [v.c_name for v in self.variables]
        if len(set(c_names)) != len(c_names):
            raise ValueError(f"{self.model_identifier}: two variables map to the same C name")
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", self.model_identifier):
            raise ValueError(f"model identifier {self.model_identifier!r} is not a C identifier")
        self.array_layout()  # raises if a declared array is not a uniform, row-major block
        self._check_states()
        for rule in self.rules:
            self._check_rule(rule)

    def _check_rule(self, rule: Rule) -> None:
        """A rule reads only declared parameters, and its tables' elements exist for every k the
        range can take, so the generated C indexes inside its arrays."""
        params = {v.name: v for v in self.variables if v.causality == "parameter" and not v.indexed}
        blocks = self.blocks()
        if rule.over is not None and (rule.over[1] not in params or params[rule.over[1]].type != "Integer"):
            raise ValueError(f"{self.model_identifier}: rule {rule.text!r}: its range ends at "
                             f"{rule.over[1]!r}, not an Integer parameter")
        for operand in rule.operands():
            if operand.number is not None:
                continue
            name, back = operand.parsed
            if back is None and name not in params:
                raise ValueError(f"{self.model_identifier}: rule {rule.text!r} reads {name!r}, not a parameter")
            if back is not None:
                assert rule.over is not None  # Rule checks this
                shape = blocks[name][0] if name in blocks else ()
                last = params[rule.over[1]].max
                if (len(shape) != 1 or blocks[name][1][0][1].causality != "parameter" or last is None
                        or rule.over[0] - back < 1 or last > shape[0]):
                    raise ValueError(f"{self.model_identifier}: rule {rule.text!r}: {operand.text} is not an "
                                     "element of a parameter table for every k of its range")

    def _check_states(self) -> None:
        """A state is a continuous Real output or local, its derivative a continuous Real local,
        each once; a feedthrough names outputs and inputs."""
        known = {v.name: v for v in self.variables}
        seen: set[str] = set()
        for state, derivative in self.states:
            s, d = known.get(state), known.get(derivative)
            if (s is None or s.type != "Real" or s.variability != "continuous"
                    or s.causality not in ("output", "local")):
                raise ValueError(f"{self.model_identifier}: state {state!r} is not a continuous Real output or local")
            if d is None or d.type != "Real" or d.variability != "continuous" or d.causality != "local":
                raise ValueError(f"{self.model_identifier}: derivative {derivative!r} is not a continuous Real local")
            if {state, derivative} & seen:
                raise ValueError(f"{self.model_identifier}: {state!r} or {derivative!r} appears twice in the states")
            seen |= {state, derivative}
        for output, inputs in self.feedthrough:
            if known.get(output) is None or known[output].causality != "output" or not all(
                    known.get(i) is not None and known[i].causality == "input" for i in inputs):
                raise ValueError(f"{self.model_identifier}: feedthrough {output!r} <- {inputs} names no output "
                                 "or no input")

    @property
    def model_exchange(self) -> bool:
        return bool(self.states)

    def tunable_rules(self) -> list[Rule]:
        """The rules among tunable parameters only: a master may change those between steps, so
        the FMU checks these before every step too (the others at initialisation)."""
        tunable = {v.name for v in self.variables if v.variability == "tunable"}
        return [r for r in self.rules if r.parameters() <= tunable]

    def blocks(self) -> dict[str, tuple[tuple[int, ...], list[tuple[int, Variable]]]]:
        """Every structured name's elements: base -> (shape, [(position in variables, variable)]).
        Each is a complete block (every index from 1 to the shape, once) of one type, which C
        holds as one array; ValueError otherwise."""
        groups: dict[str, list[tuple[int, Variable]]] = {}
        for i, v in enumerate(self.variables):
            if v.indexed:
                groups.setdefault(v.indexed[0], []).append((i, v))
        blocks = {}
        for base, members in groups.items():
            indices = [v.indexed[1] for _, v in members]
            shape = tuple(max(ix[d] for ix in indices) for d in range(len(indices[0])))
            if (len(set(indices)) != math.prod(shape) or len(indices) != len(set(indices))
                    or any(len(ix) != len(shape) or min(ix) < 1 for ix in indices)
                    or len({v.type for _, v in members}) != 1):
                raise ValueError(f"{self.model_identifier}: the elements of {base} do not form a complete array")
            blocks[base] = (shape, members)
        return blocks

    def array_layout(self) -> dict[int, tuple[str, tuple[int, ...], str]]:
        """FMI 3.0 arrays by the index of their first element: {index: (name, shape, description)}.
        The elements of an array are a block (`blocks`) of consecutive variables in row-major
        order (the last index varies fastest, as FMI 3.0 and C store arrays) that agree on type,
        causality, variability, unit, display unit and range."""
        layout, blocks = {}, self.blocks()
        for base, description in self.arrays:
            if base not in blocks:
                raise ValueError(f"{self.model_identifier}: array {base!r} has no elements")
            shape, members = blocks[base]
            indices = [v.indexed[1] for _, v in members]
            first = members[0][0]
            if indices != sorted(indices) or [i for i, _ in members] != list(range(first, first + len(members))):
                raise ValueError(f"{self.model_identifier}: the elements of array {base!r} are not a complete "
                                 "block of consecutive variables in row-major order")
            keys = {(v.type, v.causality, v.variability, v.unit, v.display_unit, v.min, v.max) for _, v in members}
            if len(keys) != 1:
                raise ValueError(f"{self.model_identifier}: the elements of array {base!r} differ in type, "
                                 "causality, variability, unit or range")
            layout[first] = (base, shape, description)
        return layout

    def fmi3_sizes(self) -> list[int]:
        """Per variable: how many scalars its index addresses as an FMI 3.0 value reference: 1 for
        a scalar, the array's size for an array's first element, 0 for its other elements (an
        FMI 3.0 array has the value reference of its first element; the others have none)."""
        sizes = [1] * len(self.variables)
        for first, (_, shape, _) in self.array_layout().items():
            n = math.prod(shape)
            sizes[first:first + n] = [n] + [0] * (n - 1)
        return sizes

    def broken_rules(self, values: dict) -> list[str]:
        """Why the parameter values break the declared rules (empty if they keep them): `values`
        over the declared starts."""
        merged = {v.name: v.start for v in self.variables if v.causality == "parameter"}
        merged.update(values)
        problems = []
        for rule in self.rules:
            try:
                problems += rule.broken(merged)
            except (TypeError, KeyError, ValueError):  # a value of the wrong type: the type check says so
                continue
        return problems

    def value_reference(self, name: str) -> int:
        for vr, v in enumerate(self.variables):
            if v.name == name:
                return vr
        raise KeyError(f"{self.model_identifier} has no variable {name!r}")

    def variable(self, name: str) -> Variable:
        return self.variables[self.value_reference(name)]

    @property
    def unit_names(self) -> tuple[str, ...]:
        seen: list[str] = []
        for v in self.variables:
            if v.unit and v.unit not in seen:
                seen.append(v.unit)
        return tuple(seen)

    def interface_digest(self) -> str:
        """SHA-256 of everything a tool relies on: identity, variables and capabilities.
        Sources are not part of it: a bug fix in C keeps the GUID, a changed interface does not."""
        interface = {
            "model_identifier": self.model_identifier,
            "model_name": self.model_name,
            "version": self.version,
            "variables": [asdict(v) for v in self.variables],
            "log_categories": self.log_categories,
            "can_handle_variable_step": self.can_handle_variable_step,
        }
        if self.states:  # only then: the GUIDs of co-simulation-only models stay as they were
            interface["states"] = self.states
            interface["feedthrough"] = self.feedthrough
        text = json.dumps(interface, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def guid(self) -> str:
        return "{" + str(uuid.UUID(hex=self.interface_digest()[:32])) + "}"

    @property
    def instantiation_token(self) -> str:
        """FMI 3.0's GUID: the interface and the array layout, distinct from the FMI 2.0 GUID, so
        that an FMU state or a model description of one version is never taken for the other's."""
        text = json.dumps([self.interface_digest(), "fmi3", self.arrays], separators=(",", ":"))
        return "{" + str(uuid.UUID(hex=hashlib.sha256(text.encode()).hexdigest()[:32])) + "}"
