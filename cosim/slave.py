"""One adapter per FMI version over fmpy's FMU2Slave / FMU3Slave: everything a run asks of a
component (instantiation, initialisation, getting and setting values, the function pointers
the compiled kernel calls) with the version's own function names, so that nothing else in
cosim asks which FMI version a component is."""

from __future__ import annotations

import ctypes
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


class Slave:
    """An instantiated component. Subclasses give the FMI version's function names (FUNCTIONS,
    by role) and its calls."""

    version: int
    FUNCTIONS: dict[str, str]

    def get_reals(self, vrs: list[int]) -> list[float]:
        raise NotImplementedError

    def set_reals(self, vrs: list[int], values: list[float]) -> None:
        raise NotImplementedError

    def __init__(self, name: str, component: Component):
        self.name, self.component = name, component
        self.log: deque = deque(maxlen=40)
        self.fmu = None
        self._addresses: dict[str, int] | None = None  # of the set, step and get functions (kernel_entry)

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
        mode with start_values set."""
        calls = [(self.fn("reset"), self.fmu.reset, ())] if reset else []
        calls += self._setup_calls(start_time, stop_time)
        calls += self.start_value_calls(start_values)
        calls.append((self.fn("enter"), self._enter, (start_time, stop_time)))
        return calls

    def start_value_calls(self, values: dict) -> list[tuple[str, Callable, tuple]]:
        """One call per type for the scalars (their value references and values in one array: a
        call through fmpy costs about 7 us, and a tuning run sets fifteen), one per FMI 3.0 array
        (its declared start values with the named elements A[i,j] replaced)."""
        calls, arrays, scalars = [], {}, {}
        for name, value in values.items():
            v, position = self.component.element(name)
            if position is None and not v.dimensions:
                scalars.setdefault(kind(v), []).append((v, value))
                continue
            if position is None:
                raise SystemDescriptionError([f"{self.name}.{name} is an array: give its elements, {name}[1, ...]"])
            _, elements = arrays.setdefault(v.name, (v, str(v.start).split()))
            elements[position] = value
        for k, pairs in scalars.items():
            names = ", ".join(f"{v.name} = {value}" for v, value in pairs)
            calls.append((f"setting start values ({names})", self._set_scalars, (k, pairs)))
        for name, (v, elements) in arrays.items():
            calls.append((f"setting start values ({name}[...])", self._set_typed, (v, elements)))
        return calls

    def _set_scalars(self, k: str, pairs: list) -> None:
        """Scalars of one type (cosim.system.kind) in one call."""
        self._set_values(k, pairs[0][0], [v.valueReference for v, _ in pairs], [x for _, x in pairs])

    def _set_typed(self, v, values: list) -> None:
        # an array's declared starts are text, as its model description writes them
        values = [parse_value(kind(v), x) if isinstance(x, str) else x for x in values]
        self._set_values(kind(v), v, [v.valueReference], values)

    def _set_values(self, k: str, v, vrs: list[int], values: list) -> None:
        """values at vrs, all of kind k, in one call; v names the type in the refusal of another."""
        if k == "Real":
            self.set_reals(vrs, [float(x) for x in values])
        elif k == "Integer":
            self._set_integers(vrs, [int(x) for x in values])
        elif k == "Boolean":
            self.fmu.setBoolean(vrs, [bool(x) for x in values])
        else:
            raise SystemDescriptionError([f"{self.name}.{v.name}: type {v.type} is not supported"])

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    def terminate(self) -> None:
        self.fmu.terminate()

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

    def _setup_calls(self, start_time: float, stop_time: float) -> list:
        return [("fmi2SetupExperiment", self.fmu.setupExperiment, (None, start_time, stop_time))]

    def _enter(self, start_time: float, stop_time: float) -> None:
        self.fmu.enterInitializationMode()  # the times went to fmi2SetupExperiment

    def get_reals(self, vrs: list[int]) -> list[float]:
        return self.fmu.getReal(vrs)

    def set_reals(self, vrs: list[int], values: list[float]) -> None:
        self.fmu.setReal(vrs, values)

    def _set_integers(self, vrs: list[int], values: list[int]) -> None:
        self.fmu.setInteger(vrs, values)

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

    def _setup_calls(self, start_time: float, stop_time: float) -> list:
        return []  # FMI 3.0 takes the times in fmi3EnterInitializationMode

    def _enter(self, start_time: float, stop_time: float) -> None:
        self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)

    def get_reals(self, vrs: list[int]) -> list[float]:
        return self.fmu.getFloat64(vrs)

    def set_reals(self, vrs: list[int], values: list[float]) -> None:
        self.fmu.setFloat64(vrs, values)

    def _set_integers(self, vrs: list[int], values: list[int]) -> None:
        self.fmu.setInt32(vrs, values)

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
