"""Where every value of a run lives, decided once per Simulation.

The frame is one float64 array with a row per recorded communication point (and two scratch
rows for the steps that are not recorded); its columns are, per component in stepping order,
the outputs that feed connections, then the other recorded ones. Each component's get writes
its outputs straight into the current row; a connection's target reads them from the current
row (fresh: computed earlier in this step, Gauss-Seidel) or the previous one (Jacobi). Inputs,
per component: its connections first, then the system inputs that feed it.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from cosim.algorithm import Algorithm
from cosim.signals import Timeline
from cosim.system import Port, System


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
    feeds: tuple


class Plan:
    def __init__(self, system: System, order: list[str], record: list[Port]):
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

    @property
    def ncols(self) -> int:
        return max(1, len(self.column))

    def buffers(self) -> dict:
        """Per component, the ctypes array its inputs are set from."""
        return {n: (ctypes.c_double * max(1, len(self.inputs[n])))() for n in self.order}

    def step_specs(self, slaves: dict, bufs: dict, algorithm: Algorithm) -> list[StepSpec]:
        """What each component's step needs, in stepping order (both loops use it)."""
        specs = []
        for name in self.order:
            slave, reads = slaves[name], self.reads[name]
            n_in = len(self.inputs[name])
            specs.append(StepSpec(
                slave, n_in, (ctypes.c_uint * max(1, n_in))(*[slave.variables[v].valueReference
                                                              for _, v in self.inputs[name]]),
                bufs[name], len(reads),
                (ctypes.c_uint * max(1, len(reads)))(*[slave.variables[v].valueReference for v in reads]),
                self.column[(name, reads[0])] if reads else 0,
                tuple((slot, self.column[src], algorithm.fresh(src[0], name)) for slot, src in self.feeds[name])))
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
