"""Where every value of a run lives, decided once per Simulation.

The frame is one float64 array with a row per recorded communication point (and two scratch
rows for the steps that are not recorded); its columns are, per component in stepping order,
the outputs that feed connections, then the other recorded ones. Each component's get writes
its outputs straight into the current row; a connection's target reads them from the current
row (fresh: computed earlier in this step, Gauss-Seidel) or the previous one (Jacobi). Inputs,
per component: its connections first, then the system inputs that feed it.

Faults (cosim.manipulators) take the columns after these: each writes what it delivers into
its own column, right after the get of the component whose output it follows, and the
connections it changes read that column instead. Faults on one variable apply in turn (a
chain), those on an output before those on an input that output feeds.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from cosim import kernel as native
from cosim.algorithm import Algorithm
from cosim.manipulators import Armed, Fault
from cosim.system import Port, System, SystemDescriptionError, parse_port
from cosim.timeline import Timeline


@dataclass(frozen=True)
class StepSpec:
    """One component's share of a step: its inputs (value references, buffer), the outputs read
    into the frame from column col0, and its connections (input slot, source column, fresh)."""

    slave: object  # cosim.slave.Slave
    n_in: int
    in_vr: object  # ctypes array of value references
    buf: object  # ctypes array of input values
    n_out: int
    out_vr: object
    col0: int
    feeds: tuple  # (slot, column, fresh, check): check 0 where a fault delivers the value
    faults: list  # cosim.manipulators.Armed, applied in turn after the get
    fault_array: object  # the cosim.kernel.Fault array they are written in (None without faults)


@dataclass(frozen=True)
class FaultSpec:
    """A fault placed in the frame: the component after whose get it applies, the column of its
    clean value, its own column, and whether that clean value is an FMU's (first of its chain)."""

    fault: Fault
    owner: str
    source_col: int
    col: int
    check: bool


