"""Fixed-step co-simulation master over fmpy (FMI 2.0 and FMI 3.0 co-simulation FMUs, mixed).

`Simulation` loads and instantiates every component of a `System` once; `run()` can then be
called many times (each run resets the instances with fmi2Reset / fmi3Reset), which is what
an optimiser needs. Stepping is Gauss-Seidel in a given or derived order (default) or Jacobi.
A component's FMI version comes from its model description; the step loop calls
fmi2SetReal/fmi2DoStep/fmi2GetReal or fmi3SetFloat64/fmi3DoStep/fmi3GetFloat64.

Python plans (what is connected, recorded, where inputs change, every check and error) and a
loop steps. Two loops do the same thing call for call (docs/performance.md):
- kernel="native" (default): cosim/_kernel.c, compiled when the package is installed, steps
  between input events through the function pointers of the libraries fmpy loaded, ~1 us per
  step of the depth loop, within 1.4 x of a bare C loop over the same FMUs;
- kernel="python": the readable reference, the same calls through ctypes (~6 us per step).
Each component's get writes straight into the row of the preallocated result array (two
scratch rows when a step is not recorded), and connection values are read from that array.
Both give the same bits and raise the same CosimError (tests/test_kernel.py).

Time convention: row i of the result holds the outputs after the step that ends at
t_i = start + i h (row 0: after initialisation), as FMI defines them.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import tempfile
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave
from fmpy import calloc, free

from cosim import kernel as native
from cosim.archives import ArchiveError, unpack_all
from cosim.numbers import format_number
from cosim.resources import require_memory
from cosim.signals import Timeline
from cosim.system import Component, Port, System, SystemDescriptionError, checked_value, kind, parse_port

_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
GAUSS_SEIDEL, JACOBI = "gauss-seidel", "jacobi"
NATIVE, PYTHON = "native", "python"  # the compiled kernel, or the readable reference loop
# A run is stepped in stretches between input events, each planned to take about STRETCH_SECONDS
# (from the speed of the ones before): Ctrl-C is seen and progress reported at least that often,
# however slow a step is; the results do not depend on where stretches end.
STRETCH_SECONDS = 0.05
_MAX_STRETCH = 1_000_000
_TERMINATE = " (terminateSimulation = true: the FMU asks to end the simulation before the stop time)"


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


def step_count(start_time: float, stop_time: float, step: float) -> int:
    """The number of communication steps of `step` from start_time to stop_time; ValueError if
    that is not a whole number (within 1e-9 relative) or not at least one."""
    n = (stop_time - start_time) / step
    n_steps = int(round(n)) if math.isfinite(n) else 0
    if n_steps < 1 or abs(n_steps * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise ValueError(f"the run from {format_number(start_time)} s to {format_number(stop_time)} s is not a whole "
                         f"number of steps of {format_number(step)} s ({n:.10g} steps)")
    return n_steps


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


# The FMI functions a run calls, per FMI version, by role (errors name them as the FMU does).
_FUNCTIONS = {
    2: {"instantiate": "fmi2Instantiate", "reset": "fmi2Reset", "enter": "fmi2EnterInitializationMode",
        "exit": "fmi2ExitInitializationMode", "get": "fmi2GetReal", "set": "fmi2SetReal", "step": "fmi2DoStep",
        "terminate": "fmi2Terminate"},
    3: {"instantiate": "fmi3InstantiateCoSimulation", "reset": "fmi3Reset", "enter": "fmi3EnterInitializationMode",
        "exit": "fmi3ExitInitializationMode", "get": "fmi3GetFloat64", "set": "fmi3SetFloat64",
        "step": "fmi3DoStep", "terminate": "fmi3Terminate"},
}


@dataclass
class _Instance:
    """One instantiated component and what the step loop needs of it."""

    name: str
    fmu: FMU2Slave | FMU3Slave
    component: Component
    log: deque
    keep: tuple = ()  # the ctypes callbacks the FMU holds, kept alive with it

    @property
    def version(self) -> int:
        return self.component.fmi_version

    @property
    def variables(self) -> dict:
        return self.component.variables

    def fn(self, role: str) -> str:
        return _FUNCTIONS[self.version][role]

    def log_lines(self) -> list[str]:
        return [f"[{_STATUS.get(s, s)}] {cat}: {msg}" for s, cat, msg in self.log]

    def last_error(self) -> str:
        """The FMU's own first Error or Fatal message of this run (why it refused; what follows
        it is the wrapper's echo), or ''."""
        return next((msg for status, _, msg in self.log if status >= 3), "")

    def get_reals(self, vrs: list[int]) -> list[float]:
        return self.fmu.getReal(vrs) if self.version == 2 else self.fmu.getFloat64(vrs)

    def set_reals(self, vrs: list[int], values: list[float]) -> None:
        if self.version == 2:
            self.fmu.setReal(vrs, values)
        else:
            self.fmu.setFloat64(vrs, values)

    def enter_initialization(self, start_time: float, stop_time: float) -> None:
        """FMI 2.0: fmi2SetupExperiment has been called; FMI 3.0 gives the times here."""
        if self.version == 2:
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)

    def start_value_calls(self, values: dict) -> list[tuple[str, Callable, tuple]]:
        """(label, function, arguments) that set these start values: one call per scalar, one per
        FMI 3.0 array (its declared start values with the named elements A[i,j] replaced)."""
        calls, arrays = [], {}
        for name, value in values.items():
            v, position = self.component.element(name)
            if position is None and not v.dimensions:
                calls.append((f"setting start values ({name} = {value})", self._set, (v, [value])))
                continue
            if position is None:
                raise SystemDescriptionError([f"{self.name}.{name} is an array: give its elements, {name}[1, ...]"])
            _, elements = arrays.setdefault(v.name, (v, str(v.start).split()))
            elements[position] = value
        for name, (v, elements) in arrays.items():
            calls.append((f"setting start values ({name}[...])", self._set, (v, elements)))
        return calls

    def _set(self, v, values: list) -> None:
        vr, k = [v.valueReference], kind(v)
        if k == "Real":
            self.set_reals(vr, [float(x) for x in values])
        elif k == "Integer":
            (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(vr, [int(x) for x in values])
        elif k == "Boolean":
            # an array's declared starts are text ("true"); a value given by the caller is its truth
            self.fmu.setBoolean(vr, [x.lower() in ("true", "1") if isinstance(x, str) else bool(x) for x in values])
        else:
            raise SystemDescriptionError([f"{self.name}.{v.name}: type {v.type} is not supported"])


@dataclass(frozen=True)
class _StepSpec:
    """One component's share of the step loop: its inputs (value references, buffer), the
    outputs read into the frame from column col0, and its connections (slot, column, fresh)."""

    inst: _Instance
    n_in: int
    in_vr: object  # ctypes array of value references
    buf: object  # ctypes array of input values
    n_out: int
    out_vr: object
    col0: int
    feeds: tuple


def _recorder(log: deque):
    """(status, category, message) -> log, the FMU's bytes decoded; both versions' loggers call it."""
    def record(status, category, message):
        log.append((status, (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace")))
    return record


class Simulation:
    """A system, loaded and instantiated, ready to run (many times). Use it as a context
    manager, or call close(): the instances are freed either way."""

    def __init__(self, system: System, step: float, *, method: str = GAUSS_SEIDEL,
                 order: list[str] | None = None, record: list[str] | None = None,
                 record_every: int = 1, check_finite: bool = True, kernel: str = NATIVE):
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"step = {step} must be a positive number")
        if method not in (GAUSS_SEIDEL, JACOBI):
            raise ValueError(f"method {method!r} is neither {GAUSS_SEIDEL!r} nor {JACOBI!r}")
        if record_every < 1:
            raise ValueError("record_every must be at least 1")
        if kernel not in (NATIVE, PYTHON):
            raise ValueError(f"kernel {kernel!r} is neither {NATIVE!r} nor {PYTHON!r}")
        if kernel == NATIVE:
            native.load()  # a missing build is reported here, before anything is loaded
        system.check()
        self.system, self.step, self.method = system, float(step), method
        self.order = list(order or system.order or derive_order(system))
        if sorted(self.order) != sorted(system.components):
            raise SystemDescriptionError([f"order {self.order} does not list each component exactly once"])
        self.record_every, self.check_finite, self.kernel = record_every, check_finite, kernel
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
                for v in c.model_description.modelVariables
                if v.causality == "output" and kind(v) == "Real" and not v.dimensions]

    def _check_record(self) -> None:
        problems = []
        for comp, var in self.record:
            c = self.system.components.get(comp)
            if c is None:
                problems.append(f"record {comp}.{var}: no component {comp!r}")
            elif var not in c.variables:
                problems.append(f"record {comp}.{var}: {comp} has no variable {var!r}")
            elif kind(c.variables[var]) != "Real" or c.variables[var].dimensions:
                problems.append(f"record {comp}.{var}: only scalar Real variables can be recorded")
        if problems:
            raise SystemDescriptionError(problems)

    def _instantiate(self, name: str) -> _Instance:
        comp = self.system.components[name]
        md = comp.model_description
        try:  # an FMU is an archive from elsewhere: unpacked within cosim.archives' limits
            unzipdir = str(unpack_all(Path(comp.fmu), Path(self._tmp) / name, "FMU"))
        except ArchiveError as exc:
            raise SystemDescriptionError([f"component {name}: {exc}"], "an FMU cannot be used") from None
        log: deque = deque(maxlen=40)
        kwargs = dict(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        try:
            if comp.fmi_version == 2:
                callbacks = fmi2CallbackFunctions()
                record = _recorder(log)
                callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, instance, st, cat, msg: record(st, cat, msg))
                callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                fmu, keep = FMU2Slave(**kwargs), (callbacks,)
                fmu.instantiate(callbacks=callbacks)
            elif comp.fmi_version == 3:
                fmu, keep, record = FMU3Slave(**kwargs), (), _recorder(log)
                fmu.instantiate(logMessage=lambda env, st, cat, msg: record(st, cat, msg))  # fmpy keeps it
            else:
                raise SystemDescriptionError([f"component {name}: FMI {md.fmiVersion} is not supported (2.0, 3.0)"])
        except SystemDescriptionError:
            raise
        except Exception as exc:
            function = _FUNCTIONS.get(comp.fmi_version, {}).get("instantiate", "instantiate")
            raise CosimError(f"{name}: {function} failed ({exc})", name, function, None,
                             [f"[{_STATUS.get(s, s)}] {c}: {m}" for s, c, m in log]) from exc
        return _Instance(name, fmu, comp, log, keep)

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
        cause = inst.last_error()
        return CosimError(f"{inst.name}: {function} {what} at t = {t:.17g}{detail}" + (f": {cause}" if cause else ""),
                          inst.name, function, t, inst.log_lines())

    def run(self, stop_time: float, start_time: float = 0.0, inputs: dict[str, Timeline | float] | None = None,
            start_values: dict[str, float | int | bool] | None = None,
            progress: Callable[[float], None] | None = None) -> np.ndarray:
        """Run from start_time to stop_time; returns a structured array with a 'time' column,
        one column per recorded system input (by its name) and one column 'component.variable'
        per recorded variable. inputs: a Timeline or a constant per system input (a missing one
        is an error). start_values: 'comp.var' -> value, applied over the system's start values
        for this run only."""
        n_steps = step_count(start_time, stop_time, self.step)
        inputs = {k: v if isinstance(v, Timeline) else Timeline.constant(v) for k, v in (inputs or {}).items()}
        missing = sorted(set(self.system.inputs) - set(inputs))
        unknown = sorted(set(inputs) - set(self.system.inputs))
        if missing or unknown:
            raise SystemDescriptionError([f"system input {m} has no signal" for m in missing] +
                                         [f"{u} is not a system input" for u in unknown])
        overrides = self._overrides(start_values or {})
        require_memory(self.memory_needed(n_steps), f"a run of {n_steps} steps of {self.step:g} s recording "
                       f"{len(self.record) + len(self.record_inputs)} variables")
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

        specs = self._step_specs(bufs)
        if self.kernel == NATIVE:
            self._run_native(specs, frame, times, events, n_steps, every, scratch, progress)
        else:
            self._run_python(specs, frame, times, events, n_steps, every, scratch, progress)
        for inst in self._instances.values():  # the run is over (the next one resets)
            self._call(inst, inst.fn("terminate"), float(times[-1]), inst.fmu.terminate)
        return self._result(frame[:n_rows], times[::every][:n_rows], inputs)

    def memory_needed(self, n_steps: int) -> int:
        """Bytes a run of n_steps allocates: its frame, its time grid and the result it returns."""
        n_rows = n_steps // self.record_every + 1
        return 8 * ((n_rows + 2) * max(1, len(self._col)) + (n_steps + 1)
                    + n_rows * (1 + len(self.record) + len(self.record_inputs)))

    def _stretches(self, n_steps: int, events: dict, progress):
        """(i, end): the run's steps in stretches that start at every input event and last about
        STRETCH_SECONDS each; the input events of step i are written before its stretch runs,
        progress(end / n_steps) is called after it."""
        event_steps = iter(sorted(e for e in events if e > 0))
        next_event = next(event_steps, n_steps)
        i, length = 0, 1  # the first step alone: its time sizes the next stretch (a step may take seconds)
        while i < n_steps:
            while next_event <= i:
                next_event = next(event_steps, n_steps)
            end = min(n_steps, i + length, next_event)
            for buf, slot, value in events.get(i, ()):
                buf[slot] = value
            started = time.perf_counter()
            yield i, end
            per_step = (time.perf_counter() - started) / (end - i)
            length = max(1, min(_MAX_STRETCH, int(STRETCH_SECONDS / per_step) if per_step > 0 else 2 * length))
            if progress:
                progress(end / n_steps)
            i = end

    def _step_specs(self, bufs) -> list[_StepSpec]:
        """What each component's step needs, in stepping order (both loops use it)."""
        specs = []
        position = {n: k for k, n in enumerate(self.order)}
        for k, name in enumerate(self.order):
            inst = self._instances[name]
            n_in = len(self._inputs[name])
            reads = self._reads[name]
            specs.append(_StepSpec(
                inst, n_in, (ctypes.c_uint * max(1, n_in))(*[inst.variables[v].valueReference
                                                             for _, v in self._inputs[name]]),
                bufs[name], len(reads),
                (ctypes.c_uint * max(1, len(reads)))(*[inst.variables[v].valueReference for v in reads]),
                self._col[(name, reads[0])] if reads else 0,
                tuple((slot, self._col[src], self.method == GAUSS_SEIDEL and position[src[0]] < k)
                      for slot, src in self._feeds[name])))
        return specs

    def _run_python(self, specs, frame, times, events, n_steps, every, scratch, progress) -> None:
        """The reference loop: the FMI functions through ctypes, one call at a time."""
        frame_ct = (ctypes.c_double * frame.size).from_buffer(frame)
        base = frame.ctypes.data
        ncols = frame.shape[1]
        h = self.step
        t_c, h_c = ctypes.c_double(times[0]), ctypes.c_double(h)
        plan = []
        for sp in specs:
            inst = sp.inst
            dll = inst.fmu.dll
            c = ctypes.c_void_p(inst.fmu.component)
            n_out = ctypes.c_size_t(sp.n_out)
            out_ptr = ctypes.c_void_p()
            # The arguments of each call, built once: only t_c and out_ptr change, in place.
            set_args = (c, sp.in_vr, ctypes.c_size_t(sp.n_in), sp.buf)
            get_args = (c, sp.out_vr, n_out, out_ptr)
            if inst.version == 2:
                step_args, terminate = (c, t_c, h_c, 1), None
            else:  # FMI 3.0: nValues after the values; fmi3DoStep's four out-arguments
                set_args, get_args = set_args + (ctypes.c_size_t(sp.n_in),), get_args + (n_out,)
                terminate = ctypes.c_bool()
                outs = (ctypes.c_bool(), terminate, ctypes.c_bool(), ctypes.c_double())
                step_args = (c, t_c, h_c, ctypes.c_bool(True), *map(ctypes.byref, outs))
            plan.append((inst, dll[inst.fn("set")] if sp.n_in else None, set_args, sp.buf, dll[inst.fn("step")],
                         step_args, terminate, dll[inst.fn("get")] if sp.n_out else None, get_args, out_ptr,
                         8 * sp.col0, sp.feeds))
        check = self.check_finite
        prev_row = 0
        time_list = times.tolist()  # Python floats: no numpy scalar per step
        row_bytes = 8 * ncols
        try:
            for i, end in self._stretches(n_steps, events, progress):
                while i < end:
                    t = time_list[i]
                    t_c.value = t
                    i += 1
                    row = i // every if i % every == 0 else (scratch[0] if prev_row != scratch[0] else scratch[1])
                    new_off, prev_off = row * ncols, prev_row * ncols
                    row_addr = base + row * row_bytes
                    for (inst, fset, set_args, buf, fstep, step_args, terminate, fget, get_args, out_ptr, col0,
                         feeds) in plan:
                        for slot, col, fresh in feeds:
                            v = frame_ct[(new_off if fresh else prev_off) + col]
                            if check and v - v != 0.0:  # NaN and inf, not 0: the cheapest test
                                raise self._nonfinite(inst, slot, v, t)
                            buf[slot] = v
                        if fset and (st := fset(*set_args)) > 1:
                            raise self._fail(inst, inst.fn("set"), t, st)
                        if (st := fstep(*step_args)) > 1:
                            raise self._fail(inst, inst.fn("step"), t, st)
                        if terminate is not None and terminate.value:
                            raise self._fail(inst, inst.fn("step"), t, detail=_TERMINATE)
                        if fget:
                            out_ptr.value = row_addr + col0
                            if (st := fget(*get_args)) > 1:
                                raise self._fail(inst, inst.fn("get"), t + h, st)
                    prev_row = row
        finally:
            del frame_ct  # release the export of frame's buffer

    def _run_native(self, specs, frame, times, events, n_steps, every, scratch, progress) -> None:
        """The same loop in the compiled kernel (cosim/_kernel.c), called once per stretch; its
        failures raised as the Python loop raises them."""
        run = native.load()
        keep = []  # the arrays the structs point into, alive for the run

        def array(ctype, values):
            a = (ctype * max(1, len(values)))(*values)
            keep.append(a)
            return a

        comps = (native.Component * len(specs))()
        for c, sp in zip(comps, specs):
            inst, dll = sp.inst, sp.inst.fmu.dll
            c.version, c.instance = inst.version, inst.fmu.component
            v = inst.version
            for role in ("set", "step", "get"):
                setattr(c, f"{role}{v}", ctypes.cast(dll[inst.fn(role)], ctypes.c_void_p).value)
            c.n_in, c.in_vr, c.in_buf = sp.n_in, ctypes.cast(sp.in_vr, native.P_U32), sp.buf
            c.n_feeds = len(sp.feeds)
            c.feed_slot = array(ctypes.c_int64, [f[0] for f in sp.feeds])
            c.feed_col = array(ctypes.c_int64, [f[1] for f in sp.feeds])
            c.feed_fresh = array(ctypes.c_int64, [int(f[2]) for f in sp.feeds])
            c.n_out, c.out_vr, c.col0 = sp.n_out, ctypes.cast(sp.out_vr, native.P_U32), sp.col0
        plan = native.Plan(len(specs), comps, frame.ctypes.data_as(native.P_DOUBLE), frame.shape[1],
                           scratch[0], scratch[1], times.ctypes.data_as(native.P_DOUBLE), self.step, every,
                           int(self.check_finite))
        state = native.State(0, 0)
        for i, end in self._stretches(n_steps, events, progress):
            state.i = i
            if run(ctypes.byref(plan), ctypes.byref(state), end) != native.OK:
                raise self._kernel_failure(specs[state.component].inst, state)

    def _kernel_failure(self, inst: _Instance, state) -> CosimError:
        t = state.time
        if state.what == native.CONNECTION:
            return self._nonfinite(inst, state.slot, state.value, t)
        if state.what == native.TERMINATE:
            return self._fail(inst, inst.fn("step"), t, detail=_TERMINATE)
        role = {native.SET: "set", native.STEP: "step", native.GET: "get"}[state.what]
        return self._fail(inst, inst.fn(role), t + self.step if role == "get" else t, state.status)

    def _nonfinite(self, inst: _Instance, slot: int, value: float, t: float) -> CosimError:
        return CosimError(f"{inst.name}: non-finite value {value} arrives at "
                          f"{'.'.join(self._inputs[inst.name][slot])} at t = {t:.17g}",
                          inst.name, "connection", t, inst.log_lines())

    def _overrides(self, start_values: dict) -> dict[str, dict]:
        merged = {n: dict(c.start_values) for n, c in self.system.components.items()}
        problems = []
        for key, value in start_values.items():
            comp, var = parse_port(key)
            if comp not in merged:
                problems.append(f"start value {key}: no component {comp!r}")
            elif (found := self.system.components[comp].element(var)) is None:
                problems.append(f"start value {key}: {comp} has no variable {var!r}")
            else:
                v = found[0]
                try:
                    merged[comp][var] = checked_value(kind(v), v.min, v.max, value, f"start value {key}")
                except SystemDescriptionError as exc:
                    problems.extend(exc.problems)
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
            inst.log.clear()  # a run's errors are its own, not an earlier run's
            if self._runs:
                self._call(inst, inst.fn("reset"), t, inst.fmu.reset)
            if inst.version == 2:  # FMI 3.0 takes the times in fmi3EnterInitializationMode
                self._call(inst, "fmi2SetupExperiment", t, inst.fmu.setupExperiment, None, start_time, stop_time)
            for label, call, args in inst.start_value_calls(start_values[name]):
                self._call(inst, label, t, call, *args)
            self._call(inst, inst.fn("enter"), t, inst.enter_initialization, start_time, stop_time)
        # connections at the start time: each pass propagates one more link of a chain
        for _ in range(len(self.order)):
            for name in self.order:
                inst = self._instances[name]
                for slot, (src, var) in self._feeds[name]:
                    src_inst = self._instances[src]
                    value = self._call(src_inst, src_inst.fn("get"), t, src_inst.get_reals,
                                       [src_inst.variables[var].valueReference])[0]
                    if self.check_finite and not math.isfinite(value):
                        raise CosimError(f"{name}: non-finite value {value} arrives at "
                                         f"{'.'.join(self._inputs[name][slot])} at t = {t:.17g}",
                                         name, "connection", t, src_inst.log_lines())
                    bufs[name][slot] = value
                if self._inputs[name]:
                    vrs = [inst.variables[v].valueReference for _, v in self._inputs[name]]
                    self._call(inst, inst.fn("set"), t, inst.set_reals, vrs, list(bufs[name])[:len(vrs)])
        for name in self.order:
            inst = self._instances[name]
            self._call(inst, inst.fn("exit"), t, inst.fmu.exitInitializationMode)
            reads = self._reads[name]
            if reads:
                values = self._call(inst, inst.fn("get"), t, inst.get_reals,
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
