"""SSP system structure (.ssd), SSP 1.0 or 2.0, written from a cosim System (cosim.ssp.ssd reads one)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from lxml import etree

from cosim.ssp.common import NS, OMS, OMS_NS, OSP, OSP_NS, WRITTEN_TYPES, element, written_version
from cosim.ssp.ssv import parameter_set_element
from cosim.system import Component, Experiment, System, SystemDescriptionError, kind


def _connectors(parent, comp: Component, types: dict[str, str]) -> None:
    """The FMU's scalar inputs and outputs as the component's connectors (with their units), of
    types[kind]: for SSP 2.0 the FMI 3.0 names, which are an FMI 3.0 FMU's own (kind() takes
    Float64, Int32 and Boolean only) and an FMI 2.0 FMU's Real (a double) and Integer (an int32)."""
    connectors = element(parent, "ssd", "Connectors")
    for v in comp.model_description.modelVariables:
        if v.causality in ("input", "output") and not v.dimensions and kind(v) in ("Real", "Integer", "Boolean"):
            c = element(connectors, "ssd", "Connector", name=v.name, kind=v.causality)
            element(c, "ssc", types[kind(v)], unit=getattr(v, "unit", None) if kind(v) == "Real" else None)
    if not len(connectors):
        parent.remove(connectors)


def ssd_xml(system: System, sources: Mapping[str, str], bindings: Mapping[str, str | None],
            experiment: Experiment, *, ssp_version: str = "1.0", type_names: str | None = None) -> bytes:
    """The .ssd of system: component c's FMU at sources[c], its start values in the .ssv at
    bindings[c] (a relative path), or inline where bindings[c] is None. ssp_version: "1.0" or
    "2.0" (the root's version, and FMI 3.0's type names: Float64, Int32, Boolean); type_names:
    the version whose type names are written, if not ssp_version's."""
    written_version(ssp_version)
    types = WRITTEN_TYPES[written_version(type_names or ssp_version)]
    nsmap = {"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS, "oms": OMS_NS}
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription", nsmap=nsmap, version=ssp_version,
                         name=system.name)
    sys_el = element(root, "ssd", "System", name=system.name)
    if system.inputs:
        connectors = element(sys_el, "ssd", "Connectors")
        for name in system.inputs:
            element(element(connectors, "ssd", "Connector", name=name, kind="input"), "ssc", types["Real"])
    elements = element(sys_el, "ssd", "Elements")
    for name in system.order or system.components:  # the order is the Gauss-Seidel order read back
        comp = system.components[name]
        c = element(elements, "ssd", "Component", name=name, type="application/x-fmu-sharedlibrary",
                source=sources[name])
        _connectors(c, comp, types)
        if comp.start_values:
            pb = element(element(c, "ssd", "ParameterBindings"), "ssd", "ParameterBinding", source=bindings.get(name))
            if bindings.get(name) is None:
                pb.append(parameter_set_element(comp.start_values, name, ssp_version, type_names))
    connections = element(sys_el, "ssd", "Connections")
    for conn in system.connections:
        element(connections, "ssd", "Connection", startElement=conn.source[0], startConnector=conn.source[1],
            endElement=conn.target[0], endConnector=conn.target[1])
    for name, ports in system.inputs.items():
        for target, var in ports:
            element(connections, "ssd", "Connection", startConnector=name, endElement=target, endConnector=var)
    if not len(connections):
        sys_el.remove(connections)
    step = repr(float(experiment.step)) if experiment.step else None
    if step:  # OMSimulator takes the system's type (a fixed-step master) from this annotation only
        annotation = element(element(sys_el, "ssd", "Annotations"), "ssc", "Annotation", type=OMS)
        oms = element(annotation, OMS_NS, "Annotations")
        element(element(oms, OMS_NS, "SimulationInformation"), OMS_NS, "FixedStepMaster", description="oms-ma",
            stepSize=step, relativeTolerance="0.0001")
    de = element(root, "ssd", "DefaultExperiment", startTime=repr(float(experiment.start_time)),
             stopTime=None if experiment.stop_time is None else repr(float(experiment.stop_time)))
    if step:  # libcosim: its fixed-step algorithm at this step, stepping in the calling thread
        annotations = element(de, "ssd", "Annotations")
        element(element(element(annotations, "ssc", "Annotation", type=OSP), OSP_NS, "Algorithm"), OSP_NS,
            "FixedStepAlgorithm", baseStepSize=step, numWorkerThreads="0")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def write_ssd(system: System, path: str | Path, experiment: Experiment | None = None, *,
              ssp_version: str = "1.0") -> Path:
    """Write system as an .ssd: FMU sources relative to the file's folder, start values inline.
    Every FMU must lie inside that folder (a system file names nothing outside it: read_ssd
    refuses such a path); write_ssp packs FMUs from anywhere. experiment: default
    system.experiment. ssp_version: "1.0" or "2.0" (see ssd_xml)."""
    written_version(ssp_version)
    path = Path(path)
    base = path.parent.resolve()
    sources, outside = {}, []
    for name, comp in system.components.items():
        fmu = Path(comp.fmu).resolve()
        if fmu.is_relative_to(base):
            sources[name] = fmu.relative_to(base).as_posix()
        else:
            outside.append(f"component {name}: FMU {comp.fmu} is outside {base}")
    if outside:
        raise SystemDescriptionError(outside + ["(copy the FMUs beside the .ssd, or write an .ssp with write_ssp)"],
                                     "the system cannot be written as an .ssd")
    path.write_bytes(ssd_xml(system, sources, {}, experiment or system.experiment, ssp_version=ssp_version))
    return path


