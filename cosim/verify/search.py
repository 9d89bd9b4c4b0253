"""The [search] table of a test plan: the ranges `cosim falsify` searches (docs/verify.md), read
strictly as the rest of the plan is (every problem at once, each named `search.<key>`).

    [search]
    "plant.sigma_w" = [0.2, 1.5]          # a Real start value: any value in [lo, hi]
    "plant.seed" = [1, 1000]              # an Integer: a whole number in [lo, hi]
    [[search.fault]]                      # a fault of each candidate, keys as a [[case.fault]]'s
    variable = "controller.z"
    kind = "bias"
    value = [0.0, 2.0]                    # any of value, seed, start, end: a number or [lo, hi]
    start = [20.0, 100.0]

A candidate is a point u of the unit cube, one coordinate per range in the order written (the
start values, then each fault's value, seed, start, end): a Real's value is lo + u (hi - lo), a
whole number's (an Integer, a seed, a delay's steps) lo + floor(u (hi - lo + 1)), capped at hi,
so that each of them is as likely under a uniform u. The candidate's case is the plan's
[start] with the searched start values over it, and the faults with the searched keys."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.manipulators import Fault
from cosim.plan import Plan
from cosim.system import System, SystemDescriptionError, kind, parse_port
from cosim.verify.cases import FAULT, Case, _fault, start_value, start_values
from cosim.verify.reader import Reader, flatten, shown_value

RANGED = ("value", "seed", "start", "end")  # the keys of a fault that may be ranges, in the order searched


@dataclass(frozen=True)
class Dimension:
    name: str  # 'plant.sigma_w', or 'fault[0].value'
    lo: float
    hi: float
    whole: bool  # takes whole numbers (an Integer variable, a seed, a delay's steps)

    def value(self, u: float):
        u = min(1.0, max(0.0, float(u)))
        if self.whole:
            return int(min(self.hi, self.lo + math.floor(u * (self.hi - self.lo + 1))))
        return float(min(self.hi, max(self.lo, self.lo + u * (self.hi - self.lo))))


@dataclass(frozen=True)
class Space:
    dimensions: tuple[Dimension, ...]
    start: dict  # the plan's [start]: every candidate's start values, under the searched ones
    faults: tuple[dict, ...]  # each fault's keys (Fault's fields), the searched ones filled per candidate

    def values(self, u) -> dict:
        """name -> the value of each range at the candidate u."""
        return {d.name: d.value(x) for d, x in zip(self.dimensions, np.asarray(u, float), strict=True)}

    def case(self, values: dict, name: str) -> Case:
        start = {**self.start, **{k: v for k, v in values.items() if not k.startswith("fault[")}}
        faults = []
        for i, fixed in enumerate(self.faults):
            keys = {**fixed, **{k: values[f"fault[{i}].{k}"] for k in RANGED if f"fault[{i}].{k}" in values}}
            faults.append(Fault(keys["variable"], keys["kind"], float(keys["value"]), int(keys["seed"]),
                                float(keys["start"]), float(keys["end"])))
        return Case(name, start, tuple(faults))


def read_search(r: Reader, system: System, data: dict, times: tuple[float, float]) -> Space | None:
    """The plan's [search] (data: the whole plan as TOML read it), checked against the system;
    None when it has problems (each said through r)."""
    table = data.get("search")
    if table is None:
        r.problem("search", "cosim falsify searches the ranges of a [search] table: the plan has none "
                  "(docs/verify.md, Falsification)")
        return None
    if not isinstance(table, dict):
        r.problem("search", "must be a table of component.variable = [lo, hi] and [[search.fault]]")
        return None
    before = len(r.problems)
    dimensions = [d for key, spec in flatten({k: v for k, v in table.items() if k != "fault"}).items()
                  if (d := _start_range(r, system, key, spec, f"search.{key}")) is not None]
    faults = table.get("fault", [])
    if not isinstance(faults, list):
        r.problem("search.fault", "must be an array of tables [[search.fault]]")
        faults = []
    fixed = []
    for i, spec in enumerate(faults):
        found = _fault_ranges(r, spec, f"search.fault[{i}]", times)
        if found is not None:
            fixed.append(found[0])
            dimensions += [Dimension(f"fault[{i}].{d.name}", d.lo, d.hi, d.whole) for d in found[1]]
    if not dimensions and len(r.problems) == before:
        r.problem("search", "searches nothing: give component.variable = [lo, hi] or a [[search.fault]] with a range")
    if len(r.problems) > before:
        return None
    space = Space(tuple(dimensions), start_values(Reader(r.path), system, data.get("start", {}), "start"),
                  tuple(fixed))
    try:  # the faults placed on the system, as a case's are
        Plan(system, list(system.components), [], space.case(space.values(np.zeros(len(dimensions))), "").faults)
    except SystemDescriptionError as exc:
        for p in exc.problems:
            r.problem("search.fault", p)
        return None
    return space


def _pair(r: Reader, spec, where: str, whole: bool) -> tuple | None:
    """[lo, hi], lo below hi (whole numbers where the values are)."""
    if not (isinstance(spec, list) and len(spec) == 2):
        r.problem(where, f"{shown_value(spec)}: a range is [lo, hi]")
        return None
    lo, hi = (r.number(v, where) for v in spec)
    if lo is None or hi is None:
        return None
    if whole and not all(float(v).is_integer() for v in spec):
        r.problem(where, f"{shown_value(spec)}: whole numbers only (the values are)")
        return None
    if not lo < hi:
        r.problem(where, f"{shown_value(spec)}: lo must be below hi (a fixed value belongs in [start] or the fault)")
        return None
    return lo, hi


def _start_range(r: Reader, system: System, key: str, spec, where: str) -> Dimension | None:
    """A start value's range: a Real's or an Integer's, each end a value the variable takes."""
    type_kind = _declared_kind(system, key)
    if type_kind is None:
        start_value(r, system, key, 0, where)  # says what is wrong with the name
        return None
    if type_kind not in ("Real", "Integer"):
        r.problem(where, f"{key} is {type_kind}: only Real and Integer start values are searched (set it in [start])")
        return None
    pair = _pair(r, spec, where, type_kind == "Integer")
    if pair is None or None in (start_value(r, system, key, v, where) for v in pair):
        return None
    return Dimension(key, pair[0], pair[1], type_kind == "Integer")


