"""One adapter per FMI version over fmpy's FMU2Slave / FMU3Slave: everything a run asks of a
component (instantiation, initialisation, getting and setting values, the function pointers
the compiled kernel calls) with the version's own function names, so that nothing else in
cosim asks which FMI version a component is."""

from __future__ import annotations

import ctypes
import functools
from collections import deque
from collections.abc import Callable
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave

from cosim.base.archives import ArchiveError, unpack_all
from cosim.base.number_text import parse_value
from cosim.errors import CosimError, Errc
from cosim.system import Component, SystemDescriptionError, kind

STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class CallName(str):
    """The name of a call whose full name is costly to make and needed only if it fails: as a str,
    the short name (`short`); `full()` makes the one a failure reports. The start values' calls
    name their values (formatting fifteen floats took 6 us a run)."""

    full: Callable[[], str]

    def __new__(cls, short: str, full: Callable[[], str]) -> CallName:
        name = super().__new__(cls, short)
        name.full = full
        return name


class Slave:
    """An instantiated component. Subclasses give the FMI version's function names (FUNCTIONS,
    by role) and its calls."""

    version: int
    FUNCTIONS: dict[str, str]
    SETTERS: dict[str, tuple]  # kind (cosim.system.kind): (the C function that sets it, its C type, conversion)

    def __init__(self, name: str, component: Component):
        self.name, self.component = name, component
        self.log: deque = deque(maxlen=40)
        self.fmu = None
        self._addresses: dict[str, int] | None = None  # of the set, step and get functions (kernel_entry)
        self._start_plans: dict[tuple, list] = {}  # start_value_calls' grouping, by the names it is given

    @staticmethod
    def of(name: str, component: Component, tmp: Path) -> Slave:
        """The component's FMU unpacked under tmp (within cosim.base.archives' limits) and instantiated by
        the adapter of its FMI version; SystemDescriptionError or CosimError saying why not."""
        adapter = {2: Fmi2Slave, 3: Fmi3Slave}.get(component.fmi_version)
        if adapter is None:
            raise SystemDescriptionError([f"component {name}: FMI {component.model_description.fmiVersion} is not "
                                          "supported (2.0, 3.0)"])
        try:
            unzipdir = unpack_all(Path(component.fmu), tmp / name, "FMU")
        except ArchiveError as exc:
            raise SystemDescriptionError([f"component {name}: {exc}"], "an FMU cannot be used") from None
        slave = adapter(name, component)
        md = component.model_description
        try:
            slave.fmu = slave._instantiate(dict(guid=md.guid, unzipDirectory=str(unzipdir), instanceName=name,
                                                modelIdentifier=md.coSimulation.modelIdentifier))
        except Exception as exc:
            function = slave.fn("instantiate")
            raise CosimError(f"{name}: {function} failed ({exc})", name, function, None, slave.log_lines(),
                             Errc.INSTANTIATION) from exc
        return slave

    # ------------------------------------------------------------ what the FMU said

    def _record(self, status, category, message) -> None:
        self.log.append((status, (category or b"").decode(errors="replace"), (message or b"").decode(errors="replace")))

    def log_lines(self) -> list[str]:
        return [f"[{STATUS.get(s, s)}] {cat}: {msg}" for s, cat, msg in self.log]

    def last_error(self) -> str:
        """The FMU's own first Error or Fatal message of this run (why it refused; what follows
        it is the wrapper's echo), or ''."""
        return next((msg for status, _, msg in self.log if status >= 3), "")

    def fn(self, role: str) -> str:
        return self.FUNCTIONS[role]

    def failure(self, function: str, t: float, status: int | None = None) -> CosimError:
        """`function` returned `status` (or failed) at t: a CosimError with the FMU's own words."""
        if isinstance(function, CallName):
            function = function.full()
        what = f"returned {STATUS.get(status, status)}" if status is not None else "failed"
        cause = self.last_error()
        return CosimError(f"{self.name}: {function} {what} at t = {t:.17g}" + (f": {cause}" if cause else ""),
                          self.name, function, t, self.log_lines(), Errc.MODEL_ERROR)

    def terminated(self, t: float) -> CosimError:
        """The step from t set terminateSimulation (FMI 3.0)."""
        return CosimError(f"{self.name}: {self.fn('step')} failed at t = {t:.17g} (terminateSimulation = true: the "
                          "FMU asks to end the simulation before the stop time)", self.name, self.fn("step"), t,
                          self.log_lines(), Errc.TERMINATED)

    def nonfinite(self, port: str, value: float, t: float) -> CosimError:
        """A non-finite value arrives at this component's input `port` (no FMI call failed)."""
        return CosimError(f"{self.name}: non-finite value {value} arrives at {port} at t = {t:.17g}", self.name,
                          None, t, self.log_lines(), Errc.NONFINITE, port)

    @property
    def variables(self) -> dict:
        return self.component.variables

    # ------------------------------------------------------------ calls

    def initialization_calls(self, start_time: float, stop_time: float, start_values: dict,
                             reset: bool) -> list[tuple[str, Callable, tuple]]:
        """(FMI function or label, call, arguments) from a fresh or reset instance to initialisation
        mode with start_values set. A call is a C function (c_function: it returns its status,
        which the caller checks) or a Python one that raises fmpy's FMICallException."""
        c = self.fmu.component
        calls = [(self.fn("reset"), self.c_function(self.fn("reset")), (c,))] if reset else []
        calls += self._setup_calls(start_time, stop_time)
        calls += self.start_value_calls(start_values)
        calls.append(self._enter_call(start_time, stop_time))
        return calls

    def c_function(self, name: str) -> Callable:
        """The FMI function `name` as fmpy loaded it (its argument types set), called with the
        instance and the function's arguments: it returns the FMI status, for the caller to check
        as fmpy does (above Warning: FMICallException(name, status); cosim.simulation.Simulation._call).
        Without fmpy's wrappers (their list-to-array copies and checks cost 4-7 us a call, and a
        tuning run makes 34). With fmpy's call logger on: fmpy's own checked call, which logs it."""
        fmu = self.fmu
        return fmu._functions[name] if fmu.fmiCallLogger is None else functools.partial(fmu._call, name)

    @property
    def logged(self) -> bool:
        """Whether fmpy's call logger is on (then c_function gives fmpy's own checked calls)."""
        return self.fmu.fmiCallLogger is not None

    def instance_call(self, role: str) -> tuple[Callable, tuple]:
        """The C function of a role that takes the instance alone (reset, exit, terminate) and its
        arguments."""
        return self.c_function(self.fn(role)), (self.fmu.component,)

    def array_args(self, vr, n: int, values, n_values: int | None = None) -> tuple:
        """The arguments of a get or set at the first n value references vr of the values (ctypes
        arrays): n_values of them (FMI 3.0; default n, one each)."""
        raise NotImplementedError

    def start_value_calls(self, values: dict) -> list[tuple[str, Callable, tuple]]:
        """One call per type for the scalars (their value references and values in one array: a
        tuning run sets fifteen), one per FMI 3.0 array (its declared start values with the named
        elements A[i,j] replaced). The grouping is made once per set of names (a run's values
        change, their names repeat); a call names its values only if it fails (CallName)."""
        plan = self._start_plans.get(tuple(values))
        if plan is None:
            plan = self._start_plan(tuple(values))  # refuses a whole array before anything is set
            if len(self._start_plans) >= 64:  # runs with ever new names: keep the memory bounded
                self._start_plans.clear()
            self._start_plans[tuple(values)] = plan
        calls: list[tuple[str, Callable, tuple]] = []
        for step in plan:
            if isinstance(step, _Scalars):
                step.values = values  # what the call's name shows if it fails
                if step.function is None:  # a type without a setter: refused when its turn comes
                    calls.append((step.label, self._set_scalars, (step.kind, step.pairs, step.vr, values)))
                    continue
                array = step.array(*map(step.convert, map(values.__getitem__, step.names)))
                calls.append((step.label, self.c_function(step.function), self.array_args(step.vr, step.n, array)))
            else:
                v, start, positions = step
                elements = list(start)
                for n, position in positions:
                    elements[position] = values[n]
                calls.append((f"setting start values ({v.name}[...])", self._set_typed, (v, elements)))
        return calls

    def _start_plan(self, names: tuple) -> list:
        """start_value_calls' steps for values of these names, in its order: a _Scalars per kind,
        then (variable, declared starts, [(name, position)]) per array."""
        arrays: dict[str, tuple] = {}
        scalars: dict[str, list] = {}
        for name in names:
            v, position = self.component.element(name)
            if position is None and not v.dimensions:
                scalars.setdefault(kind(v), []).append((v, name))
                continue
            if position is None:
                raise SystemDescriptionError([f"{self.name}.{name} is an array: give its elements, {name}[1, ...]"])
            arrays.setdefault(v.name, (v, tuple(str(v.start).split()), []))[2].append((name, position))
        plan: list = [_Scalars(k, pairs, self.SETTERS.get(k)) for k, pairs in scalars.items()]
        return plan + list(arrays.values())

    def _set_scalars(self, k: str, pairs: list, vr, values: dict) -> None:
        """Scalars of one type (cosim.system.kind) in one call: pairs (variable, name) at the value
        references vr, their values from `values` by name."""
        self._set_values(k, pairs[0][0], vr, [values[name] for _, name in pairs])

    def _set_typed(self, v, values: list) -> None:
        # an array's declared starts are text, as its model description writes them
        values = [parse_value(kind(v), x) if isinstance(x, str) else x for x in values]
        self._set_values(kind(v), v, (ctypes.c_uint * 1)(v.valueReference), values)

    def _set_values(self, k: str, v, vr, values: list) -> None:
        """values at the value references vr (a ctypes array), all of kind k, in one call through
        fmpy's checked call (as its setReal, setInteger and setBoolean make it, without their
        copies); v names the type in the refusal of another."""
        setter = self.SETTERS.get(k)
        if setter is None:
            raise SystemDescriptionError([f"{self.name}.{v.name}: type {v.type} is not supported"])
        function, ctype, convert = setter
        self._set_array(function, vr, (ctype * len(values))(*[convert(x) for x in values]))

    def _set_array(self, function: str, vr, values) -> None:
        self.fmu._call(function, *self.array_args(vr, len(vr), values, len(values)))

    def free(self) -> None:
        if self.fmu is None:
            return
        for release in (self.fmu.freeInstance, self.fmu.freeLibrary):
            try:
                release()
            except Exception:
                pass

    def kernel_entry(self, c) -> None:
        """The compiled kernel's view of this component (cosim.kernel.Component): its version, its
        instance and the addresses of its set, step and get functions."""
        c.version, c.instance = self.version, self.fmu.component
        if self._addresses is None:  # the library's, for as long as it is loaded: looked up once
            self._addresses = {role: ctypes.cast(self.fmu.dll[self.fn(role)], ctypes.c_void_p).value
                               for role in ("set", "step", "get")}
        for role, address in self._addresses.items():
            setattr(c, f"{role}{self.version}", address)


