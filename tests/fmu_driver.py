"""Drive an FMI 2.0 co-simulation FMU sample by sample through fmpy's FMU2Slave, with a
logger that keeps the FMU's messages; and check that a call is refused with its cause (either
FMI version). Test support only: the product's master is cosim."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass, field

import numpy as np
import pytest
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

CONTROLLER_OUTPUTS = ("u", "e", "frac_derivative", "d_fd", "alpha", "pwm", "scale", "y_flc")


@dataclass
class Slave:
    """An instantiated FMU with its value references by name and a message log."""

    unzipdir: str
    md: object
    name: str = "instance"
    messages: list[tuple[int, str, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(callbacks=self.callbacks)

    def _log(self, env, instance, status, category, message) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def set(self, **values) -> None:
        for name, value in values.items():
            kind = self.types[name]
            if kind == "Real":
                self.fmu.setReal([self.vr[name]], [float(value)])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def get(self, *names):
        return [self.fmu.getReal([self.vr[n]])[0] for n in names]

    def free(self) -> None:
        self.fmu.freeInstance()


def step_controller(unzipdir, md, steps, stop, z_ref, z, params=None, start=0.0, outputs=CONTROLLER_OUTPUTS,
                    before_step=None):
    """Step j is fmi2DoStep(*steps[j]) = (t_j, H_j), with z_ref[j], z[j] set just before it (and
    the first ones in initialisation mode); the experiment runs from start to stop. Optional
    before_step(slave, j) runs before the inputs of step j are set. Returns the outputs after
    exitInitializationMode (a dict), those after each step (an array, a row per step, columns
    as `outputs`) and the FMU's messages."""
    s = Slave(str(unzipdir), md)
    try:
        s.set(**(params or {}))
        s.fmu.setupExperiment(startTime=start, stopTime=stop)
        s.fmu.enterInitializationMode()
        s.set(z_ref=z_ref[0], z=z[0])
        s.fmu.exitInitializationMode()
        vrs = [s.vr[o] for o in outputs]
        initial = dict(zip(outputs, s.fmu.getReal(vrs), strict=True))
        rec = np.empty((len(steps), len(outputs)))
        in_vr = [s.vr["z_ref"], s.vr["z"]]
        for j, (t, H) in enumerate(steps):
            if before_step:
                before_step(s, j)
            s.fmu.setReal(in_vr, [z_ref[j], z[j]])
            s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            rec[j] = s.fmu.getReal(vrs)
        return initial, rec, list(s.messages)
    finally:
        s.free()


def run_controller(unzipdir, md, z_ref, z, h=0.01, start=0.0, stop=None, params=None,
                   outputs=CONTROLLER_OUTPUTS):
    """Sample n sees z_ref[n], z[n] at t_n = start + n h; returns {name: array}, entry n being
    the outputs after fmi2DoStep(t_n, h), i.e. the command for [t_n, t_n + h]. Also returns
    the outputs after exitInitializationMode under the key 'initial'."""
    z_ref = np.broadcast_to(np.asarray(z_ref, float), np.shape(z))
    z = np.asarray(z, float)
    n = len(z)
    stop = start + n * h if stop is None else stop
    steps = [(start + i * h, h) for i in range(n)]
    initial, rec, messages = step_controller(unzipdir, md, steps, stop, z_ref, z, params={"h": h, **(params or {})},
                                             start=start, outputs=outputs)
    result = {"initial": initial}
    for j, name in enumerate(outputs):
        result[name] = rec[:, j]
    result["t"] = start + h * np.arange(n)
    result["messages"] = messages
    return result


PLANT_OUTPUTS = ("w", "q", "theta", "theta_deg", "z", "d", "d_wave", "d_strong", "u_applied")


def run_plant(unzipdir, md, u, h, strong=0.0, params=None, outputs=PLANT_OUTPUTS, start=0.0):
    """Step the plant with u[n] (and strong[n]) held over [t_n, t_n + h]; entry n of each
    returned array is the output at t_n (entry 0: after initialisation)."""
    u = np.asarray(u, float)
    strong = np.broadcast_to(np.asarray(strong, float), u.shape)
    n = len(u)
    s = Slave(str(unzipdir), md)
    try:
        s.set(**(params or {}))
        s.fmu.setupExperiment(startTime=start)
        s.fmu.enterInitializationMode()
        s.set(u=u[0], strong=strong[0])
        s.fmu.exitInitializationMode()
        vrs = [s.vr[o] for o in outputs]
        in_vr = [s.vr["u"], s.vr["strong"]]
        rec = np.empty((n + 1, len(outputs)))
        rec[0] = s.fmu.getReal(vrs)
        for i in range(n):
            s.fmu.setReal(in_vr, [u[i], strong[i]])
            s.fmu.doStep(currentCommunicationPoint=start + i * h, communicationStepSize=h)
            rec[i + 1] = s.fmu.getReal(vrs)
        result = {name: rec[:, j] for j, name in enumerate(outputs)}
        result["t"] = start + h * np.arange(n + 1)
        return result
    finally:
        s.free()


def refused(s, call, *words):
    """call() must raise an error status (fmi2Error / fmi3Error) and log a message containing
    every word; s.messages holds (status, category, message) of the FMU's log."""
    before = len(s.messages)
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == 3
    text = " | ".join(m for status, _, m in s.messages[before:] if status == 3)
    for w in words:
        assert w in text, (w, text)
    return text


def run_mission(unzipdir, md, n, h, params=None, start=0.0):
    """Step the mission source n times by h; entry k of each returned array is the output at
    t_k = start + k h (entry 0: after initialisation)."""
    s = Slave(str(unzipdir), md)
    try:
        s.set(**(params or {}))
        s.fmu.setupExperiment(startTime=start)
        s.fmu.enterInitializationMode()
        s.fmu.exitInitializationMode()
        vrs = [s.vr["z_ref"], s.vr["strong"]]
        rec = np.empty((n + 1, 2))
        rec[0] = s.fmu.getReal(vrs)
        for i in range(n):
            s.fmu.doStep(currentCommunicationPoint=start + i * h, communicationStepSize=h)
            rec[i + 1] = s.fmu.getReal(vrs)
        return {"z_ref": rec[:, 0], "strong": rec[:, 1], "t": start + h * np.arange(n + 1)}
    finally:
        s.free()


def run_main(main, args, cwd=None) -> subprocess.CompletedProcess:
    """A command's main(argv) in this process (no interpreter start-up per call), as
    subprocess.run would report it: returncode, stdout, stderr. An exception that escapes main
    is a failure of the test, which is the point: commands report errors, they do not raise."""
    import contextlib
    import io
    import os

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def cli_refused(done: subprocess.CompletedProcess, *words: str) -> None:
    """A command refused its input as commands should: exit status 2, no traceback, and every
    word of the expected message on stderr."""
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr, done.stderr
    for w in words:
        assert w in done.stderr, (w, done.stderr)
