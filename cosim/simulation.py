"""Simulation: a system, loaded and instantiated once, run many times (each run resets the
instances), which is what an optimiser needs. The facade over the master's parts:

    cosim.slave       one adapter per FMI version (instantiation, calls, the kernel's pointers)
    cosim.algorithm   Gauss-Seidel (default; order given or derived) or Jacobi
    cosim.plan        where every value lives: the frame's columns, inputs, connections, events
    cosim.observers   what a run keeps: the recorder
    cosim.stepping    the step loop, compiled (kernel="native", default) or in Python (the reference)

Time convention: row i of the result holds the outputs after the step that ends at
t_i = start + i h (row 0: after initialisation), as FMI defines them.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Literal, overload

import numpy as np
from fmpy.fmi1 import FMICallException

from cosim import kernel as native
from cosim.algorithm import ALGORITHMS, GAUSS_SEIDEL, derive_order
from cosim.base.budget import require_memory
from cosim.base.number_text import format_number
from cosim.base.refusal import Refusal
from cosim.errors import CosimError
from cosim.manipulators import Fault
from cosim.observers import Recorder
from cosim.plan import Plan
from cosim.slave import Slave
from cosim.stepping import Loop
from cosim.system import System, SystemDescriptionError, checked_value, kind, parse_port
from cosim.timeline import Timeline, time_tolerance

NATIVE, PYTHON = "native", "python"  # the compiled kernel, or the Python reference loop


def step_count(start_time: float, stop_time: float, step: float) -> int:
    """The number of communication steps of `step` from start_time to stop_time; ValueError if
    that is not a whole number (within cosim.timeline.time_tolerance) or not at least one."""
    n = (stop_time - start_time) / step
    n_steps = int(round(n)) if math.isfinite(n) else 0
    if n_steps < 1 or abs(n_steps * step - (stop_time - start_time)) > time_tolerance(stop_time):
        raise Refusal(f"the run from {format_number(start_time)} s to {format_number(stop_time)} s is not a whole "
                         f"number of steps of {format_number(step)} s ({n:.10g} steps)")
    return n_steps


class Simulation:
    """A system, loaded and instantiated, ready to run (many times). Use it as a context
    manager, or call close(): the instances are freed either way."""

    def __init__(self, system: System, step: float, *, method: str = GAUSS_SEIDEL,
                 order: list[str] | None = None, record: list[str] | None = None,
                 record_every: int = 1, check_finite: bool = True, kernel: str = NATIVE):
        if not (math.isfinite(step) and step > 0):
            raise Refusal(f"step = {step} must be a positive number")
        if method not in ALGORITHMS:
            raise Refusal(f"method {method!r} is not one of {', '.join(map(repr, ALGORITHMS))}")
        if record_every < 1:
            raise Refusal("record_every must be at least 1")
        if kernel not in (NATIVE, PYTHON):
            raise Refusal(f"kernel {kernel!r} is neither {NATIVE!r} nor {PYTHON!r}")
        if kernel == NATIVE:
            native.load()  # a missing build is reported here, before anything is loaded
        system.check()
        self.system, self.step, self.method, self.kernel = system, float(step), method, kernel
        self.check_finite = check_finite
        order = list(order or system.order or derive_order(system))
        if sorted(order) != sorted(system.components):
            raise SystemDescriptionError([f"order {order} does not list each component exactly once"])
        self.algorithm = ALGORITHMS[method](order)
        wanted = list(record if record is not None else [*system.inputs, *self._all_outputs()])
        record_inputs = [r for r in wanted if r in system.inputs]  # system inputs by name
        ports = [parse_port(r) for r in wanted if r not in system.inputs]
        self._check_record(ports)
        self._ports, self._record_inputs, self._every = ports, record_inputs, record_every
        self.plan, self.recorder = self._layout(())
        self._layouts = {(): (self.plan, self.recorder)}
        self._slaves: dict[str, Slave] = {}
        self._tmp = Path(tempfile.mkdtemp(prefix="cosim-"))
        self._runs = 0
        try:
            for name in order:
                self._slaves[name] = Slave.of(name, system.components[name], self._tmp)
        except BaseException:
            self.close()
            raise

    def _layout(self, faults: tuple[Fault, ...]) -> tuple[Plan, Recorder]:
        plan = Plan(self.system, self.algorithm.order, self._ports, faults)
        return plan, Recorder(plan, self._ports, self._record_inputs, self._every)

    def layout(self, faults=()) -> tuple[Plan, Recorder]:
        """The frame's plan and the recorder of runs with these faults (made once per set)."""
        key = tuple(faults)
        if key not in self._layouts:
            self._layouts[key] = self._layout(key)
        return self._layouts[key]

    @property
    def order(self) -> list[str]:
        return self.algorithm.order

    @property
    def record(self) -> list:
        return self.recorder.record

    @property
    def record_inputs(self) -> list[str]:
        return self.recorder.record_inputs

    def _all_outputs(self) -> list[str]:
        return [f"{n}.{v.name}" for n, c in self.system.components.items()
                for v in c.model_description.modelVariables
                if v.causality == "output" and kind(v) == "Real" and not v.dimensions]

    def _check_record(self, ports) -> None:
        problems = []
        for comp, var in ports:
            c = self.system.components.get(comp)
            if c is None:
                problems.append(f"record {comp}.{var}: no component {comp!r}")
            elif var not in c.variables:
                problems.append(f"record {comp}.{var}: {comp} has no variable {var!r}")
            elif kind(c.variables[var]) != "Real" or c.variables[var].dimensions:
                problems.append(f"record {comp}.{var}: only scalar Real variables can be recorded")
        if problems:
            raise SystemDescriptionError(problems)

    # ------------------------------------------------------------ running

    def memory_needed(self, n_steps: int, faults=()) -> int:
        """Bytes a run of n_steps allocates (cosim.observers.Recorder.memory_needed)."""
        return self.layout(faults)[1].memory_needed(n_steps)

    @overload
    def run(self, stop_time: float, start_time: float = 0.0, inputs: dict[str, Timeline | float] | None = None,
            start_values: dict[str, float | int | bool] | None = None,
            progress: Callable[[float], None] | None = None, faults=(),
            columns: Literal[False] = False) -> np.ndarray: ...

    @overload
    def run(self, stop_time: float, start_time: float = 0.0, inputs: dict[str, Timeline | float] | None = None,
            start_values: dict[str, float | int | bool] | None = None,
            progress: Callable[[float], None] | None = None, faults=(), *,
            columns: Literal[True]) -> dict[str, np.ndarray]: ...

    def run(self, stop_time: float, start_time: float = 0.0, inputs: dict[str, Timeline | float] | None = None,
            start_values: dict[str, float | int | bool] | None = None,
            progress: Callable[[float], None] | None = None, faults=(),
            columns: bool = False) -> np.ndarray | dict[str, np.ndarray]:
        """Run from start_time to stop_time; returns a structured array with a 'time' column,
        one column per recorded system input (by its name) and one column 'component.variable'
        per recorded variable. inputs: a Timeline or a constant per system input (a missing one
        is an error). start_values: 'comp.var' -> value, applied over the system's start values
        for this run only. progress(fraction) is called as the run goes (cosim.base.progress).
        faults: cosim.manipulators.Fault, for this run only; what each delivers is recorded as
        'delivered:component.variable'. A CosimError carries `partial`, the result up to the last
        complete communication point. columns: return {column name: array} instead
        (Recorder.columns: views into the run's frame, no structured array made)."""
        n_steps = step_count(start_time, stop_time, self.step)
        signals = {k: v if isinstance(v, Timeline) else Timeline.constant(v) for k, v in (inputs or {}).items()}
        missing = sorted(set(self.system.inputs) - set(signals))
        unknown = sorted(set(signals) - set(self.system.inputs))
        if missing or unknown:
            raise SystemDescriptionError([f"system input {m} has no signal" for m in missing] +
                                         [f"{u} is not a system input" for u in unknown])
        overrides = self._overrides(start_values or {})
        plan, recorder = self.layout(faults)
        require_memory(recorder.memory_needed(n_steps), f"a run of {n_steps} steps of {self.step:g} s recording "
                       f"{len(recorder.names)} variables")
        times = start_time + self.step * np.arange(n_steps + 1)
        frame, scratch = recorder.frame(n_steps)
        bufs = plan.buffers()
        events = plan.input_events(signals, times, bufs)
        armed, arrays = plan.arm(times)
        complete = 0  # communication points done: none until initialisation is over
        try:
            self._runs += 1  # from now on the instances need a reset first (also after a failed start)
            self._initialise(plan, start_time, stop_time, overrides, events, bufs, frame, armed)
            complete = 1
            loop = Loop(plan.step_specs(self._slaves, bufs, self.algorithm, armed, arrays), frame, scratch, times,
                        self.step, recorder.every, self.check_finite, plan.inputs)
            (loop.native if self.kernel == NATIVE else loop.python)(n_steps, events, progress)
            complete = n_steps + 1
            for slave in self._slaves.values():  # the run is over (the next one resets)
                self._call(slave, slave.fn("terminate"), float(times[-1]), slave.terminate)
        except CosimError as exc:  # the loops say how far they came (exc.points)
            exc.partial = recorder.result(frame, times, signals, getattr(exc, "points", complete))
            raise
        return recorder.columns(frame, times, signals) if columns else recorder.result(frame, times, signals)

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

    def _call(self, slave: Slave, function: str, t: float, call: Callable, *args):
        """A call through fmpy's checked wrappers, its failure reported as a CosimError."""
        try:
            return call(*args)
        except FMICallException as exc:
            raise slave.failure(function, t, exc.status) from exc

    def _initialise(self, plan: Plan, start_time, stop_time, start_values, events, bufs, frame, armed) -> None:
        """Reset (after the first run), start values, initialisation mode with the inputs at
        the start time and connections propagated in stepping order (through the faults), then
        the first row, with what the faults deliver at the start time."""
        for buf, slot, value in events.get(0, []):
            buf[slot] = value
        t = start_time
        for name in self.order:
            slave = self._slaves[name]
            slave.log.clear()  # a run's errors are its own, not an earlier run's
            for function, call, args in slave.initialization_calls(start_time, stop_time, start_values[name],
                                                                    reset=self._runs > 1):
                self._call(slave, function, t, call, *args)
        # connections at the start time: each pass one more link of a chain, until a pass sets nothing new
        # (then every output is what its inputs give, and more passes would repeat the same calls)
        for n_pass in range(len(self.order)):
            changed = [self._propagate(plan, name, t, bufs, armed, first=n_pass == 0) for name in self.order]
            if not any(changed):
                break
        for fault in armed:  # the passes above were trials: the run's faults start from nothing
            fault.reset()
        for name in self.order:
            slave = self._slaves[name]
            self._call(slave, slave.fn("exit"), t, slave.exit_initialization)
            reads = plan.reads[name]
            if reads:
                values = self._call(slave, slave.fn("get"), t, slave.get_reals,
                                    [slave.variables[v].valueReference for v in reads])
                for var, value in zip(reads, values, strict=True):
                    frame[0, plan.column[(name, var)]] = value
        for fault, spec in zip(armed, plan.faults, strict=True):  # in plan order: a chain's faults in turn
            clean = frame[0, fault.c.source_col]
            if self.check_finite and fault.check and not math.isfinite(clean):
                raise Loop.nonfinite_output(self._slaves[spec.owner], fault, clean, t)
            frame[0, fault.c.col] = fault.deliver(0, clean)

    def _propagate(self, plan: Plan, name: str, t: float, bufs, armed, first: bool) -> bool:
        """The component's connected inputs set from its sources' outputs at t (initialisation),
        through the faults on the way; after the first pass, only if a value changed (a set marks
        the outputs stale, and an FMU in initialisation mode computes them again at the next get).
        Whether it set them."""
        slave, inputs = self._slaves[name], plan.inputs[name]
        before = list(bufs[name])
        for slot, (src, var) in plan.feeds[name]:
            source = self._slaves[src]
            value = self._call(source, source.fn("get"), t, source.get_reals, [source.variables[var].valueReference])[0]
            chain = plan.chains.get((name, slot), ())
            if self.check_finite and not math.isfinite(value):
                raise (Loop.nonfinite_output(source, armed[chain[0]], value, t) if chain else
                       slave.nonfinite(".".join(inputs[slot]), value, t))
            for index in chain:
                value = armed[index].deliver(0, value)
            bufs[name][slot] = value
        if not inputs or (not first and list(bufs[name]) == before):
            return False
        vrs = [slave.variables[v].valueReference for _, v in inputs]
        self._call(slave, slave.fn("set"), t, slave.set_reals, vrs, list(bufs[name])[:len(vrs)])
        return True

    # ------------------------------------------------------------ clean-up

    def close(self) -> None:
        for slave in self._slaves.values():
            slave.free()
        self._slaves = {}
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def simulate(system: System, stop_time: float, step: float, **kwargs) -> np.ndarray:
    """One run of a system: Simulation(system, step, ...).run(stop_time, ...), freed after."""
    run_keys = ("start_time", "inputs", "start_values", "progress")
    run_kwargs = {k: kwargs.pop(k) for k in run_keys if k in kwargs}
    with Simulation(system, step, **kwargs) as sim:
        return sim.run(stop_time, **run_kwargs)