class _Scalars:
    """The start values of one kind (cosim.system.kind) that one call sets: pairs (variable, name)
    at the value references vr, given by the C function `function` (fmpy's setReal, setInteger
    or setBoolean's: setter (function, C type, conversion); None for a kind without one) from an
    `array` of n. Made once per set of names (Slave.start_value_calls); `values` are the run's,
    which `label`, the call's name, shows if the call fails."""

    def __init__(self, k: str, pairs: list, setter: tuple | None):
        self.kind, self.pairs, self.names, self.n = k, pairs, tuple(name for _, name in pairs), len(pairs)
        self.vr = (ctypes.c_uint * len(pairs))(*[v.valueReference for v, _ in pairs])
        self.function, ctype, self.convert = setter or (None, ctypes.c_double, float)
        self.array = ctype * len(pairs)
        self.values: dict = {}
        self.label = CallName("setting start values", self._name)

    def _name(self) -> str:
        return f"setting start values ({', '.join(f'{v.name} = {self.values[name]}' for v, name in self.pairs)})"


class Fmi2Slave(Slave):
    version = 2
    FUNCTIONS = {"instantiate": "fmi2Instantiate", "reset": "fmi2Reset", "enter": "fmi2EnterInitializationMode",
                 "exit": "fmi2ExitInitializationMode", "get": "fmi2GetReal", "set": "fmi2SetReal",
                 "step": "fmi2DoStep", "terminate": "fmi2Terminate"}

    def _instantiate(self, kwargs: dict) -> FMU2Slave:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, instance, st, cat, msg: self._record(st, cat, msg))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = callbacks  # the FMU holds them: they live as long as the instance
        fmu = FMU2Slave(**kwargs)
        fmu.instantiate(callbacks=callbacks)
        return fmu

    SETTERS = {"Real": ("fmi2SetReal", ctypes.c_double, float), "Integer": ("fmi2SetInteger", ctypes.c_int, int),
               "Boolean": ("fmi2SetBoolean", ctypes.c_int, bool)}  # what fmpy's setReal, setInteger, setBoolean call

    def _setup_calls(self, start_time: float, stop_time: float) -> list:
        # fmpy's setupExperiment(None, start_time, stop_time): no tolerance, the stop time if given
        return [("fmi2SetupExperiment", self.c_function("fmi2SetupExperiment"),
                 (self.fmu.component, 0, 0.0, start_time, int(stop_time is not None),
                  0.0 if stop_time is None else stop_time))]

    def _enter_call(self, start_time: float, stop_time: float) -> tuple:
        return (self.fn("enter"), *self.instance_call("enter"))  # the times went to fmi2SetupExperiment

    def array_args(self, vr, n: int, values, n_values: int | None = None) -> tuple:
        return self.fmu.component, vr, n, values

    def python_calls(self, spec, t_c, h_c, out_ptr):
        """The arguments of the Python loop's set, step and get calls, built once (only t_c and
        out_ptr change, in place), and the flag an FMU raises to end the run (None in FMI 2.0)."""
        c = ctypes.c_void_p(self.fmu.component)
        return ((c, spec.in_vr, ctypes.c_size_t(spec.n_in), spec.buf), (c, t_c, h_c, 1),
                (c, spec.out_vr, ctypes.c_size_t(spec.n_out), out_ptr), None)


