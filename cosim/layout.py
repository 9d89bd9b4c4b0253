"""What the runs of one layout share (cosim.simulation.Simulation.layout: the frame's plan and
the recorder of runs with one set of faults), made by the first run that needs it instead of
by every run: initialisation's value references, arrays and C calls, and for runs without
faults the step loop's buffers, specs and kernel structs. What belongs to one run (its frame,
times, faults' draws, input events) is never kept here."""

from __future__ import annotations

import ctypes
import math

from cosim.observers import Recorder
from cosim.plan import Plan
from cosim.slave import Slave
from cosim.system import INT32, kind


def value_references(vrs: list[int]):
    """Value references as the ctypes array the FMI functions take (one element at least)."""
    return (ctypes.c_uint * max(1, len(vrs)))(*vrs)


def start_check(comp: str, component, var: str, v) -> tuple:
    """What Simulation._overrides needs to take a value for this variable without checked_value:
    (comp, the component, var, its kind, lower and upper bound, -inf and inf where it has none)."""
    lo, hi = (None if x is None or x == "" else float(x) for x in (v.min, v.max))
    k = kind(v)
    if k == "Integer":  # what checked_value also holds an Integer to
        lo, hi = max(lo if lo is not None else -math.inf, INT32[0]), min(hi if hi is not None else math.inf, INT32[1])
    return (comp, component, var, k, -math.inf if lo is None else lo, math.inf if hi is None else hi)


class Layout:
    """A layout (Simulation.layout: the frame's plan and the recorder of runs with one set of
    faults) and what its runs reuse instead of making it again each run, made by the first run
    that needs it: `initial`, the value references and arrays of initialisation's gets and sets
    (Simulation._initial); and for the runs without faults, whose step loop is the same run after
    run, the input buffers, the step specs and the compiled kernel's structs over them. What
    belongs to one run (its frame, times, faults' draws, input events) is never kept here."""

    def __init__(self, plan: Plan, recorder: Recorder):
        self.plan, self.recorder = plan, recorder
        self.initial: Initial | None = None
        self.bufs: dict | None = None
        self.specs: list | None = None
        self.components: tuple | None = None

    def forget(self) -> None:
        """Drop what points into the instances (Simulation.close)."""
        self.initial = self.bufs = self.specs = self.components = None


class Group:
    """Values one source gives in initialisation, got in one call: `get` (the C function and its
    arguments) reads them into `values`; name: the function's, for its failure."""

    __slots__ = ("source", "name", "get", "values")

    def __init__(self, source: Slave, vrs: list[int]):
        self.source, self.name, self.values = source, source.fn("get"), (ctypes.c_double * len(vrs))()
        self.get = (source.c_function(self.name), *source.array_args(value_references(vrs), len(vrs), self.values))


class ComponentCalls:
    """One component's initialisation calls after its start values: its connected inputs `feeds`
    ((slot, group, place in the group, the faults on the way, the input's name); cosim.plan's
    feeds), the set of its n_in inputs (the C function, value references in_vr), its exit, the
    get of its first row's `reads` into `read` (frame columns `columns`) and its terminate: the
    C functions with their arguments (Slave.c_function), each with its name for its failure."""

    __slots__ = ("name", "slave", "feeds", "set_name", "set", "in_vr", "n_in", "exit_name", "exit", "get_name",
                 "reads", "read", "columns", "terminate_name", "terminate")

    def __init__(self, name: str, slave: Slave, plan: Plan, feeds: list):
        inputs, reads = plan.inputs[name], plan.reads[name]
        self.name, self.slave, self.feeds = name, slave, feeds
        self.set_name, self.get_name = slave.fn("set"), slave.fn("get")
        self.set, self.n_in = slave.c_function(self.set_name), len(inputs)
        self.in_vr = value_references([slave.variables[v].valueReference for _, v in inputs])
        self.read, self.columns = (ctypes.c_double * max(1, len(reads)))(), [plan.column[(name, v)] for v in reads]
        read_vrs = value_references([slave.variables[v].valueReference for v in reads])
        self.reads = (slave.c_function(self.get_name), *slave.array_args(read_vrs, len(reads), self.read)) if reads \
            else ()
        (exit_, args), (terminate, _) = slave.instance_call("exit"), slave.instance_call("terminate")
        self.exit_name, self.exit = slave.fn("exit"), (exit_, *args)
        self.terminate_name, self.terminate = slave.fn("terminate"), (terminate, *args)


class Initial:
    """What initialisation's gets and sets need, made once per layout (not per run): per
    component in stepping order a ComponentCalls, and the groups of values got in one call each
    (Group). A source's values go to the components stepped up to it (itself included) in one
    group and to those stepped after it in another: the first group is read before the source
    is set in a pass, the second after, and nothing else changes them in a pass (a component's
    set changes its own outputs only). So each group is got once a pass, at the first input that
    reads it, instead of one get per input: the same values in fewer calls (the tuning loop's
    mission gives the controller z_ref and the plant strong in one). logged: which instances'
    fmpy call logger was on (Slave.c_function)."""

    def __init__(self, plan: Plan, order: list[str], slaves: dict[str, Slave], logged: tuple):
        self.logged = logged
        position = {name: i for i, name in enumerate(order)}
        groups: dict[tuple[str, bool], list[int]] = {}  # (source, read after its set): value references
        self.components = []
        for name in order:
            feeds = []
            for slot, (src, var) in plan.feeds[name]:
                key = (src, position[name] > position[src])
                vrs = groups.setdefault(key, [])
                feeds.append((slot, list(groups).index(key), len(vrs), tuple(plan.chains.get((name, slot), ())),
                              ".".join(plan.inputs[name][slot])))
                vrs.append(slaves[src].variables[var].valueReference)
            self.components.append(ComponentCalls(name, slaves[name], plan, feeds))
        self.groups = [Group(slaves[src], vrs) for (src, _), vrs in groups.items()]
