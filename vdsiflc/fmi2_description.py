"""FMI 2.0 modelDescription.xml from a `ModelDeclaration`."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from vdsiflc import __version__
from vdsiflc.fmu_declaration import ModelDeclaration, Variable

# SI base-unit exponents (and factor) of the units the declarations use, for UnitDefinitions.
_BASE_UNITS: dict[str, dict[str, str]] = {
    "m": {"m": "1"},
    "s": {"s": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "deg": {"rad": "1", "factor": repr(math.pi / 180)},
    "%": {"factor": "0.01"},
    "m2/s": {"m": "2", "s": "-1"},
}


# Display units: (unit, display unit) -> factor, display value = factor * value (FMI 2.0, 2.2.2).
DISPLAY_UNITS: dict[tuple[str, str], float] = {("rad", "deg"): 180 / math.pi}


def _number(value: float | int | bool, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Integer":
        return str(int(value))
    return repr(float(value))  # always finite: the declaration refuses infinities


def _scalar_variable(parent: ET.Element, vr: int, v: Variable) -> None:
    attrs = {
        "name": v.name,
        "valueReference": str(vr),
        "description": v.description,
        "causality": v.causality,
        "variability": v.variability,
    }
    if v.causality == "output":
        attrs["initial"] = "calculated"
    sv = ET.SubElement(parent, "ScalarVariable", attrs)
    type_attrs: dict[str, str] = {}
    if v.start is not None:
        type_attrs["start"] = _number(v.start, v.type)
    if v.min is not None:
        type_attrs["min"] = _number(v.min, v.type)
    if v.max is not None:
        type_attrs["max"] = _number(v.max, v.type)
    if v.unit:
        type_attrs["unit"] = v.unit
    if v.display_unit:
        type_attrs["displayUnit"] = v.display_unit
    ET.SubElement(sv, v.type, type_attrs)


def model_description_xml(decl: ModelDeclaration, source_files: list[str]) -> bytes:
    """The modelDescription.xml of `decl`, listing `source_files` (names inside sources/)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": decl.model_name,
        "guid": decl.guid,
        "description": decl.description,
        "version": decl.version,
        "generationTool": f"vdsiflc builder {__version__}",
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": decl.model_identifier,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true" if decl.can_handle_variable_step else "false",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    })
    files = ET.SubElement(cs, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", {"name": name})

    units = ET.SubElement(root, "UnitDefinitions")
    for unit in decl.unit_names:
        if unit not in _BASE_UNITS:
            raise ValueError(f"{decl.model_identifier}: unit {unit!r} has no base-unit definition")
        u = ET.SubElement(units, "Unit", {"name": unit})
        ET.SubElement(u, "BaseUnit", _BASE_UNITS[unit])
        for display in sorted({v.display_unit for v in decl.variables if v.unit == unit and v.display_unit}):
            if (unit, display) not in DISPLAY_UNITS:
                raise ValueError(f"{decl.model_identifier}: no factor from {unit!r} to display unit {display!r}")
            ET.SubElement(u, "DisplayUnit", {"name": display, "factor": repr(DISPLAY_UNITS[unit, display])})

    cats = ET.SubElement(root, "LogCategories")
    for name, text in decl.log_categories:
        ET.SubElement(cats, "Category", {"name": name, "description": text})

    ET.SubElement(root, "DefaultExperiment", {
        "startTime": "0.0",
        "stopTime": repr(float(decl.default_stop)),
        "stepSize": repr(float(decl.default_step)),
    })

    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(decl.variables):
        _scalar_variable(mv, vr, v)

    # ModelStructure indices are 1-based positions in ModelVariables. Outputs are sampled
    # values held between communication points: after fmi2DoStep they depend on no input at
    # the same instant (no direct feedthrough), so their dependency list is empty. At
    # initialisation they are computed from inputs and parameters: all knowns (no attribute).
    ms = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(ms, "Outputs")
    initial = ET.SubElement(ms, "InitialUnknowns")
    for index, v in enumerate(decl.variables, start=1):
        if v.causality == "output":
            ET.SubElement(outputs, "Unknown", {"index": str(index), "dependencies": ""})
            ET.SubElement(initial, "Unknown", {"index": str(index)})

    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
