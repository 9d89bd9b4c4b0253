"""Fixed-step co-simulation master over fmpy (FMI 2.0 co-simulation FMUs).

`Simulation` loads and instantiates every component of a `System` once; `run()` can then be
called many times (each run resets the instances with fmi2Reset), which is what an
optimiser needs. Stepping is Gauss-Seidel in a given or derived order (default) or Jacobi.

The per-step path is built for speed (see PERFORMANCE.md: a foreign call costs ~0.7 us,
fmpy's checks and per-call lists ~11 us): it calls the FMI functions of fmpy's loaded
libraries through function pointers without argtypes, with value-reference and value
arrays allocated once. Each component's fmi2GetReal writes straight into the row of the
preallocated result array (two scratch rows when a step is not recorded), and connection
values are read from that array through a ctypes view: no Python objects are made per step
beyond the floats that cross connections.

Time convention: row i of the result holds the outputs after the step that ends at
t_i = start + i h (row 0: after initialisation), as FMI defines them.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import tempfile
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import calloc, free

from cosim.signals import Timeline
from cosim.system import Port, System, SystemDescriptionError, parse_port

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
GAUSS_SEIDEL, JACOBI = "gauss-seidel", "jacobi"


class CosimError(RuntimeError):
    """A run stopped: names the component, the FMI function, the simulation time and the
    FMU's own last log lines."""

    def __init__(self, message: str, component: str | None = None, function: str | None = None,
                 time: float | None = None, log: list[str] | None = None):
        self.component, self.function, self.time, self.log = component, function, time, list(log or [])
        text = message
        if self.log:
            text += "\n  FMU log:\n    " + "\n    ".join(self.log)
        super().__init__(text)


def derive_order(system: System) -> list[str]:
    """Gauss-Seidel order: a component whose output depends directly on an input (direct
    feedthrough, from the ModelStructure) is stepped after the component that feeds that
    input; otherwise the order of the system description is kept."""
    names = list(system.components)
    after: dict[str, set[str]] = {n: set() for n in names}
    for c in system.connections:
        md = system.components[c.target[0]].model_description
        feedthrough = False
        for unknown in md.outputs:
            deps = unknown.dependencies
            if deps is None or any(d.name == c.target[1] for d in deps):
                feedthrough = True
        if feedthrough and c.source[0] != c.target[0]:
            after[c.target[0]].add(c.source[0])
    order: list[str] = []
    while len(order) < len(names):
        ready = [n for n in names if n not in order and after[n] <= set(order)]
        if not ready:  # an algebraic loop: break it at the first remaining component
            ready = [n for n in names if n not in order]
        order.append(ready[0])
    return order


@dataclass
class _Instance:
    """One instantiated component and what the step loop needs of it."""

    name: str
    fmu: FMU2Slave
    variables: dict
    log: deque
    callbacks: fmi2CallbackFunctions
    logger: object  # keeps the ctypes callback alive

    def log_lines(self) -> list[str]:
        return [f"[{_STATUS.get(s, s)}] {cat}: {msg}" for s, cat, msg in self.log]

    def set_start_value(self, name: str, value) -> None:
        v = self.variables[name]
        vr = [v.valueReference]
        if v.type == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif v.type == "Integer":
            self.fmu.setInteger(vr, [int(value)])
        elif v.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            raise SystemDescriptionError([f"{self.name}.{name}: type {v.type} is not supported"])


