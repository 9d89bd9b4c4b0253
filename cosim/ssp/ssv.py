"""SSP parameter values (.ssv): read, as one element of an .ssd, and written."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import NoReturn

from lxml import etree

from cosim.base.number_text import NumberTextError, parse_number
from cosim.base.refusal import Refusal
from cosim.ssp.common import (
    INTEGER_RANGES,
    KINDS,
    NS,
    PARAMETER_PROBLEM,
    TAKEN,
    WRITTEN_TYPES,
    parse,
    type_element,
    written_version,
)
from cosim.system import SystemDescriptionError

_FLOAT32_MAX = 3.4028234663852886e38
GENERATOR = "cosim"  # every parameter set cosim writes says so (SSP's generationTool)
MAX_RECOGNISED = 16 * 2**20  # bytes: a larger file is not one of our parameter sets
_XML_BLANKS = re.compile(r"[ \t\n\r]+")  # what separates the items of an xs:list


def _refuse(where: str, why: str) -> NoReturn:
    raise SystemDescriptionError([f"{where}: {why}"], PARAMETER_PROBLEM)


def _value(type_: str, text: str | None, where: str) -> float | int | bool:
    """An .ssv value attribute of SSP type type_ in its cosim kind, by cosim.base.number_text' grammar
    (no underscores, ASCII digits, finite), as the SSP schema's xs:double, xs:int and
    xs:boolean write them; an integer inside its type's range (UInt8: 0 to 255, ...)."""
    items = _XML_BLANKS.split((text or "").strip(" \t\n\r"))
    if len(items) > 1:
        _refuse(where, f"{text!r} is an array value ({len(items)} elements): array parameters are not supported")
    if type_ == "Boolean":
        if text not in ("true", "false", "1", "0"):
            _refuse(where, f"{text!r} is not a valid Boolean (true, false, 1, 0)")
        return text in ("true", "1")
    try:
        value = parse_number(text or "")
    except NumberTextError as exc:
        raise SystemDescriptionError([f"{where}: {exc}"], PARAMETER_PROBLEM) from None
    if KINDS[type_] == "Integer":
        if not isinstance(value, int):
            _refuse(where, f"{text!r} is not a valid {type_}")
        lo, hi = INTEGER_RANGES[type_]
        if not lo <= value <= hi:
            _refuse(where, f"{text!r} is outside the range of a{'n' if type_[0] == 'I' else ''} {type_} [{lo}, {hi}]")
        return value
    if type_ == "Float32" and abs(value) > _FLOAT32_MAX:
        _refuse(where, f"{text!r} is outside the range of a Float32")
    return float(value)


def parameter_set(element: etree._Element, where: str) -> dict[str, float | int | bool]:
    """The values of a ParameterSet (a file's root or inline in an .ssd), by name."""
    values: dict[str, float | int | bool] = {}
    for p in element.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        if name in values:
            _refuse(where, f"parameter {name} is given twice")
        typed = type_element(p, "ssv")
        if typed is None:
            _refuse(where, f"parameter {name} has no Real, Integer or Boolean value")
        type_ = etree.QName(typed).localname
        if type_ not in KINDS:
            _refuse(where, f"parameter {name} is of type {type_}: cosim takes {TAKEN} values only")
        if p.find("ssc:Dimension", NS) is not None:
            _refuse(where, f"parameter {name} is an array (ssc:Dimension): array parameters are not supported")
        values[name] = _value(type_, typed.get("value"), f"{where}: parameter {name}")
    return values


def written_here(path: str | Path) -> bool:
    """Whether path is a parameter set that cosim wrote (its generationTool says so): the file
    rule's test before an .ssv is replaced (cosim.base.output_file)."""
    try:
        if Path(path).stat().st_size > MAX_RECOGNISED:
            return False
        root = etree.parse(str(path)).getroot()
    except (OSError, etree.XMLSyntaxError):
        return False
    return root.tag == f"{{{NS['ssv']}}}ParameterSet" and root.get("generationTool") == GENERATOR


def stamped(path: str | Path) -> bytes:
    """The bytes of an .ssv with cosim as its generationTool (a copy that written_here knows,
    also of a file written before the attribute was)."""
    tree = etree.parse(str(path))
    tree.getroot().set("generationTool", GENERATOR)
    return etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def read_ssv(path: str | Path, validate: bool = True) -> dict[str, float | int | bool]:
    """The parameter values of an SSP 1.0 or 2.0 parameter-value file, by name."""
    path = Path(path)
    return parameter_set(parse(path, "SystemStructureParameterValues.xsd", validate, PARAMETER_PROBLEM), str(path))


def write_ssv(path: str | Path, values: dict[str, float | int | bool], name: str = "parameters",
              description: str | None = None, *, ssp_version: str = "1.0") -> Path:
    """Write values as an SSP parameter set: bool -> Boolean, int -> Integer (SSP 2.0: Int32,
    ValueError outside its range), else Real (SSP 2.0: Float64)."""
    path = Path(path)
    path.write_bytes(ssv_xml(values, name, description, ssp_version=ssp_version))
    return path


def ssv_xml(values: dict[str, float | int | bool], name: str, description: str | None = None, *,
            ssp_version: str = "1.0", type_names: str | None = None) -> bytes:
    """type_names: the version whose type names are written, if not ssp_version's."""
    written_version(ssp_version)
    types = WRITTEN_TYPES[written_version(type_names or ssp_version)]
    root = etree.Element(f"{{{NS['ssv']}}}ParameterSet", nsmap={"ssv": NS["ssv"]}, version=ssp_version, name=name,
                         generationTool=GENERATOR)
    if description:
        root.set("description", description)
    params = etree.SubElement(root, f"{{{NS['ssv']}}}Parameters")
    for key, value in values.items():
        p = etree.SubElement(params, f"{{{NS['ssv']}}}Parameter", name=key)
        if isinstance(value, bool):
            etree.SubElement(p, f"{{{NS['ssv']}}}{types['Boolean']}", value="true" if value else "false")
        elif isinstance(value, int):
            lo, hi = INTEGER_RANGES[types["Integer"]]
            if ssp_version != "1.0" and not lo <= value <= hi:
                raise Refusal(f"parameter {key} = {value} is outside the range of an {types['Integer']}")
            etree.SubElement(p, f"{{{NS['ssv']}}}{types['Integer']}", value=str(value))
        else:
            if not math.isfinite(float(value)):
                raise Refusal(f"parameter {key} = {value} is not finite")
            etree.SubElement(p, f"{{{NS['ssv']}}}{types['Real']}", value=repr(float(value)))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def parameter_set_element(values: dict, name: str, ssp_version: str = "1.0",
                          type_names: str | None = None) -> etree._Element:
    wrapper = etree.Element(f"{{{NS['ssd']}}}ParameterValues")
    wrapper.append(etree.fromstring(ssv_xml(values, name, ssp_version=ssp_version, type_names=type_names)))
    return wrapper
