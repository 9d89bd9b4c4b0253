"""Values typed as text (an option, an .ssv attribute, a CSV cell) and values shown as text.

One grammar for numbers, the one TOML and JSON write: ASCII digits, an optional sign, a
decimal point, an exponent. Python's float() and int() take more (underscores as in 1_5,
digits of other scripts as in １.５, 'infinity'), which would run a value nobody typed, so
they are never given user text directly. A value that does not fit a double (1e400) is
refused, with the text as it was given.
"""

from __future__ import annotations

import argparse
import math
import re

from cosim.base.refusal import Refusal

# ASCII only: [0-9], not \d (which takes every script's digits)
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")
_BLANK = " \t"  # the only blanks trimmed: no other script's spaces


class NumberTextError(Refusal):
    """Text that is not a number of the grammar above, or not a finite one."""


def parse_number(text: str) -> int | float:
    """'2' -> 2, '1.5' -> 1.5, '1e-3' -> 0.001; NumberTextError for anything else (also for
    numbers a double cannot hold, and for inf and nan)."""
    t = text.strip(_BLANK)
    if _INTEGER.fullmatch(t):
        return int(t, 10)
    if not _NUMBER.fullmatch(t):
        raise NumberTextError(f"{text!r} is not a number (digits 0-9, an optional sign, point and exponent)")
    value = float(t)
    if not math.isfinite(value):
        raise NumberTextError(f"{text.strip(_BLANK)} is not a finite number (beyond the range of a double)")
    return value


def parse_value(type_kind: str, text: str) -> int | float | bool | str:
    """Text in a variable's kind: 'true'/'false' (any case) for a Boolean, else a number by
    parse_number. Text that is neither is returned unchanged, for checked_value to refuse with
    the variable's type; a number that is not finite raises NumberTextError."""
    t = text.strip(_BLANK)
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    try:
        return parse_number(t)
    except NumberTextError:
        if _NUMBER.fullmatch(t):  # a well-formed number out of range: say so, not "not a Real"
            raise
        return text


def format_number(x: float | int) -> str:
    """A bound or value as a person reads it: whole numbers without a point (2147483647, not
    2.14748e+09), others in their shortest exact form (0.005, 1e+60)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if math.isfinite(x) and x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(float(x))


def option_number(kind: str = "Real", minimum: float | None = None, positive: bool = False):
    """An argparse type: the text as a number of `kind` ('Real' or 'Integer') by parse_number,
    at least `minimum`, above 0 if `positive`. argparse names the option in its message."""
    def convert(text: str):
        try:
            value = parse_number(text)
        except NumberTextError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        if kind == "Integer":
            if isinstance(value, float):
                raise argparse.ArgumentTypeError(f"{text} is not a whole number")
        else:
            value = float(value)
        if positive and not value > 0:
            raise argparse.ArgumentTypeError(f"{text} must be a positive number")
        if minimum is not None and value < minimum:
            raise argparse.ArgumentTypeError(f"{text} must be at least {format_number(minimum)}")
        return value
    convert.__name__ = "integer" if kind == "Integer" else "number"  # argparse's "invalid <name> value"
    return convert