class Fmi3Slave(Slave):
    version = 3
    FUNCTIONS = {"instantiate": "fmi3InstantiateCoSimulation", "reset": "fmi3Reset",
                 "enter": "fmi3EnterInitializationMode", "exit": "fmi3ExitInitializationMode",
                 "get": "fmi3GetFloat64", "set": "fmi3SetFloat64", "step": "fmi3DoStep", "terminate": "fmi3Terminate"}

    def _instantiate(self, kwargs: dict) -> FMU3Slave:
        fmu = FMU3Slave(**kwargs)
        fmu.instantiate(logMessage=lambda env, st, cat, msg: self._record(st, cat, msg))  # fmpy keeps it
        return fmu

    SETTERS = {"Real": ("fmi3SetFloat64", ctypes.c_double, float), "Integer": ("fmi3SetInt32", ctypes.c_int32, int),
               "Boolean": ("fmi3SetBoolean", ctypes.c_bool, bool)}

    def _setup_calls(self, start_time: float, stop_time: float) -> list:
        return []  # FMI 3.0 takes the times in fmi3EnterInitializationMode

    def _enter_call(self, start_time: float, stop_time: float) -> tuple:
        # fmpy's enterInitializationMode(startTime=start_time, stopTime=stop_time)
        return (self.fn("enter"), self.c_function(self.fn("enter")),
                (self.fmu.component, ctypes.c_bool(False), 0.0, start_time, ctypes.c_bool(stop_time is not None),
                 0.0 if stop_time is None else stop_time))

    def array_args(self, vr, n: int, values, n_values: int | None = None) -> tuple:
        return self.fmu.component, vr, n, values, n if n_values is None else n_values

    def python_calls(self, spec, t_c, h_c, out_ptr):
        """As Fmi2Slave's: nValues after the values; fmi3DoStep's four out-arguments, one of
        which is terminateSimulation."""
        c = ctypes.c_void_p(self.fmu.component)
        n_in, n_out = ctypes.c_size_t(spec.n_in), ctypes.c_size_t(spec.n_out)
        terminate = ctypes.c_bool()
        outs = (ctypes.c_bool(), terminate, ctypes.c_bool(), ctypes.c_double())
        self._step_outs = outs  # the out-arguments live as long as the calls that write them
        return ((c, spec.in_vr, n_in, spec.buf, n_in), (c, t_c, h_c, ctypes.c_bool(True), *map(ctypes.byref, outs)),
                (c, spec.out_vr, n_out, out_ptr, n_out), terminate)
