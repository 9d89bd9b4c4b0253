"""A test plan (TOML, docs/verify.md), read strictly: every key it does not know, every value of
the wrong type or out of range, every name the system does not have is a PlanError naming the
file and the key, all of them at once, before anything runs.

    system = "loop.ssp"        # .ssp or .ssd, relative to the plan
    stop_time, step, method    # default: the system file's, as `cosim` takes them
    record = [...]             # signals to keep beside those the requirements read
    [start]                    # start values of every case
    [matrix]                   # variable -> values: a case per combination, 'a=1, b=2'
    [[case]]                   # named cases: start, params (.ssv), [[case.fault]], expect
    [[requirement]]            # id, text, kind, cases (globs), window, and the kind's keys
"""

from __future__ import annotations

import fnmatch
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path

import numpy as np

from cosim.algorithm import ALGORITHMS, GAUSS_SEIDEL
from cosim.numbers import format_number
from cosim.results import load_csv
from cosim.simulation import step_count
from cosim.ssp import read_system
from cosim.system import System, SystemDescriptionError, kind, parse_port
from cosim.toml_input import read_toml
from cosim.verify.cases import Case, applies, matrix_cases, named_case, start_values
from cosim.verify.reader import PlanError, Reader
from cosim.verify.requirements import KINDS, Requirement, Tube

TOP = {"description", "system", "stop_time", "step", "method", "record", "start", "matrix", "case", "requirement"}


@dataclass(frozen=True)
class TestPlan:
    path: Path
    description: str
    system_path: Path
    start_time: float
    stop_time: float
    step: float
    method: str
    record: tuple[str, ...]
    cases: tuple[Case, ...]
    requirements: tuple[Requirement, ...]
    sources: dict  # each connected input 'comp.var' -> the output 'comp.var' that feeds it
    __test__ = False  # not a pytest class, whatever its name

    def applies(self, requirement: Requirement, case: Case) -> bool:
        return applies(requirement, case.name)

    def recorded(self) -> list[str]:
        """What every run records: the plan's record, what the requirements read and what each
        fault follows, except what faults deliver (recorded with them)."""
        names = list(self.record)
        names += [s for r in self.requirements for s in r.signals()]
        names += [f.variable for c in self.cases for f in c.faults]
        return [n for n in dict.fromkeys(names) if not n.startswith("delivered:")]

    def select(self, patterns: list[str] | None) -> "TestPlan":
        """The plan with only the cases whose names match one of the globs (--cases)."""
        if not patterns:
            return self
        for pattern in patterns:
            if not any(fnmatch.fnmatchcase(c.name, pattern) for c in self.cases):
                raise PlanError([f"--cases {pattern!r}: matches none of {', '.join(repr(c.name) for c in self.cases)}"])
        cases = tuple(c for c in self.cases if any(fnmatch.fnmatchcase(c.name, p) for p in patterns))
        return replace(self, cases=cases)


def _field(r: Reader, type_: str, value, where: str):
    """A requirement's key in the type its dataclass declares."""
    if type_.startswith("float"):
        return r.number(value, where)
    if type_.startswith("str"):
        return r.text(value, where)
    if type_ == "tuple[str, ...]":
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, list) or not items or not all(isinstance(p, str) and p for p in items):
            r.problem(where, f"{value!r}: a glob pattern or a non-empty list of them")
            return None
        return tuple(items)
    if type_.startswith("tuple[float, float]"):
        pair = [r.number(v, where) for v in value] if isinstance(value, list) and len(value) == 2 else None
        if pair is None:
            r.problem(where, f"{value!r}: expected [t0, t1]")
        if pair is None or None in pair:
            return None
        if not pair[0] < pair[1]:
            r.problem(where, f"{value!r}: t0 must be before t1")
            return None
        return tuple(float(v) for v in pair)
    raise AssertionError(type_)


