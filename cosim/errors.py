"""What can stop a run, by kind (as libcosim's errc names its errors), and the error that says so."""

from __future__ import annotations

import enum

from cosim.base.refusal import Refusal


class Errc(enum.Enum):
    """The kind of a CosimError: what a caller can act on without reading the message."""

    INSTANTIATION = "instantiation"  # the FMU could not be instantiated
    MODEL_ERROR = "model error"  # an FMI function returned Error or Fatal (the FMU's log says why)
    TERMINATED = "terminated"  # the FMU asked to end the simulation before the stop time
    NONFINITE = "non-finite value"  # NaN or inf crossed a connection (or left a manipulator)


class CosimError(Refusal, RuntimeError):
    """A run stopped: its kind, the component, the FMI function (None where no FMI call failed,
    as for a non-finite value), the variable concerned (a connection's input), the simulation
    time and the FMU's own last log lines; `partial`, the rows up to there (set by the run)."""

    partial: object = None  # numpy's structured array of the rows a run completed

    def __init__(self, message: str, component: str | None = None, function: str | None = None,
                 time: float | None = None, log: list[str] | None = None, kind: Errc = Errc.MODEL_ERROR,
                 variable: str | None = None):
        self.kind, self.component, self.function, self.time = kind, component, function, time
        self.variable, self.log = variable, list(log or [])
        text = message
        if self.log:
            text += "\n  FMU log:\n    " + "\n    ".join(self.log)
        super().__init__(text)