class Plan:
    def __init__(self, system: System, order: list[str], record: list[Port], faults: tuple[Fault, ...] = ()):
        self.order = order
        self.reads: dict[str, list[str]] = {n: [] for n in order}  # per component: the outputs it gets
        for c in system.connections:
            if c.source[1] not in self.reads[c.source[0]]:
                self.reads[c.source[0]].append(c.source[1])
        for comp, var in record:
            if var not in self.reads[comp]:
                self.reads[comp].append(var)
        self.column: dict[Port, int] = {}
        for name in order:
            for var in self.reads[name]:
                self.column[(name, var)] = len(self.column)
        self.inputs: dict[str, list[Port]] = {n: [] for n in order}  # per component: the inputs it is given
        self.feeds: dict[str, list[tuple[int, Port]]] = {n: [] for n in order}  # (slot, source port)
        for c in system.connections:
            slot = len(self.inputs[c.target[0]])
            self.inputs[c.target[0]].append(c.target)
            self.feeds[c.target[0]].append((slot, c.source))
        self.external: dict[str, list[tuple[str, int]]] = {}  # system input -> (component, slot)
        for name, ports in system.inputs.items():
            for comp, var in ports:
                self.external.setdefault(name, []).append((comp, len(self.inputs[comp])))
                self.inputs[comp].append((comp, var))
        self._place_faults(system, faults)

    def _place_faults(self, system: System, faults: tuple[Fault, ...]) -> None:
        self.faults: list[FaultSpec] = []
        self.delivered: dict[Port, int] = {}  # a faulted variable -> the column of what it delivers
        self.chains: dict[tuple[str, int], list[int]] = {}  # (component, input slot) -> its faults, in turn
        ncols = len(self.column)
        problems = []
        outputs = {src for feeds in self.feeds.values() for _, src in feeds}
        connected = {self.inputs[comp][slot]: (comp, slot, src) for comp, feeds in self.feeds.items()
                     for slot, src in feeds}
        external = {port for ports in system.inputs.values() for port in ports}
        placed = sorted(faults, key=lambda f: parse_port(f.variable) not in outputs)  # outputs first, stable
        for fault in placed:
            port = parse_port(fault.variable)
            if port in outputs:  # what every connection from it carries
                owner, clean = port[0], self.column[port]
                targets = [(c, slot) for c, feeds in self.feeds.items() for slot, src in feeds if src == port]
                source = self.delivered.get(port, clean)
            elif port in connected:  # what this input receives, after any fault on its source
                comp, slot, src = connected[port]
                owner, clean, targets = src[0], self.column[src], [(comp, slot)]
                source = self.delivered.get(port, self.delivered.get(src, clean))
            else:
                why = (f"no component {port[0]!r}" if port[0] not in system.components else
                       "it is fed by a system input (give that input the faulty signal instead)" if port in external
                       else "no connection carries it (a fault changes what crosses a connection: an output "
                            "that feeds one, or an input fed by one)")
                problems.append(f"fault on {fault.variable}: {why}")
                continue
            col = ncols + len(self.faults)
            self.faults.append(FaultSpec(fault, owner, source, col, check=source == clean))
            self.delivered[port] = col
            for target in targets:
                self.chains.setdefault(target, []).append(len(self.faults) - 1)
        if problems:
            raise SystemDescriptionError(problems, "a fault cannot be placed")

    @property
    def ncols(self) -> int:
        return max(1, len(self.column) + len(self.faults))

    def feed_column(self, comp: str, slot: int, source: Port) -> int:
        """The column a connection's target reads: its source's, or the last fault's on the way."""
        chain = self.chains.get((comp, slot))
        return self.faults[chain[-1]].col if chain else self.column[source]

    def arm(self, times: np.ndarray) -> tuple[list[Armed], dict[str, object]]:
        """The faults made ready for a run on `times`, in plan order, and per component the
        cosim.kernel.Fault array of those applied after its get."""
        arrays = {}
        for name in self.order:
            mine = [f for f in self.faults if f.owner == name]
            if mine:
                arrays[name] = (native.Fault * len(mine))()
        armed, used = [], dict.fromkeys(arrays, 0)
        for spec in self.faults:
            struct = arrays[spec.owner][used[spec.owner]]
            used[spec.owner] += 1
            armed.append(Armed(spec.fault, spec.source_col, spec.col, spec.check, times, struct))
        return armed, arrays

    def buffers(self) -> dict:
        """Per component, the ctypes array its inputs are set from."""
        return {n: (ctypes.c_double * max(1, len(self.inputs[n])))() for n in self.order}

    def step_specs(self, slaves: dict, bufs: dict, algorithm: Algorithm, armed: list[Armed] = (),
                   arrays: dict | None = None) -> list[StepSpec]:
        """What each component's step needs, in stepping order (both loops use it); armed and
        arrays: the faults of this run (Plan.arm)."""
        specs = []
        arrays = arrays or {}
        for name in self.order:
            slave, reads = slaves[name], self.reads[name]
            n_in = len(self.inputs[name])
            specs.append(StepSpec(
                slave, n_in, (ctypes.c_uint * max(1, n_in))(*[slave.variables[v].valueReference
                                                              for _, v in self.inputs[name]]),
                bufs[name], len(reads),
                (ctypes.c_uint * max(1, len(reads)))(*[slave.variables[v].valueReference for v in reads]),
                self.column[(name, reads[0])] if reads else 0,
                tuple((slot, self.feed_column(name, slot, src), algorithm.fresh(src[0], name),
                       (name, slot) not in self.chains) for slot, src in self.feeds[name]),
                [a for a, spec in zip(armed, self.faults, strict=True) if spec.owner == name], arrays.get(name)))
        return specs

    def input_events(self, inputs: dict[str, Timeline], times: np.ndarray, bufs: dict) -> dict[int, list]:
        """{step index: [(buffer, slot, value)]}: where a system input changes, write it."""
        events: dict[int, list] = {}
        for name, timeline in inputs.items():
            values = timeline.sample(times)
            changes = np.flatnonzero(np.diff(values)) + 1
            for i in (0, *changes.tolist()):
                for comp, slot in self.external.get(name, []):
                    events.setdefault(int(i), []).append((bufs[comp], slot, float(values[i])))
        return events
