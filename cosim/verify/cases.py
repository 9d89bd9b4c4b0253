"""The cases of a test plan: the [matrix]'s combinations (named 'var=value, ...') and the named
[[case]] tables, each with its start values (the plan's [start], then its .ssv files, then its
own) and its faults, placed on the system's connections before anything runs."""

from __future__ import annotations

import fnmatch
import itertools
import math
from dataclasses import dataclass, field

from cosim.base.number_text import format_number
from cosim.manipulators import KINDS as FAULT_KINDS
from cosim.manipulators import Fault
from cosim.plan import Plan
from cosim.ssp import read_ssv
from cosim.system import System, SystemDescriptionError, checked_value, kind, parse_port, with_article
from cosim.verify.reader import Reader, flatten
from cosim.verify.verdicts import VERDICTS

CASE = {"name", "start", "params", "fault", "expect"}
FAULT = {"variable", "kind", "value", "seed", "start", "end"}
VALUELESS = {"stuck": "it holds the clean value of its first point", "nan": "it delivers NaN"}  # take no value
DRAWS = ("noise", "dropout")  # the fault kinds that draw random numbers (and take a seed)


@dataclass(frozen=True)
class Case:
    name: str
    start: dict = field(default_factory=dict)  # comp.var -> value: the plan's [start], the .ssv files, its own
    faults: tuple[Fault, ...] = ()
    expect: dict = field(default_factory=dict)  # requirement id -> the verdict expected (default satisfied)
    number: int = 0  # its place in the plan, from 1 (its files are named by it)


def start_values(r: Reader, system: System, table, where: str) -> dict:
    if not isinstance(table, dict):
        r.problem(where, "must be a table of component.variable = value")
        return {}
    values = {}
    for key, value in flatten(table).items():
        checked = start_value(r, system, key, value, f"{where}.{key}")
        if checked is not None:
            values[key] = checked
    return values


def start_value(r: Reader, system: System, key: str, value, where: str):
    try:
        comp, var = parse_port(key)
    except ValueError as exc:
        r.problem(where, str(exc))
        return None
    if comp not in system.components:
        r.problem(where, f"no component {comp!r} (components: {', '.join(system.components)})")
        return None
    found = system.components[comp].element(var)
    if found is None:
        r.problem(where, f"{comp} has no variable {var!r}")
        return None
    v = found[0]
    if v.causality not in ("parameter", "input"):
        r.problem(where, f"{key} is {with_article(v.causality)}, which takes no "
                  "start value (parameters and inputs do)")
        return None
    try:
        return checked_value(kind(v), v.min, v.max, value, key)
    except SystemDescriptionError as exc:
        r.problem(where, "; ".join(exc.problems))
        return None


def matrix_cases(r: Reader, system: System, table) -> list[tuple[str, dict]]:
    """(name, start values) per combination of the matrix's values, in the order written."""
    if not isinstance(table, dict):
        r.problem("matrix", "must be a table of component.variable = [values]")
        return []
    axes = []
    for key, values in flatten(table).items():
        where = f"matrix.{key}"
        if not isinstance(values, list) or not values:
            r.problem(where, "must be a non-empty list of values")
            continue
        checked = [start_value(r, system, key, v, f"{where}[{i}]") for i, v in enumerate(values)]
        if None in checked:  # refused (a string, a list, a date, out of range): said, and no case is named by it
            continue
        if len(set(checked)) != len(checked):
            r.problem(where, "lists a value twice")
        axes.append([(key, v, shown) for v, shown in zip(checked, values, strict=True)])  # named as written
    cases = []
    for combination in itertools.product(*axes) if axes else ():  # no axes: no cases (not one unnamed)
        name = ", ".join(f"{key}={_shown(shown)}" for key, _, shown in combination)
        cases.append((name, {key: value for key, value, _ in combination}))
    return cases


