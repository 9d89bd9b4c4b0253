"""What the FMI 2.0 and FMI 3.0 model descriptions share: units with their SI base units and
display units, number formatting, log categories and the default experiment."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from vdsiflc.fmu.declaration import ModelDeclaration

# SI base-unit exponents (and factor) of the units the declarations use, for UnitDefinitions.
BASE_UNITS: dict[str, dict[str, str]] = {
    "m": {"m": "1"},
    "s": {"s": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "deg": {"rad": "1", "factor": repr(math.pi / 180)},
    "%": {"factor": "0.01"},
    "m2/s": {"m": "2", "s": "-1"},
}

# Display units: (unit, display unit) -> factor, display value = factor * value (FMI 2.0
# section 2.2.2; FMI 3.0 section 2.4.3, the same attribute).
DISPLAY_UNITS: dict[tuple[str, str], float] = {("rad", "deg"): 180 / math.pi}


def number(value: float | int | bool, type_: str) -> str:
    """A value as FMI writes it; type_ is the declaration's Real, Integer or Boolean."""
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Integer":
        return str(int(value))
    return repr(float(value))  # always finite: the declaration refuses infinities


def unit_definitions(root: ET.Element, decl: ModelDeclaration) -> None:
    units = ET.SubElement(root, "UnitDefinitions")
    for unit in decl.unit_names:
        if unit not in BASE_UNITS:
            raise ValueError(f"{decl.model_identifier}: unit {unit!r} has no base-unit definition")
        u = ET.SubElement(units, "Unit", {"name": unit})
        ET.SubElement(u, "BaseUnit", BASE_UNITS[unit])
        for display in sorted({v.display_unit for v in decl.variables if v.unit == unit and v.display_unit}):
            if (unit, display) not in DISPLAY_UNITS:
                raise ValueError(f"{decl.model_identifier}: no factor from {unit!r} to display unit {display!r}")
            ET.SubElement(u, "DisplayUnit", {"name": display, "factor": repr(DISPLAY_UNITS[unit, display])})


def log_categories(root: ET.Element, decl: ModelDeclaration) -> None:
    cats = ET.SubElement(root, "LogCategories")
    for name, text in decl.log_categories:
        ET.SubElement(cats, "Category", {"name": name, "description": text})


def default_experiment(root: ET.Element, decl: ModelDeclaration) -> None:
    ET.SubElement(root, "DefaultExperiment", {
        "startTime": "0.0",
        "stopTime": repr(float(decl.default_stop)),
        "stepSize": repr(float(decl.default_step)),
    })


def serialise(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
