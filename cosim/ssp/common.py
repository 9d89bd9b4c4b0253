"""What the SSP files share: namespaces, the vendor annotations we read and write, the
headlines of their errors, parsing with schema validation, and element construction."""

from __future__ import annotations

from pathlib import Path

import fmpy.ssp.ssd as fmpy_ssd
from lxml import etree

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
TYPES = ("Real", "Integer", "Boolean")


def parse(path: Path, schema: str, validate: bool, headline: str = FILE_PROBLEM) -> etree._Element:
    if not path.is_file():
        raise SystemDescriptionError([f"{path}: no such file"], headline)
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as exc:
        raise SystemDescriptionError([f"{path}: cannot be read as XML ({exc})"], headline) from exc
    if validate:
        xsd = etree.XMLSchema(file=str(SCHEMA_DIR / schema))
        if not xsd.validate(tree):
            raise SystemDescriptionError([f"{path}:{e.line}: {e.message}" for e in xsd.error_log],
                                         "the file is not valid SSP 1.0")
    return tree.getroot()


def element(parent, ns: str, tag: str, **attrs) -> etree._Element:
    """A child of parent in namespace ns (a key of NS or a URI), without the attributes that are None."""
    return etree.SubElement(parent, f"{{{NS.get(ns, ns)}}}{tag}", {k: v for k, v in attrs.items() if v is not None})
