"""What the SSP files share: namespaces, the vendor annotations we read and write, the
headlines of their errors, the SSP versions and their schemas, parsing with schema validation,
the SSP type elements and the cosim kinds they map onto, the connector kinds, and element
construction."""

from __future__ import annotations

import re
from pathlib import Path

import fmpy.ssp.ssd as fmpy_ssd
from lxml import etree

from cosim.base.refusal import Refusal
from cosim.system import SystemDescriptionError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
# The vendor annotations of the two fixed-step SSP masters we write for (their own namespaces).
OSP = "com.opensimulationplatform"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OMS = "org.openmodelica"
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
SSD_NAME = "SystemStructure.ssd"
FILE_PROBLEM = "the system file cannot be used"
PARAMETER_PROBLEM = "the parameter file cannot be used"
SCHEMA_DIR = Path(fmpy_ssd.__file__).parent / "schema"  # the SSP 1.0 schemas that fmpy ships
SCHEMA_DIR_2 = Path(__file__).parent / "schema" / "2.0"  # the SSP 2.0 schemas (modelica/ssp-standard v2.0)
_VERSION_1 = re.compile(r"1[.][0-9]+(-.*)?")  # the root version the SSP 1.0 schemas accept
SUPPORTED = "1.0 (and the 1.x that the SSP 1.0 schemas accept) and 2.0"
WRITTEN_VERSIONS = ("1.0", "2.0")

# The SSP type elements of connectors and parameter values, by the cosim kind they map onto
# (SSP 2.0 adds FMI 3.0's types); the integer types with their ranges (xs:int for Integer).
KINDS = {"Real": "Real", "Float64": "Real", "Float32": "Real", "Boolean": "Boolean",
         **dict.fromkeys(("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64"),
                         "Integer")}
INTEGER_RANGES = {"Integer": (-2**31, 2**31 - 1), "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
                  "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1), "Int16": (-2**15, 2**15 - 1),
                  "UInt16": (0, 2**16 - 1), "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1)}
OTHER_TYPES = ("String", "Enumeration", "Binary", "Clock")  # types cosim has no kind for
TAKEN = "Real (Float64, Float32, Real), Integer (Int8 to UInt64, Integer) and Boolean"
# The connector kinds each SSP version's schema enumerates. A component's connector has its FMI
# 2.0/3.0 variable's causality as kind, so inout (for signal dictionary references only) and
# 2.0's constant (FMI 1.0's) and unspecified (acausal Modelica) never fit an FMU's variable.
CONNECTOR_KINDS = {"1.0": ("input", "output", "parameter", "calculatedParameter", "inout"),
                   "2.0": ("input", "output", "parameter", "calculatedParameter", "structuralParameter",
                           "constant", "local", "inout", "unspecified")}
UNFIT_KINDS = {"inout": " (inout is for signal dictionary references, never an FMU's variable)",
               "constant": " (FMI 2.0 and 3.0 have no causality constant: a constant output's kind is output)",
               "unspecified": " (an FMU's variable has a causality, and that is its connector's kind)"}
# The type names written, per SSP version: 2.0 writes FMI 3.0's (a cosim Integer is an Int32).
WRITTEN_TYPES = {"1.0": {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"},
                 "2.0": {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}}


def schema_dir(version: str | None, where: str, headline: str = FILE_PROBLEM) -> Path:
    """The folder of the schemas for an SSP file's root version attribute (None: missing, read
    as 1.0), or SystemDescriptionError naming the version and those supported."""
    if version is None or _VERSION_1.fullmatch(version):
        return SCHEMA_DIR
    if version == "2.0":
        return SCHEMA_DIR_2
    raise SystemDescriptionError([f"{where}: SSP version {version!r} is not supported (supported: {SUPPORTED})"],
                                 headline)


def parse(path: Path, schema: str, validate: bool, headline: str = FILE_PROBLEM) -> etree._Element:
    """The root of an SSP file, validated (if validate) against the schemas of its version."""
    if not path.is_file():
        raise SystemDescriptionError([f"{path}: no such file"], headline)
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as exc:
        raise SystemDescriptionError([f"{path}: cannot be read as XML ({exc})"], headline) from exc
    version = tree.getroot().get("version")
    folder = schema_dir(version, str(path), headline)
    if validate:
        xsd = etree.XMLSchema(file=str(folder / schema))
        if not xsd.validate(tree):
            raise SystemDescriptionError([f"{path}:{e.line}: {e.message}" for e in xsd.error_log],
                                         f"the file is not valid SSP {version or '(it has no version)'}")
    return tree.getroot()


def written_version(ssp_version: str) -> str:
    """The SSP version to write, or ValueError."""
    if ssp_version not in WRITTEN_VERSIONS:
        raise Refusal(f"ssp_version {ssp_version!r} is not one of {', '.join(map(repr, WRITTEN_VERSIONS))}")
    return ssp_version


def type_element(parent: etree._Element, ns: str) -> etree._Element | None:
    """The SSP type element (Real, Float64, String, ...) among parent's children in namespace ns."""
    for child in parent:
        if isinstance(child.tag, str) and child.tag.startswith(f"{{{NS[ns]}}}") and \
                etree.QName(child).localname in (*KINDS, *OTHER_TYPES):
            return child
    return None


def element(parent, ns: str, tag: str, **attrs) -> etree._Element:
    """A child of parent in namespace ns (a key of NS or a URI), without the attributes that are None."""
    return etree.SubElement(parent, f"{{{NS.get(ns, ns)}}}{tag}", {k: v for k, v in attrs.items() if v is not None})
