"""A test plan (TOML, docs/verify.md), read strictly: every key it does not know, every value of
the wrong type or out of range, every name the system does not have is a PlanError naming the
file and the key, all of them at once, before anything runs.

    system = "loop.ssp"        # .ssp or .ssd, relative to the plan
    stop_time, step, method    # default: the system file's, as `cosim` takes them
    record = [...]             # signals to keep beside those the requirements read
    [start]                    # start values of every case
    [matrix]                   # variable -> values: a case per combination, 'a=1, b=2'
    [random]                   # count, seed, variable -> distribution: drawn cases (random_cases)
    [[case]]                   # named cases: start, params (.ssv), [[case.fault]], expect
    [[requirement]]            # id, text, kind, cases (globs), window, and the kind's keys
    [search]                   # ranges `cosim falsify` searches (cosim.verify.search); verify ignores it
"""

from __future__ import annotations

import fnmatch
from collections import Counter
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path

import numpy as np

from cosim.algorithm import ALGORITHMS, GAUSS_SEIDEL
from cosim.base.budget import size_text
from cosim.base.number_text import format_number
from cosim.base.toml_input import read_toml
from cosim.observers import Recorder
from cosim.plan import Plan
from cosim.results import load_csv
from cosim.simulation import step_count
from cosim.ssp import read_system
from cosim.system import System, SystemDescriptionError, kind, parse_port
from cosim.verify.cases import Case, applies, matrix_cases, named_case, start_values
from cosim.verify.random_cases import random_cases
from cosim.verify.reader import PlanError, Reader
from cosim.verify.requirements import KINDS, Requirement, RequirementError, Tube

MAX_PLAN_BYTES = 2**20
MAX_DESCRIPTION = 20_000  # characters: the report's first paragraph
TOP = {"description", "system", "stop_time", "step", "method", "record", "start", "matrix", "random", "case",
       "requirement", "search"}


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
    inputs: tuple[Path, ...] = ()  # every file the plan reads (the plan, the system, its FMUs, .ssv, CSV)
    case_bytes: int = 0  # the memory one case's run allocates (its frame and its result), the largest case's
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

    def select(self, patterns: list[str] | None) -> TestPlan:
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
    if type_ == "bool":
        if not isinstance(value, bool):
            r.problem(where, f"{value!r}: true or false")
            return None
        return value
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
    except RequirementError as exc:
        for problem in exc.problems:
            r.problem(where, problem)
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


def read_plan(path: str | Path, more=None) -> TestPlan:
    """The plan at path, checked against its system; PlanError listing every problem. more(r,
    system, data, plan): a command's own part of the plan read with the rest (cosim falsify's
    [search]), its problems said through r."""
    path = Path(path).resolve()
    try:
        if path.stat().st_size > MAX_PLAN_BYTES:  # a plan is a page of text: anything larger is not one
            raise PlanError([f"{path}: {size_text(path.stat().st_size)}; a test plan is at most "
                             f"{size_text(MAX_PLAN_BYTES)}"])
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
        if more is not None and plan is not None:
            more(r, system, data, plan)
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
    requirements, places = [], []  # the valid ones, and each one's place in the file: requirement[i] (id)
    for i, table in enumerate(tables):
        where = _place(i, table)
        q = _requirement(r, table, where)
        if q is None:  # its other problems said, the names it reads are checked all the same
            _loose_signals(r, system, table, where)
            continue
        requirements.append(q)
        places.append(where)
    common = start_values(r, system, data.get("start", {}), "start")
    cases = [Case(name, {**common, **values}) for name, values in matrix_cases(r, system, data.get("matrix", {}))]
    if "random" in data:
        cases += [Case(name, {**common, **values}) for name, values in random_cases(r, system, data["random"])]
    tables = data.get("case", [])
    if not isinstance(tables, list):
        r.problem("case", "must be an array of tables [[case]]")
        tables = []
    cases += [c for i, t in enumerate(tables) if (c := named_case(r, system, t, f"case[{i}]", common,
                                                                  (start_time, stop_time), requirements)) is not None]
    if not cases and not r.problems:
        cases = [Case("nominal", common)]
    cases = [replace(c, number=i + 1) for i, c in enumerate(cases)]
    statistical = {q.id for q in requirements if q.statistical}
    for c in cases:
        for rid in sorted(statistical & set(c.expect)):
            r.problem(f"case {c.name!r}: expect.{rid}", "a statistical requirement is judged over the cases, "
                      "not on one: give its expected verdict as its own `expected`")
    names = Counter(c.name for c in cases)
    for name in sorted(n for n, times in names.items() if times > 1):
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
    fmus = [c.fmu for c in system.components.values()] if system_path.suffix.lower() == ".ssd" else []
    description = data.get("description", "")
    if description != "" and r.text(description, "description", MAX_DESCRIPTION) is None:
        description = ""
    plan = TestPlan(path, description, system_path, start_time, stop_time, step, method,
                    tuple(record), tuple(cases), tuple(requirements), sources, tuple(dict.fromkeys([*r.files, *fmus])))
    _check_requirements(r, system, plan, places)
    return replace(plan, case_bytes=_case_bytes(system, plan)) if not r.problems else plan


def _case_bytes(system: System, plan: TestPlan) -> int:
    """What one case's run allocates (cosim.observers.Recorder.memory_needed, for the case with
    the most faults): known before anything runs, so that a plan too large is refused first."""
    ports = [parse_port(name) for name in plan.recorded() if name not in system.inputs]
    faults = max((c.faults for c in plan.cases), key=len, default=())
    recorder = Recorder(Plan(system, list(system.components), ports, faults), ports, [])
    return recorder.memory_needed(step_count(plan.start_time, plan.stop_time, plan.step))


def _place(i: int, table) -> str:
    """requirement[i], with its id where it has one: how every message names a requirement."""
    rid = table.get("id") if isinstance(table, dict) else None
    return f"requirement[{i}] ({rid})" if isinstance(rid, str) and rid.strip() else f"requirement[{i}]"


def _loose_signals(r: Reader, system: System, table, where: str) -> None:
    """The signals an unusable requirement names, checked too (every problem at once)."""
    for key in ("signal", "reference"):
        if isinstance(table, dict) and isinstance(table.get(key), str):
            _signal(r, system, table[key], f"{where}.{key}", None)


def _check_requirements(r: Reader, system: System, plan: TestPlan, places: list[str]) -> None:
    ids = [q.id for q in plan.requirements]
    for rid in sorted({i for i in ids if ids.count(i) > 1}):
        r.problem("requirement", f"two requirements have the id {rid!r}")
    for where, q in zip(places, plan.requirements, strict=True):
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


