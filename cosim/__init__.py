"""cosim: a fixed-step co-simulation master for FMI 2.0 and 3.0 co-simulation FMUs (docs/design.md).

    system = cosim.read_system("loop.ssp")          # or cosim.System() built in Python
    result = cosim.simulate(system, 10.0, 0.01)      # a numpy structured array with 'time'

The names below are imported when first used, so that the layer beneath the master
(`cosim.base`: files, folders, numbers, the command line's runner, used by the FMU build chain
too) loads without it.
"""

from __future__ import annotations

import importlib

_HOMES = {"CosimError": "cosim.errors", "Errc": "cosim.errors", "Simulation": "cosim.simulation",
          "simulate": "cosim.simulation", "Timeline": "cosim.timeline", "Experiment": "cosim.system",
          "System": "cosim.system", "SystemDescriptionError": "cosim.system",
          **dict.fromkeys(("read_ssd", "read_ssp", "read_ssv", "read_system", "write_ssd", "write_ssp", "write_ssv"),
                          "cosim.ssp")}
__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        value = getattr(importlib.import_module(_HOMES[name]), name)
        globals()[name] = value  # once
        return value
    raise AttributeError(f"module 'cosim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
