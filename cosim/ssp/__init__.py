"""SSP 1.0 and 2.0 files: system structure (.ssd), parameter values (.ssv) and .ssp archives.

Parsed with lxml (what fmpy itself uses) and validated against the schemas of the file's root
`version`: "1.0" (and the 1.x they accept) against the SSP 1.0 schemas that fmpy ships, "2.0"
against the SSP 2.0 schemas shipped in cosim/ssp/schema/2.0 (modelica/ssp-standard, tag v2.0);
any other version is refused. So a file another SSP tool wrote (OMSimulator, libcosim, the SSP
examples) reads the same, and a file we write is one they accept. Supported in both versions:
one System with Components of type application/x-fmu-sharedlibrary, system-level input
connectors, Connections, and ParameterBindings (an external .ssv via `source`, or inline
ParameterValues) on components and on the system (there, names are 'component.parameter', as
OMSimulator writes them). Connector and parameter types map onto cosim's kinds: Real, Float64,
Float32 -> Real; Integer, Int8 to UInt64 -> Integer (each value inside its type's range);
Boolean. SSP 2.0's MetaData and Signature elements are read past (they do not change the
meaning). Anything else that would change the meaning is reported as unsupported rather than
ignored: transformations, parameter mappings, nested systems, system outputs or parameters,
String, Enumeration, Binary and Clock values or connectors (where cosim uses them), and, new
in 2.0, array connectors and parameters (ssc:Dimension, startIndices/endIndices), clocked
connectors and components without a source (an architecture placeholder). A system file is its
own world: every path it names (FMUs, parameter files) lies inside its archive or its folder
(cosim.base.archives), and an archive is unpacked only as far as the system uses it.

Written as SSP 1.0 by default (the bytes of earlier versions, for the peers that read 1.0 only);
with ssp_version="2.0" every root says version="2.0" and the types are FMI 3.0's names
(Float64, Int32, Boolean; an Integer outside int32 is refused). The DefaultExperiment gives the
start and stop time; the fixed communication step is read from the vendor annotations that the
fixed-step masters use (and `write_ssd` writes both): libcosim's `osp:FixedStepAlgorithm
baseStepSize` in the DefaultExperiment and OMSimulator's `oms:FixedStepMaster stepSize` on the
system. An .ssp archive (`read_ssp`, `write_ssp`) is a zip of SystemStructure.ssd and
resources/ (the FMUs and one .ssv per component).
"""

from cosim.ssp.archive import read_ssp, read_system, write_ssp
from cosim.ssp.common import FILE_PROBLEM, NS, OMS, OMS_NS, OSP, OSP_NS, PARAMETER_PROBLEM, SSD_NAME
from cosim.ssp.ssd import read_ssd
from cosim.ssp.ssd_writer import ssd_xml, write_ssd
from cosim.ssp.ssv import read_ssv, ssv_xml, write_ssv

__all__ = ["FILE_PROBLEM", "NS", "OMS", "OMS_NS", "OSP", "OSP_NS", "PARAMETER_PROBLEM", "SSD_NAME", "read_ssd",
           "read_ssp", "read_ssv", "read_system", "ssd_xml", "ssv_xml", "write_ssd", "write_ssp", "write_ssv"]
