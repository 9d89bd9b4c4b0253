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
from cosim.base.budget import UNCHECKED, require_memory
from cosim.base.number_text import format_number
from cosim.base.refusal import Refusal
from cosim.errors import CosimError
from cosim.layout import ComponentCalls, Initial, Layout, start_check
from cosim.manipulators import Fault
from cosim.observers import Recorder
from cosim.plan import Plan
from cosim.slave import Slave
from cosim.stepping import Loop, kernel_components
from cosim.system import System, SystemDescriptionError, checked_value, kind, parse_port
from cosim.timeline import Timeline, time_tolerance

NATIVE, PYTHON = "native", "python"  # the compiled kernel, or the Python reference loop
_KEPT_TIMES = 1_000_000  # Simulation._times_of keeps the times of runs up to this many steps (8 MB)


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
        self._layouts = {(): Layout(self.plan, self.recorder)}
        self._steps: dict[tuple, int] = {}  # step_count's answers, by the times and step asked about
        self._times: dict[tuple, np.ndarray] = {}  # Simulation._times_of
        self._starts: dict[str, tuple] = {}  # Simulation._overrides: a start value's variable, by its key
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
        layout = self._layout_of(tuple(faults))
        return layout.plan, layout.recorder

    def _layout_of(self, key: tuple) -> Layout:
        layout = self._layouts.get(key)
        if layout is None:
            layout = self._layouts[key] = Layout(*self._layout(key))
        return layout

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
        key = (type(start_time), start_time, type(stop_time), stop_time, self.step)
        n_steps = self._steps.get(key)
        if n_steps is None:
            n_steps = step_count(start_time, stop_time, self.step)  # refuses what is not a whole number
            if len(self._steps) >= 16:
                self._steps.clear()
            self._steps[key] = n_steps
        signals = {k: v if isinstance(v, Timeline) else Timeline.constant(v) for k, v in (inputs or {}).items()}
        if signals.keys() != self.system.inputs.keys():
            missing = sorted(set(self.system.inputs) - set(signals))
            unknown = sorted(set(signals) - set(self.system.inputs))
            raise SystemDescriptionError([f"system input {m} has no signal" for m in missing] +
                                         [f"{u} is not a system input" for u in unknown])
        overrides = self._overrides(start_values or {})
        layout = self._layout_of(tuple(faults))
        plan, recorder = layout.plan, layout.recorder
        need = recorder.memory_needed(n_steps)
        if need > UNCHECKED:  # (what require_memory would not check: no message to make)
            require_memory(need, f"a run of {n_steps} steps of {self.step:g} s recording {len(recorder.names)} "
                           "variables")
        times = self._times_of(start_time, n_steps)
        frame, scratch = recorder.frame(n_steps)
        if plan.faults:  # the general path: everything of the step loop made for this run
            bufs = plan.buffers()
            armed, arrays = plan.arm(times)
        else:  # the same buffers, specs and kernel structs as the last run without faults
            if layout.bufs is None:
                layout.bufs = plan.buffers()
            bufs, armed, arrays = layout.bufs, [], {}
        events = plan.input_events(signals, times, bufs)
        complete = 0  # communication points done: none until initialisation is over
        try:
            self._runs += 1  # from now on the instances need a reset first (also after a failed start)
            self._initialise(layout, start_time, stop_time, overrides, events, bufs, frame, armed)
            complete = 1
            specs, components = self._step_specs(layout, bufs, armed, arrays)
            loop = Loop(specs, frame, scratch, times, self.step, recorder.every, self.check_finite, plan.inputs,
                        components)
            (loop.native if self.kernel == NATIVE else loop.python)(n_steps, events, progress)
            complete = n_steps + 1
            end = float(times[-1])
            for c in self._initial(layout).components:  # the run is over (the next one resets)
                self._call(c.slave, c.terminate_name, end, *c.terminate)
        except CosimError as exc:  # the loops say how far they came (exc.points)
            exc.partial = recorder.result(frame, times, signals, getattr(exc, "points", complete))
            raise
        return recorder.columns(frame, times, signals) if columns else recorder.result(frame, times, signals)

    def _times_of(self, start_time: float, n_steps: int) -> np.ndarray:
        """The communication points start + i h, i = 0 .. n_steps, read-only: made once for the
        runs that share them (a tuning run's 12,001 took 15 us to make). The results copy them."""
        key = (type(start_time), start_time, self.step, n_steps)
        times = self._times.get(key)
        if times is None:
            times = start_time + self.step * np.arange(n_steps + 1)
            times.flags.writeable = False  # shared by runs: nothing may write them
            if n_steps <= _KEPT_TIMES:
                if len(self._times) >= 4:
                    self._times.clear()
                self._times[key] = times
        return times

    def _step_specs(self, layout: Layout, bufs: dict, armed: list, arrays: dict) -> tuple[list, tuple | None]:
        """The step loop's specs (cosim.plan.Plan.step_specs) and, for the compiled kernel, its
        structs over them: made for each run with faults, once for the runs without (the same
        buffers, slaves and columns each time: nothing in them is a run's own)."""
        plan = layout.plan
        if plan.faults:
            return plan.step_specs(self._slaves, bufs, self.algorithm, armed, arrays), None
        if layout.specs is None:
            layout.specs = plan.step_specs(self._slaves, bufs, self.algorithm, armed, arrays)
        if self.kernel == NATIVE and layout.components is None:
            layout.components = kernel_components(layout.specs)
        return layout.specs, layout.components

    def _overrides(self, start_values: dict) -> dict[str, dict]:
        """The system's start values with the run's over them, each checked (checked_value). A
        key's variable, kind and range are looked up once (_starts); a Real given a finite float
        within its range, an Integer an int within its range and a Boolean a bool are taken as
        checked_value takes them, anything else goes through checked_value itself."""
        components = self.system.components
        merged = {n: dict(c.start_values) for n, c in components.items()}
        problems = []
        for key, value in start_values.items():
            known = self._starts.get(key)
            if known is not None and components.get(known[0]) is known[1]:
                comp, _, var, k, lo, hi = known
                t = type(value)
                if ((t is float and k == "Real" and lo <= value <= hi and value - value == 0.0) or
                        (t is int and k == "Integer" and lo <= value <= hi) or (t is bool and k == "Boolean")):
                    merged[comp][var] = value
                    continue
            comp, var = parse_port(key)
            if comp not in merged:
                problems.append(f"start value {key}: no component {comp!r}")
            elif (found := components[comp].element(var)) is None:
                problems.append(f"start value {key}: {comp} has no variable {var!r}")
            else:
                v = found[0]
                try:
                    merged[comp][var] = checked_value(kind(v), v.min, v.max, value, f"start value {key}")
                except SystemDescriptionError as exc:
                    problems.extend(exc.problems)
                if known is None or known[1] is not components[comp]:
                    try:
                        self._starts[key] = start_check(comp, components[comp], var, v)
                    except (TypeError, ValueError):  # a range that is not a number: checked_value's to refuse
                        pass
        if problems:
            raise SystemDescriptionError(problems)
        return merged

    def _call(self, slave: Slave, function: str, t: float, call: Callable, *args):
        """A call of an FMI function, its failure reported as a CosimError: the C function itself
        (Slave.c_function), whose status above Warning fails it as fmpy's checked call would (the
        same FMICallException as the cause), or a Python call that raises FMICallException."""
        try:
            status = call(*args)
        except FMICallException as exc:
            raise slave.failure(function, t, exc.status) from exc
        if type(status) is int and status > 1:
            raise slave.failure(function, t, status) from FMICallException(function=call.__name__, status=status)
        return status

    def _initialise(self, layout: Layout, start_time, stop_time, start_values, events, bufs, frame,
                    armed) -> None:
        """Reset (after the first run), start values, initialisation mode with the inputs at
        the start time and connections propagated in stepping order (through the faults), then
        the first row, with what the faults deliver at the start time."""
        plan = layout.plan
        for buf, slot, value in events.get(0, []):
            buf[slot] = value
        t = start_time
        for name in self.order:
            slave = self._slaves[name]
            slave.log.clear()  # a run's errors are its own, not an earlier run's
            for function, call, args in slave.initialization_calls(start_time, stop_time, start_values[name],
                                                                    reset=self._runs > 1):
                self._call(slave, function, t, call, *args)
        initial = self._initial(layout)
        # connections at the start time: each pass one more link of a chain, until a pass sets nothing new
        # (then every output is what its inputs give, and more passes would repeat the same calls)
        for n_pass in range(len(self.order)):
            got = [False] * len(initial.groups)  # which groups this pass has got
            changed = [self._propagate(initial, component, t, bufs, armed, got, first=n_pass == 0)
                       for component in initial.components]
            if not any(changed):
                break
        for fault in armed:  # the passes above were trials: the run's faults start from nothing
            fault.reset()
        row = frame[0]
        for c in initial.components:
            self._call(c.slave, c.exit_name, t, *c.exit)
            if c.reads:
                self._call(c.slave, c.get_name, t, *c.reads)
                for k, col in enumerate(c.columns):
                    row[col] = c.read[k]
        for fault, spec in zip(armed, plan.faults, strict=True):  # in plan order: a chain's faults in turn
            clean = frame[0, fault.c.source_col]
            if self.check_finite and fault.check and not math.isfinite(clean):
                raise Loop.nonfinite_output(self._slaves[spec.owner], fault, clean, t)
            frame[0, fault.c.col] = fault.deliver(0, clean)

    def _initial(self, layout: Layout) -> Initial:
        """What initialisation's gets and sets need (Initial), made once per layout, again if
        fmpy's call logger is turned on or off (Slave.c_function)."""
        logged = tuple(s.logged for s in self._slaves.values())
        if layout.initial is None or layout.initial.logged != logged:
            layout.initial = Initial(layout.plan, self.order, self._slaves, logged)
        return layout.initial

    def _propagate(self, initial: Initial, c: ComponentCalls, t: float, bufs, armed, got: list, first: bool) -> bool:
        """The component's connected inputs set from its sources' outputs at t (initialisation),
        through the faults on the way; after the first pass, only if a value changed (a set marks
        the outputs stale, and an FMU in initialisation mode computes them again at the next get).
        Whether it set them. A group of a source's values (Initial) is got at the first input
        of the pass that reads one of them (got: which groups this pass has)."""
        buf = bufs[c.name]
        before = list(buf)
        for slot, g, k, chain, port in c.feeds:
            group = initial.groups[g]
            if not got[g]:
                self._call(group.source, group.name, t, *group.get)
                got[g] = True
            value = group.values[k]
            if self.check_finite and not math.isfinite(value):
                raise (Loop.nonfinite_output(group.source, armed[chain[0]], value, t) if chain else
                       c.slave.nonfinite(port, value, t))
            for index in chain:
                value = armed[index].deliver(0, value)
            buf[slot] = value
        if not c.n_in or (not first and list(buf) == before):
            return False
        self._call(c.slave, c.set_name, t, c.set, *c.slave.array_args(c.in_vr, c.n_in, buf))
        return True

    # ------------------------------------------------------------ clean-up

    def close(self) -> None:
        for layout in self._layouts.values():
            layout.forget()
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
