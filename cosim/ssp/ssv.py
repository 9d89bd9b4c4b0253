"""SSP parameter values (.ssv): read, as one element of an .ssd, and written."""

from __future__ import annotations

import math
from pathlib import Path

from lxml import etree

from cosim.numbers import NumberTextError, parse_number
from cosim.ssp.common import NS, PARAMETER_PROBLEM, TYPES, parse
from cosim.system import SystemDescriptionError


def _value(type_: str, text: str | None, where: str) -> float | int | bool:
    """An .ssv value attribute in its type, by cosim.numbers' grammar (no underscores, ASCII
    digits, finite), as the SSP schema's xs:double, xs:int and xs:boolean write them."""
    if type_ == "Boolean":
        if text not in ("true", "false", "1", "0"):
            raise SystemDescriptionError([f"{where}: {text!r} is not a valid Boolean (true, false, 1, 0)"],
                                         PARAMETER_PROBLEM)
        return text in ("true", "1")
    try:
        value = parse_number(text or "")
    except NumberTextError as exc:
        raise SystemDescriptionError([f"{where}: {exc}"], PARAMETER_PROBLEM) from None
    if type_ == "Integer" and not isinstance(value, int):
        raise SystemDescriptionError([f"{where}: {text!r} is not a valid Integer"], PARAMETER_PROBLEM)
    return float(value) if type_ == "Real" else value


def parameter_set(element: etree._Element, where: str) -> dict[str, float | int | bool]:
    values: dict[str, float | int | bool] = {}
    for p in element.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        if name in values:
            raise SystemDescriptionError([f"{where}: parameter {name} is given twice"], PARAMETER_PROBLEM)
        for type_ in TYPES:
            typed = p.find(f"ssv:{type_}", NS)
            if typed is not None:
                values[name] = _value(type_, typed.get("value"), f"{where}: parameter {name}")
                break
        else:
            raise SystemDescriptionError([f"{where}: parameter {name} has no Real, Integer or Boolean value"],
                                         PARAMETER_PROBLEM)
    return values


def read_ssv(path: str | Path, validate: bool = True) -> dict[str, float | int | bool]:
    """The parameter values of an SSP parameter-value file, by name."""
    path = Path(path)
    return parameter_set(parse(path, "SystemStructureParameterValues.xsd", validate, PARAMETER_PROBLEM), str(path))


def write_ssv(path: str | Path, values: dict[str, float | int | bool], name: str = "parameters",
              description: str | None = None) -> Path:
    """Write values as an SSP 1.0 parameter set (bool -> Boolean, int -> Integer, else Real)."""
    path = Path(path)
    path.write_bytes(ssv_xml(values, name, description))
    return path


def ssv_xml(values: dict[str, float | int | bool], name: str, description: str | None = None) -> bytes:
    root = etree.Element(f"{{{NS['ssv']}}}ParameterSet", nsmap={"ssv": NS["ssv"]}, version="1.0", name=name)
    if description:
        root.set("description", description)
    params = etree.SubElement(root, f"{{{NS['ssv']}}}Parameters")
    for key, value in values.items():
        p = etree.SubElement(params, f"{{{NS['ssv']}}}Parameter", name=key)
        if isinstance(value, bool):
            etree.SubElement(p, f"{{{NS['ssv']}}}Boolean", value="true" if value else "false")
        elif isinstance(value, int):
            etree.SubElement(p, f"{{{NS['ssv']}}}Integer", value=str(value))
        else:
            if not math.isfinite(float(value)):
                raise ValueError(f"parameter {key} = {value} is not finite")
            etree.SubElement(p, f"{{{NS['ssv']}}}Real", value=repr(float(value)))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def parameter_set_element(values: dict, name: str) -> etree._Element:
    wrapper = etree.Element(f"{{{NS['ssd']}}}ParameterValues")
    wrapper.append(etree.fromstring(ssv_xml(values, name)))
    return wrapper

