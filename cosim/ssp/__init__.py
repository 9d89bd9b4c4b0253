"""SSP 1.0 files: system structure (.ssd), parameter values (.ssv) and .ssp archives.

Parsed with lxml (what fmpy itself uses) and validated against the SSP 1.0 schemas that
fmpy ships, so a file another SSP tool wrote (OMSimulator, the SSP examples) reads the same,
and a file we write is one they accept. Supported: one System with Components of type
application/x-fmu-sharedlibrary, system-level input connectors, Connections, and
ParameterBindings (an external .ssv via `source`, or inline ParameterValues) on components
and on the system (there, names are 'component.parameter', as OMSimulator writes them).
Anything else that would change the meaning (transformations, nested systems, system outputs
or parameters) is reported as unsupported rather than ignored. A system file is its own world:
every path it names (FMUs, parameter files) lies inside its archive or its folder
(cosim.archives), and an archive is unpacked only as far as the system uses it.

The DefaultExperiment gives the start and stop time; the fixed communication step is read
from the vendor annotations that the fixed-step masters use (and `write_ssd` writes both):
libcosim's `osp:FixedStepAlgorithm baseStepSize` in the DefaultExperiment and OMSimulator's
`oms:FixedStepMaster stepSize` on the system. An .ssp archive (`read_ssp`, `write_ssp`) is a
zip of SystemStructure.ssd and resources/ (the FMUs and one .ssv per component).
"""

from cosim.ssp.archive import read_ssp, read_system, write_ssp
from cosim.ssp.common import FILE_PROBLEM, NS, OMS, OMS_NS, OSP, OSP_NS, PARAMETER_PROBLEM, SSD_NAME
from cosim.ssp.ssd import read_ssd, write_ssd
from cosim.ssp.ssv import read_ssv, write_ssv

__all__ = ["FILE_PROBLEM", "NS", "OMS", "OMS_NS", "OSP", "OSP_NS", "PARAMETER_PROBLEM", "SSD_NAME", "read_ssd",
           "read_ssp", "read_ssv", "read_system", "write_ssd", "write_ssp", "write_ssv"]
