"""FMI 2.0 modelDescription.xml from a `ModelDeclaration`."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from vdsiflc._version import __version__
from vdsiflc.fmu.declaration import ModelDeclaration, Variable
from vdsiflc.fmu.xml_common import default_experiment, log_categories, number, serialise, unit_definitions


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
        type_attrs["start"] = number(v.start, v.type)
    if v.min is not None:
        type_attrs["min"] = number(v.min, v.type)
    if v.max is not None:
        type_attrs["max"] = number(v.max, v.type)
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

    unit_definitions(root, decl)
    log_categories(root, decl)
    default_experiment(root, decl)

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

    return serialise(root)
