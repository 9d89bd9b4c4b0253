"""FMI 2.0 modelDescription.xml from a `ModelDeclaration`."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from vdsiflc._version import __version__
from vdsiflc.fmu.declaration import ModelDeclaration, Variable
from vdsiflc.fmu.xml_common import default_experiment, log_categories, number, serialise, unit_definitions


def _scalar_variable(parent: ET.Element, vr: int, v: Variable, derivative_of: int | None = None) -> None:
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
    if derivative_of is not None:  # Model Exchange: the 1-based index of the state it is the derivative of
        type_attrs["derivative"] = str(derivative_of)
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


def _model_exchange(root: ET.Element, decl: ModelDeclaration, source_files: list[str]) -> None:
    """The ModelExchange element of a model with continuous states (before CoSimulation)."""
    if not decl.model_exchange:
        return
    _interface(root, "ModelExchange", decl, source_files, {"completedIntegratorStepNotNeeded": "true"})


def _interface(root: ET.Element, tag: str, decl: ModelDeclaration, source_files: list[str], own: dict) -> None:
    """A ModelExchange or CoSimulation element: its own attributes (`own`) between the two that
    lead and the capabilities both interfaces share, then the SourceFiles."""
    element = ET.SubElement(root, tag, {
        "modelIdentifier": decl.model_identifier,
        "needsExecutionTool": "false",
        **own,
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    })
    files = ET.SubElement(element, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", {"name": name})


def _model_structure(root: ET.Element, decl: ModelDeclaration, index_of: dict[str, int],
                     derivative_of: dict[int, int]) -> None:
    """ModelStructure, by 1-based positions in ModelVariables. Co-simulation only: the outputs
    are sampled values held between communication points, after fmi2DoStep they depend on no
    input at the same instant (no direct feedthrough), so their dependency list is empty. With
    Model Exchange an output depends on the states and on the inputs it is declared to follow at
    once (decl.feedthrough). At initialisation every unknown is computed from inputs and
    parameters: all knowns (no attribute)."""
    ms = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(ms, "Outputs")
    states = sorted(index_of[x] for x, _ in decl.states)
    through = dict(decl.feedthrough)
    for index, v in enumerate(decl.variables, start=1):
        if v.causality == "output":
            deps = sorted({*states, *(index_of[i] for i in through.get(v.name, ()))})
            ET.SubElement(outputs, "Unknown", {"index": str(index), "dependencies": " ".join(map(str, deps))})
    if decl.model_exchange:
        derivatives = ET.SubElement(ms, "Derivatives")
        for index in sorted(derivative_of):
            ET.SubElement(derivatives, "Unknown", {"index": str(index)})
    initial = ET.SubElement(ms, "InitialUnknowns")
    for index, v in enumerate(decl.variables, start=1):
        if v.causality == "output" or (v.causality == "local" and (index in derivative_of or index in states)):
            ET.SubElement(initial, "Unknown", {"index": str(index)})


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
    _model_exchange(root, decl, source_files)
    _interface(root, "CoSimulation", decl, source_files, {
        "canHandleVariableCommunicationStepSize": "true" if decl.can_handle_variable_step else "false",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
    })

    unit_definitions(root, decl)
    log_categories(root, decl)
    default_experiment(root, decl)

    mv = ET.SubElement(root, "ModelVariables")
    index_of = {v.name: i for i, v in enumerate(decl.variables, start=1)}
    derivative_of = {index_of[d]: index_of[x] for x, d in decl.states}
    for vr, v in enumerate(decl.variables):
        _scalar_variable(mv, vr, v, derivative_of.get(vr + 1))

    _model_structure(root, decl, index_of, derivative_of)
    return serialise(root)