def _requirement(r: Reader, table, where: str) -> Requirement | None:
    if not isinstance(table, dict):
        r.problem(where, "must be a table [[requirement]]")
        return None
    req_kind = table.get("kind")
    if req_kind not in KINDS:
        r.problem(f"{where}.kind", f"{req_kind!r} is not one of {', '.join(KINDS)}")
        return None
    declared = [f for f in fields(KINDS[req_kind]) if f.name != "reference_data"]
    r.keys(table, {f.name for f in declared}, where)
    values, missing = {}, False
    for f in declared:
        if f.name in table:
            values[f.name] = _field(r, str(f.type), table[f.name], f"{where}.{f.name}")
            missing |= values[f.name] is None
        elif f.default is MISSING and f.default_factory is MISSING:
            r.problem(f"{where}.{f.name}", f"a {req_kind} requirement needs it")
            missing = True
    if missing:
        return None
    try:
        requirement = KINDS[req_kind](**values)
    except ValueError as exc:
        r.problem(where, str(exc))
        return None
    if isinstance(requirement, Tube):
        return _tube_reference(r, requirement, where)
    return requirement


def _tube_reference(r: Reader, tube: Tube, where: str) -> Tube | None:
    path = r.file(tube.file, f"{where}.file", (".csv",))
    if path is None:
        return None
    try:
        table = load_csv(path)
    except (OSError, ValueError, IndexError, TypeError) as exc:
        r.problem(f"{where}.file", f"{tube.file}: cannot be read as CSV ({exc})")
        return None
    names = table.dtype.names or ()
    if tube.column not in names[1:]:
        r.problem(f"{where}.column", f"{tube.column!r} is not a column of {tube.file} ({', '.join(names[1:])})")
        return None
    t, y = np.atleast_1d(table[names[0]]).astype(float), np.atleast_1d(table[tube.column]).astype(float)
    if t.size < 2 or np.any(np.diff(t) < 0) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        r.problem(f"{where}.file", f"{tube.file}: needs two or more rows of finite values, times not decreasing")
        return None
    return Tube(**{**{f.name: getattr(tube, f.name) for f in fields(tube)}, "reference_data": (t, y)})


def _signal(r: Reader, system: System, name: str, where: str, delivered: set[str] | None) -> None:
    """A signal a requirement or the record names: a system input, a scalar Real variable of a
    component, or what a fault delivers (delivered: the faulted variables, None: any)."""
    if name in system.inputs:
        return
    if name.startswith("delivered:"):
        if delivered is not None and name[len("delivered:"):] not in delivered:
            r.problem(where, f"{name!r}: no fault on {name[len('delivered:'):]} in every case it applies to")
        return
    try:
        comp, var = parse_port(name)
    except ValueError as exc:
        r.problem(where, str(exc))
        return
    c = system.components.get(comp)
    if c is None:
        r.problem(where, f"{name!r}: no component {comp!r} (components: {', '.join(system.components)})")
    elif var not in c.variables:
        r.problem(where, f"{name!r}: {comp} has no variable {var!r}")
    elif kind(c.variables[var]) != "Real" or c.variables[var].dimensions:
        r.problem(where, f"{name!r}: only scalar Real variables can be read")


def _experiment(r: Reader, data: dict, system: System) -> tuple[float, float, float, str] | None:
    x = system.experiment
    stop = r.number(data["stop_time"], "stop_time", positive=True) if "stop_time" in data else x.stop_time
    step = r.number(data["step"], "step", positive=True) if "step" in data else x.step
    method = data.get("method", GAUSS_SEIDEL)
    if method not in ALGORITHMS:
        r.problem("method", f"{method!r} is not one of {', '.join(ALGORITHMS)}")
    if stop is None or step is None:
        for key, value, why in (("stop_time", stop, "DefaultExperiment stopTime"),
                                ("step", step, "fixed-step annotation")):
            if value is None and key not in data:
                r.problem(key, f"the system file has no {why}: give {key}")
        return None
    try:
        step_count(x.start_time, stop, step)
    except ValueError as exc:
        r.problem("stop_time, step", str(exc))
        return None
    return x.start_time, float(stop), float(step), method


