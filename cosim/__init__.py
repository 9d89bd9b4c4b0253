"""cosim: a fixed-step co-simulation master for FMI 2.0 and 3.0 co-simulation FMUs (docs/design.md).

    system = cosim.read_system("loop.ssp")          # or cosim.System() built in Python
    result = cosim.simulate(system, 10.0, 0.01)      # a numpy structured array with 'time'
"""

from cosim.errors import CosimError, Errc
from cosim.simulation import Simulation, simulate
from cosim.signals import Timeline
from cosim.ssp import read_ssd, read_ssp, read_ssv, read_system, write_ssd, write_ssp, write_ssv
from cosim.system import Experiment, System, SystemDescriptionError

__all__ = ["CosimError", "Errc", "Experiment", "Simulation", "System", "SystemDescriptionError", "Timeline", "read_ssd",
           "read_ssp", "read_ssv", "read_system", "simulate", "write_ssd", "write_ssp", "write_ssv"]