def _new_logger(log: deque):
    def logger(env, instance, status, category, message):
        log.append((status, (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace")))
    return fmi2CallbackLoggerTYPE(logger)


class Simulation:
    """A system, loaded and instantiated, ready to run (many times). Use it as a context
    manager, or call close(): the instances are freed either way."""

    def __init__(self, system: System, step: float, *, method: str = GAUSS_SEIDEL,
                 order: list[str] | None = None, record: list[str] | None = None,
                 record_every: int = 1, check_finite: bool = True):
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"step = {step} must be a positive number")
        if method not in (GAUSS_SEIDEL, JACOBI):
            raise ValueError(f"method {method!r} is neither {GAUSS_SEIDEL!r} nor {JACOBI!r}")
        if record_every < 1:
            raise ValueError("record_every must be at least 1")
        system.check()
        self.system, self.step, self.method = system, float(step), method
        self.order = list(order or system.order or derive_order(system))
        if sorted(self.order) != sorted(system.components):
            raise SystemDescriptionError([f"order {self.order} does not list each component exactly once"])
        self.record_every, self.check_finite = record_every, check_finite
        wanted = list(record if record is not None else [*system.inputs, *self._all_outputs()])
        self.record_inputs = [r for r in wanted if r in system.inputs]  # system inputs by name
        self.record = [parse_port(r) for r in wanted if r not in system.inputs]
        self._check_record()
        self._instances: dict[str, _Instance] = {}
        self._tmp = tempfile.mkdtemp(prefix="cosim-")
        self._runs = 0
        try:
            for name in self.order:
                self._instances[name] = self._instantiate(name)
        except BaseException:
            self.close()
            raise
        self._plan_layout()

    # ------------------------------------------------------------ set-up

    def _all_outputs(self) -> list[str]:
        return [f"{n}.{v.name}" for n, c in self.system.components.items()
                for v in c.model_description.modelVariables if v.causality == "output" and v.type == "Real"]

    def _check_record(self) -> None:
        problems = []
        for comp, var in self.record:
            c = self.system.components.get(comp)
            if c is None:
                problems.append(f"record {comp}.{var}: no component {comp!r}")
            elif var not in c.variables:
                problems.append(f"record {comp}.{var}: {comp} has no variable {var!r}")
            elif c.variables[var].type != "Real":
                problems.append(f"record {comp}.{var}: only Real variables can be recorded")
        if problems:
            raise SystemDescriptionError(problems)

    def _instantiate(self, name: str) -> _Instance:
        comp = self.system.components[name]
        md = comp.model_description
        unzipdir = extract(str(comp.fmu), unzipdir=f"{self._tmp}/{name}")
        log: deque = deque(maxlen=40)
        callbacks = fmi2CallbackFunctions()
        logger = _new_logger(log)
        callbacks.logger = logger
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=name)
        try:
            fmu.instantiate(callbacks=callbacks)
        except Exception as exc:
            raise CosimError(f"{name}: fmi2Instantiate failed ({exc})", name, "fmi2Instantiate", None,
                             [f"[{_STATUS.get(s, s)}] {c}: {m}" for s, c, m in log]) from exc
        return _Instance(name, fmu, comp.variables, log, callbacks, logger)

    def _plan_layout(self) -> None:
        """Columns of the frame array, per component: the outputs that feed connections, then
        the other recorded ones. Inputs, per component: connections, then system inputs."""
        self._reads: dict[str, list[str]] = {n: [] for n in self.order}
        for c in self.system.connections:
            if c.source[1] not in self._reads[c.source[0]]:
                self._reads[c.source[0]].append(c.source[1])
        for comp, var in self.record:
            if var not in self._reads[comp]:
                self._reads[comp].append(var)
        self._col: dict[Port, int] = {}
        for name in self.order:
            for var in self._reads[name]:
                self._col[(name, var)] = len(self._col)
        self._inputs: dict[str, list[Port]] = {n: [] for n in self.order}  # per component: its fed inputs
        self._feeds: dict[str, list[tuple[int, Port]]] = {n: [] for n in self.order}  # (slot, source port)
        for c in self.system.connections:
            slot = len(self._inputs[c.target[0]])
            self._inputs[c.target[0]].append(c.target)
            self._feeds[c.target[0]].append((slot, c.source))
        self._external: dict[str, list[tuple[str, int]]] = {}
        for name, ports in self.system.inputs.items():
            for comp, var in ports:
                self._external.setdefault(name, []).append((comp, len(self._inputs[comp])))
                self._inputs[comp].append((comp, var))

    # ------------------------------------------------------------ running

    def _fail(self, inst: _Instance, function: str, t: float, status: int | None = None,
              detail: str = "") -> CosimError:
        what = f"returned {_STATUS.get(status, status)}" if status is not None else "failed"
        return CosimError(f"{inst.name}: {function} {what} at t = {t:.17g}{detail}", inst.name, function, t,
                          inst.log_lines())

    def run(self, stop_time: float, start_time: float = 0.0, inputs: dict[str, Timeline | float] | None = None,
            start_values: dict[str, float | int | bool] | None = None,
            progress: Callable[[float], None] | None = None) -> np.ndarray:
        """Run from start_time to stop_time; returns a structured array with a 'time' column,
        one column per recorded system input (by its name) and one column 'component.variable'
        per recorded variable. inputs: a Timeline or a constant per system input (a missing one
        is an error). start_values: 'comp.var' -> value, applied over the system's start values
        for this run only."""
        n_steps = int(round((stop_time - start_time) / self.step))
        if n_steps < 1 or abs(n_steps * self.step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
            raise ValueError(f"[{start_time}, {stop_time}] is not a whole number of steps of {self.step}")
        inputs = {k: v if isinstance(v, Timeline) else Timeline.constant(v) for k, v in (inputs or {}).items()}
        missing = sorted(set(self.system.inputs) - set(inputs))
        unknown = sorted(set(inputs) - set(self.system.inputs))
        if missing or unknown:
            raise SystemDescriptionError([f"system input {m} has no signal" for m in missing] +
                                         [f"{u} is not a system input" for u in unknown])
        overrides = self._overrides(start_values or {})
        h = self.step
        times = start_time + h * np.arange(n_steps + 1)
        every = self.record_every
        n_rows = n_steps // every + 1
        ncols = max(1, len(self._col))
        frame = np.zeros((n_rows + 2, ncols))  # the last two rows are scratch
        scratch = (n_rows, n_rows + 1)

        bufs = {n: (ctypes.c_double * max(1, len(self._inputs[n])))() for n in self.order}
        events = self._input_events(inputs, times, bufs)
        self._initialise(start_time, stop_time, overrides, events, bufs, frame)
        self._runs += 1

        frame_ct = (ctypes.c_double * frame.size).from_buffer(frame)
        base = frame.ctypes.data
        t_c, h_c = ctypes.c_double(start_time), ctypes.c_double(h)
        plan = []
        position = {n: k for k, n in enumerate(self.order)}
        for k, name in enumerate(self.order):
            inst = self._instances[name]
            dll = inst.fmu.dll
            n_in = len(self._inputs[name])
            in_vr = (ctypes.c_uint * max(1, n_in))(*[inst.variables[v].valueReference for _, v in self._inputs[name]])
            reads = self._reads[name]
            out_vr = (ctypes.c_uint * max(1, len(reads)))(*[inst.variables[v].valueReference for v in reads])
            feeds = tuple((slot, self._col[src], self.method == GAUSS_SEIDEL and position[src[0]] < k)
                          for slot, src in self._feeds[name])
            plan.append((inst, ctypes.c_void_p(inst.fmu.component), dll["fmi2SetReal"] if n_in else None, in_vr,
                         ctypes.c_size_t(n_in), bufs[name], dll["fmi2DoStep"], dll["fmi2GetReal"] if reads else None,
                         out_vr, ctypes.c_size_t(len(reads)), ctypes.c_void_p(),
                         8 * (self._col[(name, reads[0])] if reads else 0), feeds))
        check = self.check_finite
        prev_row = 0
        chunk = max(1, n_steps // 100) if progress else n_steps
        event_steps = iter(sorted(events))
        next_event = next(event_steps, -1)
        time_list = times.tolist()  # Python floats: no numpy scalar per step
        row_bytes = 8 * ncols
        i = 0
        try:
            while i < n_steps:
                end = min(n_steps, i + chunk)
                while i < end:
                    if i == next_event:
                        for buf, slot, value in events[i]:
                            buf[slot] = value
                        next_event = next(event_steps, -1)
                    t = time_list[i]
                    t_c.value = t
                    i += 1
                    row = i // every if i % every == 0 else (scratch[0] if prev_row != scratch[0] else scratch[1])
                    new_off, prev_off = row * ncols, prev_row * ncols
                    row_addr = base + row * row_bytes
                    for (inst, c, fset, in_vr, n_in, buf, fstep, fget, out_vr, n_out, out_ptr, col0, feeds) in plan:
                        for slot, col, fresh in feeds:
                            v = frame_ct[(new_off if fresh else prev_off) + col]
                            if check and v - v != 0.0:  # NaN and inf, not 0: the cheapest test
                                raise CosimError(
                                    f"{inst.name}: non-finite value {v} arrives at "
                                    f"{'.'.join(self._inputs[inst.name][slot])} at t = {t:.17g}",
                                    inst.name, "connection", t, inst.log_lines())
                            buf[slot] = v
                        if fset and (st := fset(c, in_vr, n_in, buf)) > 1:
                            raise self._fail(inst, "fmi2SetReal", t, st)
                        if (st := fstep(c, t_c, h_c, 1)) > 1:
                            raise self._fail(inst, "fmi2DoStep", t, st)
                        if fget:
                            out_ptr.value = row_addr + col0
                            if (st := fget(c, out_vr, n_out, out_ptr)) > 1:
                                raise self._fail(inst, "fmi2GetReal", t + h, st)
                    prev_row = row
                if progress:
                    progress(i / n_steps)
        finally:
            del frame_ct  # release the export of frame's buffer
        for inst in self._instances.values():  # the run is over (the next one resets)
            self._call(inst, "fmi2Terminate", time_list[-1], inst.fmu.terminate)
        return self._result(frame[:n_rows], times[::every][:n_rows], inputs)

    def _overrides(self, start_values: dict) -> dict[str, dict]:
        merged = {n: dict(c.start_values) for n, c in self.system.components.items()}
        problems = []
        for key, value in start_values.items():
            comp, var = parse_port(key)
            if comp not in merged:
                problems.append(f"start value {key}: no component {comp!r}")
            elif var not in self._instances[comp].variables:
                problems.append(f"start value {key}: {comp} has no variable {var!r}")
            else:
                merged[comp][var] = value
        if problems:
            raise SystemDescriptionError(problems)
        return merged

    def _input_events(self, inputs: dict[str, Timeline], times: np.ndarray, bufs) -> dict[int, list]:
        """{step index: [(buffer, slot, value)]}: where a system input changes, write it."""
        events: dict[int, list] = {}
        for name, timeline in inputs.items():
            values = timeline.sample(times)
            changes = np.flatnonzero(np.diff(values)) + 1
            for i in (0, *changes.tolist()):
                for comp, slot in self._external.get(name, []):
                    events.setdefault(int(i), []).append((bufs[comp], slot, float(values[i])))
        return events

    def _call(self, inst: _Instance, function: str, t: float, call: Callable, *args):
        """A call through fmpy's checked wrappers, its failure reported as a CosimError."""
        try:
            return call(*args)
        except FMICallException as exc:
            raise self._fail(inst, function, t, exc.status) from exc

    def _initialise(self, start_time, stop_time, start_values, events, bufs, frame) -> None:
        """Reset (after the first run), start values, initialisation mode with the inputs at
        the start time and connections propagated in stepping order, then the first row."""
        for buf, slot, value in events.get(0, []):
            buf[slot] = value
        t = start_time
        for name in self.order:
            inst = self._instances[name]
            if self._runs:
                self._call(inst, "fmi2Reset", t, inst.fmu.reset)
            self._call(inst, "fmi2SetupExperiment", t, inst.fmu.setupExperiment, None, start_time, stop_time)
            for var, value in start_values[name].items():
                self._call(inst, f"setting start values ({var} = {value})", t, inst.set_start_value, var, value)
            self._call(inst, "fmi2EnterInitializationMode", t, inst.fmu.enterInitializationMode)
        # connections at the start time: each pass propagates one more link of a chain
        for _ in range(len(self.order)):
            for name in self.order:
                inst = self._instances[name]
                for slot, (src, var) in self._feeds[name]:
                    src_inst = self._instances[src]
                    value = self._call(src_inst, "fmi2GetReal", t, src_inst.fmu.getReal,
                                       [src_inst.variables[var].valueReference])[0]
                    if self.check_finite and not math.isfinite(value):
                        raise CosimError(f"{name}: non-finite value {value} arrives at "
                                         f"{'.'.join(self._inputs[name][slot])} at t = {t:.17g}",
                                         name, "connection", t, src_inst.log_lines())
                    bufs[name][slot] = value
                if self._inputs[name]:
                    vrs = [inst.variables[v].valueReference for _, v in self._inputs[name]]
                    self._call(inst, "fmi2SetReal", t, inst.fmu.setReal, vrs, list(bufs[name])[:len(vrs)])
        for name in self.order:
            inst = self._instances[name]
            self._call(inst, "fmi2ExitInitializationMode", t, inst.fmu.exitInitializationMode)
            reads = self._reads[name]
            if reads:
                values = self._call(inst, "fmi2GetReal", t, inst.fmu.getReal,
                                    [inst.variables[v].valueReference for v in reads])
                for var, value in zip(reads, values):
                    frame[0, self._col[(name, var)]] = value

    def _result(self, rows: np.ndarray, times: np.ndarray, inputs: dict[str, Timeline]) -> np.ndarray:
        names = [f"{c}.{v}" for c, v in self.record]
        result = np.zeros(len(rows), dtype=[("time", "f8")] + [(n, "f8") for n in self.record_inputs + names])
        result["time"] = times
        for name in self.record_inputs:
            result[name] = inputs[name].sample(times)
        for port, name in zip(self.record, names):
            result[name] = rows[:, self._col[port]]
        return result

    # ------------------------------------------------------------ clean-up

    def close(self) -> None:
        for inst in self._instances.values():
            try:
                inst.fmu.freeInstance()
            except Exception:
                pass
            try:
                inst.fmu.freeLibrary()
            except Exception:
                pass
        self._instances = {}
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def simulate(system: System, stop_time: float, step: float, **kwargs) -> np.ndarray:
    """One run of a system: Simulation(system, step, ...).run(stop_time, ...), freed after."""
    run_keys = ("start_time", "inputs", "start_values", "progress")
    run_kwargs = {k: kwargs.pop(k) for k in run_keys if k in kwargs}
    with Simulation(system, step, **kwargs) as sim:
        return sim.run(stop_time, **run_kwargs)
