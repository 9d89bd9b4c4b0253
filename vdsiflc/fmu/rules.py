"""A rule between an FMU's parameters, as data: a comparison (left side, operator, right side),
the message the FMU gives when it is broken, an exception (`unless`) and, for a rule over the
elements of a table, the range of its index k.

One rule is evaluated twice from the same data: in Python before anything is instantiated
(`Rule.broken`, through ModelDeclaration.broken_rules) and in C by the FMU, whose checks
vdsiflc.fmu.c_interface generates into model_interface.h (`c_check`). Neither side is written
by hand, so they cannot drift apart; tests/test_declared_bounds.py still runs both.

An operand is a parameter (`x_p`), an element of a one-dimensional table at the rule's index
(`ref_time[k]`) or the one before it (`ref_time[k-1]`), or a number (`0`). The message names
its values as fields: `{x_e}` for a parameter (shown as C's %g shows it), `{k}` for the index.
"""

from __future__ import annotations

import operator
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache

_OPERATORS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq}
_OPERAND = re.compile(r"^(?P<name>[A-Za-z_]\w*)(?P<index>\[k(?:-1)?\])?$")
_FIELD = re.compile(r"\{(\w+)\}")

Comparison = tuple[str, str, str]  # (left, operator, right)


@cache  # an operand's text is parsed once: a tuning run checks the rules for every candidate
def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


@cache
def _parsed(text: str) -> tuple[str, int | None]:
    match = _OPERAND.match(text)
    if not match:
        raise ValueError(f"rule operand {text!r} is not a number, a parameter or table[k] / table[k-1]")
    index = match["index"]
    return match["name"], None if index is None else (1 if "-1" in index else 0)


@dataclass(frozen=True)
class Operand:
    """One side of a comparison: a number, a parameter, or a table's element k - back."""

    text: str

    @property
    def number(self) -> float | None:
        return _number(self.text)

    @property
    def parsed(self) -> tuple[str, int | None]:
        """(name, None) for a parameter, (table, 0) for table[k], (table, 1) for table[k-1]."""
        return _parsed(self.text)

    def value(self, values: Mapping, k: int | None) -> float:
        if self.number is not None:
            return self.number
        name, back = self.parsed
        return values[name] if back is None else values[f"{name}[{k - back}]"]  # type: ignore[operator]

    def c_value(self, v: str, k: str) -> str:
        """The C expression: a literal, `(v)->name` or `(v)->name[k - 1 - back]` (C counts from 0)."""
        if self.number is not None:
            return repr(self.number)
        name, back = self.parsed
        return f"({v})->{name}" if back is None else f"({v})->{name}[{k} - {1 + back}]"


@dataclass(frozen=True)
class Rule:
    """Kept when `left op right` holds (or `unless` does), for every k from over[0] to the
    parameter over[1] if the rule is over a table. Broken, the FMU refuses to initialise, or
    to step (a rule among tunable parameters is checked before every step), with `message`."""

    left: str
    op: str
    right: str
    message: str  # the FMU's words, with {parameter} and {k} fields
    unless: Comparison | None = None  # e.g. ("memory", "==", "0"): full memory has no rule
    over: tuple[int, str] | None = None  # (first k, the Integer parameter that is the last k)

    def __post_init__(self) -> None:
        for op in (self.op, *(self.unless[1:2] if self.unless else ())):
            if op not in _OPERATORS:
                raise ValueError(f"rule {self.text!r}: operator {op!r} is not one of {sorted(_OPERATORS)}")
        indexed = [o for o in self.operands() if o.number is None and o.parsed[1] is not None]
        if indexed and self.over is None:
            raise ValueError(f"rule {self.text!r} names table elements but has no range for k (over)")
        fields = set(_FIELD.findall(self.message))
        known = {o.parsed[0] for o in self.operands() if o.number is None and o.parsed[1] is None}
        if fields - known - ({"k"} if self.over else set()):
            raise ValueError(f"rule {self.text!r}: its message shows {sorted(fields - known)}, "
                             "which the rule does not compare")

    def _comparisons(self) -> list[Comparison]:
        return [*([self.unless] if self.unless else []), (self.left, self.op, self.right)]

    def operands(self) -> list[Operand]:
        return [Operand(side) for left, _, right in self._comparisons() for side in (left, right)]

    def parameters(self) -> set[str]:
        """The parameters the rule reads: those it compares, the tables' names, its range's end."""
        names = {o.parsed[0] for o in self.operands() if o.number is None}
        return names | ({self.over[1]} if self.over else set())

    @property
    def text(self) -> str:
        """The rule as a person reads it: "memory = 0 or memory >= h", "... for k = 2..n_ref"."""
        kept = f"{self.left} {self.op} {self.right}"
        if self.unless:
            kept = f"{self.unless[0]} {self.unless[1]} {self.unless[2]} or {kept}".replace(" == ", " = ")
        return kept + (f" for k = {self.over[0]}..{self.over[1]}" if self.over else "")

    def _holds(self, values: Mapping, k: int | None) -> bool:
        return any(_OPERATORS[op](Operand(left).value(values, k), Operand(right).value(values, k))
                   for left, op, right in self._comparisons())

    def broken(self, values: Mapping) -> list[str]:
        """The FMU's message for each index at which `values` (every parameter by name) break the
        rule; empty if they keep it."""
        ks: list[int | None] = [None] if self.over is None else list(range(self.over[0], int(values[self.over[1]]) + 1))
        return [self._message(values, k) for k in ks if not self._holds(values, k)]

    def _message(self, values: Mapping, k: int | None) -> str:
        parts = _FIELD.split(self.message)  # text, field, text, field, ..., text
        # "%g" is C's printf conversion, the one c_check gives the FMU's message
        return "".join(part if i % 2 == 0 else (str(k) if part == "k" else "%g" % values[part])  # noqa: UP031
                       for i, part in enumerate(parts))

    def c_check(self, v: str, host: str) -> str:
        """The C statement that checks the rule over the variables `v` and fails as MODEL_FAIL does."""
        k = "rule_k"
        kept = " || ".join(f"{Operand(left).c_value(v, k)} {op} {Operand(right).c_value(v, k)}"
                           for left, op, right in self._comparisons())
        parts = _FIELD.split(self.message)
        text = "".join(part.replace("%", "%%") if i % 2 == 0 else ("%d" if part == "k" else "%g")
                       for i, part in enumerate(parts))
        args = "".join(f", (int){k}" if part == "k" else f", (double)({v})->{part}"
                       for i, part in enumerate(parts) if i % 2)
        text = text.replace("\\", "\\\\").replace('"', '\\"')
        check = f"if (!({kept})) MODEL_FAIL({host}, \"{text}\"{args});"
        if self.over is None:
            return check
        return f"for (int32_t {k} = {self.over[0]}; {k} <= ({v})->{self.over[1]}; {k}++) {check}"