def read_plan(path: str | Path) -> TestPlan:
    """The plan at path, checked against its system; PlanError listing every problem."""
    path = Path(path).resolve()
    try:
        data = read_toml(path)
    except ValueError as exc:
        raise PlanError([str(exc)]) from None
    except OSError as exc:
        raise PlanError([f"{path}: {exc.strerror or exc}"]) from None
    r = Reader(path)
    r.keys(data, TOP, "")
    system_path = r.file(data.get("system"), "system", (".ssp", ".ssd"))
    if system_path is None:
        raise PlanError(r.problems)
    try:
        system = read_system(system_path)
    except SystemDescriptionError as exc:
        raise PlanError([f"{path}: system: {p}" for p in exc.problems]) from None
    try:
        plan = _read(r, data, path, system_path, system)
    finally:
        if getattr(system, "resources", None) is not None:
            system.resources.cleanup()
    if r.problems:
        raise PlanError(r.problems)
    return plan


def _read(r: Reader, data: dict, path: Path, system_path: Path, system: System) -> TestPlan | None:
    experiment = _experiment(r, data, system)
    if experiment is None:
        return None
    start_time, stop_time, step, method = experiment
    tables = data.get("requirement", [])
    if not isinstance(tables, list) or not tables:
        r.problem("requirement", "a plan needs at least one [[requirement]]")
        tables = tables if isinstance(tables, list) else []
    requirements = [q for i, t in enumerate(tables) if (q := _requirement(r, t, f"requirement[{i}]")) is not None]
    common = start_values(r, system, data.get("start", {}), "start")
    cases = [Case(name, {**common, **values}) for name, values in matrix_cases(r, system, data.get("matrix", {}))]
    tables = data.get("case", [])
    if not isinstance(tables, list):
        r.problem("case", "must be an array of tables [[case]]")
        tables = []
    cases += [c for i, t in enumerate(tables) if (c := named_case(r, system, t, f"case[{i}]", common,
                                                                  (start_time, stop_time), requirements)) is not None]
    if not cases and not r.problems:
        cases = [Case("nominal", common)]
    cases = [replace(c, number=i + 1) for i, c in enumerate(cases)]
    names = [c.name for c in cases]
    for name in sorted({n for n in names if names.count(n) > 1}):
        r.problem("case", f"two cases are named {name!r}")
    record = data.get("record", [])
    if not isinstance(record, list) or not all(isinstance(s, str) for s in record):
        r.problem("record", "must be a list of signal names")
        record = []
    for i, name in enumerate(record):
        _signal(r, system, name, f"record[{i}]", None)
    if system.inputs:
        r.problem("system", f"it has system inputs ({', '.join(system.inputs)}): a plan runs a closed system "
                  "(connect each input to a source FMU)")
    sources = {".".join(c.target): ".".join(c.source) for c in system.connections}
    plan = TestPlan(path, str(data.get("description", "")), system_path, start_time, stop_time, step, method,
                    tuple(record), tuple(cases), tuple(requirements), sources)
    _check_requirements(r, system, plan)
    return plan


def _check_requirements(r: Reader, system: System, plan: TestPlan) -> None:
    ids = [q.id for q in plan.requirements]
    for rid in sorted({i for i in ids if ids.count(i) > 1}):
        r.problem("requirement", f"two requirements have the id {rid!r}")
    for i, q in enumerate(plan.requirements):
        where = f"requirement[{i}] ({q.id})"
        applies = [c for c in plan.cases if plan.applies(q, c)]
        if not applies and plan.cases:
            r.problem(f"{where}.cases", f"{list(q.cases)} matches no case")
        delivered = set.intersection(*({f.variable for f in c.faults} for c in applies)) if applies else set()
        for name in q.signals():
            _signal(r, system, name, where, delivered)
        if q.window is not None and not (plan.start_time <= q.window[0] and q.window[1] <= plan.stop_time):
            r.problem(f"{where}.window", f"{list(q.window)} is not inside the run "
                      f"[{format_number(plan.start_time)}, {format_number(plan.stop_time)}]")
        component = getattr(q, "component", None)
        if component is not None and component not in system.components:
            r.problem(f"{where}.component", f"no component {component!r}")


