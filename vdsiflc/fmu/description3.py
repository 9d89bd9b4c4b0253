"""FMI 3.0 modelDescription.xml and sources/buildDescription.xml from a `ModelDeclaration`.

The same declaration as FMI 2.0's, mapped to FMI 3.0's forms: Real -> Float64, Integer ->
Int32, Boolean -> Boolean; the instantiation token instead of the GUID; ModelStructure by
value reference; the declared arrays (`ModelDeclaration.arrays`) as one variable with
Dimension elements, whose value reference is that of its first element; the independent variable `time`, with the
value reference after the declaration's last. FMI 3.0 lists the
source files in sources/buildDescription.xml instead of the model description.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from vdsiflc._version import __version__
from vdsiflc.fmu.declaration import ModelDeclaration, Variable
from vdsiflc.fmu.xml_common import default_experiment, log_categories, number, serialise, unit_definitions

FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def _variable(parent: ET.Element, vr: int, v: Variable, name: str, description: str,
              shape: tuple[int, ...] = (), starts: list = ()) -> None:
    attrs = {"name": name, "valueReference": str(vr), "description": description,
             "causality": v.causality, "variability": v.variability}
    if v.causality == "output":
        attrs["initial"] = "calculated"
    if v.unit:
        attrs["unit"] = v.unit
    if v.display_unit:
        attrs["displayUnit"] = v.display_unit
    if v.min is not None:
        attrs["min"] = number(v.min, v.type)
    if v.max is not None:
        attrs["max"] = number(v.max, v.type)
    if v.start is not None:
        attrs["start"] = " ".join(number(s, v.type) for s in starts) if shape else number(v.start, v.type)
    element = ET.SubElement(parent, FMI3_TYPES[v.type], attrs)
    for n in shape:
        ET.SubElement(element, "Dimension", {"start": str(n)})


def model_description_xml(decl: ModelDeclaration) -> bytes:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": decl.model_name,
        "instantiationToken": decl.instantiation_token,
        "description": decl.description,
        "version": decl.version,
        "generationTool": f"vdsiflc builder {__version__}",
        "variableNamingConvention": "structured",
    })
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": decl.model_identifier,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true",
        "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false",
        "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true" if decl.can_handle_variable_step else "false",
        "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false",
        "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false",
        "providesEvaluateDiscreteStates": "false",
    })
    unit_definitions(root, decl)
    log_categories(root, decl)
    default_experiment(root, decl)

    mv = ET.SubElement(root, "ModelVariables")
    # FMI 3.0 declares the independent variable; its value reference follows the declaration's.
    time = {"name": "time", "valueReference": str(len(decl.variables)), "causality": "independent",
            "variability": "continuous", "description": "simulation time"}
    if "s" in decl.unit_names:
        time["unit"] = "s"
    ET.SubElement(mv, "Float64", time)
    arrays = decl.array_layout()
    sizes = decl.fmi3_sizes()
    for vr, v in enumerate(decl.variables):
        if vr in arrays:
            name, shape, description = arrays[vr]
            members = decl.variables[vr:vr + sizes[vr]]
            _variable(mv, vr, v, name, description, shape, [m.start for m in members])
        elif sizes[vr] == 1:
            _variable(mv, vr, v, v.name, v.description)

    # Outputs are sampled values held between communication points: no direct feedthrough
    # (empty dependencies); at initialisation they depend on all knowns (no attribute).
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [vr for vr, v in enumerate(decl.variables) if v.causality == "output" and sizes[vr]]
    for vr in outputs:
        ET.SubElement(ms, "Output", {"valueReference": str(vr), "dependencies": ""})
    for vr in outputs:
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(vr)})
    return serialise(root)


def build_description_xml(decl: ModelDeclaration, source_files: list[str]) -> bytes:
    """sources/buildDescription.xml: the C99 files to compile (names inside sources/)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": decl.model_identifier})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    return serialise(root)