def _declared_kind(system: System, key: str) -> str | None:
    """The kind of a parameter or input `key` (start_value checked the rest), else None."""
    try:
        comp, var = parse_port(key)
        found = system.components[comp].element(var)
    except (ValueError, KeyError):
        return None
    return kind(found[0]) if found and found[0].causality in ("parameter", "input") else None


def _fault_ranges(r: Reader, spec, where: str, times: tuple[float, float]) -> tuple[dict, list[Dimension]] | None:
    """A searched fault: (its keys, the searched ones at their lows; its ranges), checked as a
    [[case.fault]] at its two corners: every key at its low (end at its high), and every key at
    its high (end at its low)."""
    spec = r.keys(spec, FAULT, where)
    if not spec:
        return None
    ranges, ok = [], True
    for key in RANGED:
        if isinstance(spec.get(key), list):
            whole = key == "seed" or (key == "value" and spec.get("kind") == "delay")
            pair = _pair(r, spec[key], f"{where}.{key}", whole)
            ok &= pair is not None
            if pair is not None:
                ranges.append(Dimension(key, pair[0], pair[1], whole))
    if not ok:
        return None
    corners = [{**spec, **{d.name: (d.hi if (d.name == "end") != (side == 1) else d.lo) for d in ranges}}
               for side in (0, 1)]
    said, placed = set(r.problems), []
    for corner in corners:
        probe = Reader(r.path)
        placed.append(_fault(probe, corner, where, *times))
        for p in probe.problems:
            if p not in said:
                r.problems.append(p)
                said.add(p)
    if None in placed:
        return None
    f = placed[0]
    return {"variable": f.variable, "kind": f.kind, "value": f.value, "seed": f.seed, "start": f.start,
            "end": f.end}, ranges