def _shown(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    return format_number(value)


def _fault(r: Reader, table, where: str, start_time: float, stop_time: float) -> Fault | None:
    table = r.keys(table, FAULT, where)
    if not table:
        return None
    variable = r.text(table.get("variable"), f"{where}.variable")
    fault_kind = table.get("kind")
    if fault_kind not in FAULT_KINDS:
        r.problem(f"{where}.kind", f"{fault_kind!r} is not one of {', '.join(FAULT_KINDS)}")
        return None
    if fault_kind not in VALUELESS and "value" not in table:
        r.problem(f"{where}.value", f"a {fault_kind} fault needs a value")
        return None
    if fault_kind in VALUELESS and "value" in table:  # a value that is silently ignored misleads its reader
        r.problem(f"{where}.value", f"a {fault_kind} fault takes no value ({VALUELESS[fault_kind]}); "
                  + ("for a fixed value use kind = \"override\"" if fault_kind == "stuck" else "remove it"))
        return None
    if "seed" in table and fault_kind not in DRAWS:
        r.problem(f"{where}.seed", f"a {fault_kind} fault draws no random numbers: only {' and '.join(DRAWS)} "
                  "faults take a seed")
        return None
    numbers = {k: r.number(table[k], f"{where}.{k}") for k in ("value", "start", "end") if k in table}
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        r.problem(f"{where}.seed", f"{seed!r} is not a whole number >= 0")
        return None
    if variable is None or None in numbers.values():
        return None
    start, end = numbers.get("start", start_time), numbers.get("end", math.inf)
    run = f"[{format_number(start_time)}, {format_number(stop_time)})"
    if start < start_time:
        r.problem(f"{where}.start", f"{format_number(start)} is before the run's start, {format_number(start_time)}: "
                  f"a fault acts inside the run {run} (leave start out to fault from the start)")
        return None
    if start >= stop_time:
        r.problem(f"{where}.start", f"{format_number(start)} is not before the run's stop time, "
                  f"{format_number(stop_time)}: the fault would never act")
        return None
    if end <= start:
        r.problem(f"{where}.end", f"{format_number(end)} is not after its start, {format_number(start)}: the fault "
                  "would never act")
        return None
    try:
        return Fault(variable, fault_kind, float(numbers.get("value", 0.0)), seed, float(start),
                     float(numbers.get("end", math.inf)))
    except ValueError as exc:
        r.problem(where, str(exc))
        return None


def applies(requirement, case: str) -> bool:
    """Whether a requirement's case globs take this case."""
    return any(fnmatch.fnmatchcase(case, pattern) for pattern in requirement.cases)


def named_case(r: Reader, system: System, table, where: str, common: dict, times: tuple[float, float],
               requirements: list) -> Case | None:
    table = r.keys(table, CASE, where)
    name = r.text(table.get("name"), f"{where}.name")
    start = dict(common)
    params = table.get("params", [])
    if not isinstance(params, list):
        r.problem(f"{where}.params", "must be a list of .ssv files")
        params = []
    for i, item in enumerate(params):
        path = r.file(item, f"{where}.params[{i}]", (".ssv",))
        if path is not None:
            try:
                values = read_ssv(path)
            except SystemDescriptionError as exc:
                r.problem(f"{where}.params[{i}]", "; ".join(exc.problems))
                continue
            for key, value in values.items():
                checked = start_value(r, system, key, value, f"{where}.params[{i}] ({item}): {key}")
                if checked is not None:
                    start[key] = checked
    start.update(start_values(r, system, table.get("start", {}), f"{where}.start"))
    faults = table.get("fault", [])
    if not isinstance(faults, list):
        r.problem(f"{where}.fault", "must be an array of tables [[case.fault]]")
        faults = []
    placed = [_fault(r, f, f"{where}.fault[{i}]", *times) for i, f in enumerate(faults)]
    if None in placed or name is None:
        return None
    try:
        Plan(system, list(system.components), [], tuple(placed))
    except SystemDescriptionError as exc:
        for p in exc.problems:
            r.problem(f"{where}.fault", p)
        return None
    return Case(name, start, tuple(placed), _expect(r, table.get("expect", {}), f"{where}.expect", name, requirements))


def _expect(r: Reader, table, where: str, name: str, requirements: list) -> dict:
    """The verdicts a case expects, by requirement id (default: satisfied)."""
    if not isinstance(table, dict):
        r.problem(where, "must be a table of requirement id = verdict")
        return {}
    by_id = {q.id: q for q in requirements}
    for rid, verdict in table.items():
        if rid not in by_id:
            r.problem(f"{where}.{rid}", f"no requirement has the id {rid!r}")
        elif not applies(by_id[rid], name):
            r.problem(f"{where}.{rid}", f"requirement {rid} does not apply to {name!r} "
                      f"(its cases: {list(by_id[rid].cases)})")
        if verdict not in VERDICTS:
            r.problem(f"{where}.{rid}", f"{verdict!r} is not one of {', '.join(VERDICTS)}")
    return dict(table)


