"""SSP 1.0 files: system structure (.ssd) and parameter values (.ssv).

Parsed with lxml (what fmpy itself uses) and validated against the SSP 1.0 schemas that
fmpy ships, so a file another SSP tool wrote (OMSimulator, the SSP examples) reads the same,
and a file we write is one they accept. Supported: one System with Components of type
application/x-fmu-sharedlibrary, system-level input connectors, Connections, and
ParameterBindings (an external .ssv via `source`, or inline ParameterValues) on components
and on the system (there, names are 'component.parameter', as OMSimulator writes them).
Anything else that would change the meaning (transformations, nested systems, system outputs
or parameters) is reported as unsupported rather than ignored.
"""

from __future__ import annotations

import math
from pathlib import Path

import fmpy.ssp.ssd as fmpy_ssd
from lxml import etree

from cosim.system import Component, Connection, System, SystemDescriptionError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
_SCHEMA_DIR = Path(fmpy_ssd.__file__).parent / "schema"
_TYPES = ("Real", "Integer", "Boolean")


def _parse(path: Path, schema: str, validate: bool) -> etree._Element:
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as exc:
        raise SystemDescriptionError([f"{path}: cannot be read as XML ({exc})"]) from exc
    if validate:
        xsd = etree.XMLSchema(file=str(_SCHEMA_DIR / schema))
        if not xsd.validate(tree):
            raise SystemDescriptionError([f"{path}:{e.line}: {e.message}" for e in xsd.error_log])
    return tree.getroot()


def _value(type_: str, text: str, where: str) -> float | int | bool:
    try:
        if type_ == "Real":
            return float(text)
        if type_ == "Integer":
            return int(text)
        if text not in ("true", "false", "1", "0"):
            raise ValueError(text)
        return text in ("true", "1")
    except (TypeError, ValueError) as exc:
        raise SystemDescriptionError([f"{where}: {text!r} is not a valid {type_}"]) from exc


def _parameter_set(element: etree._Element, where: str) -> dict[str, float | int | bool]:
    values: dict[str, float | int | bool] = {}
    for p in element.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        for type_ in _TYPES:
            typed = p.find(f"ssv:{type_}", NS)
            if typed is not None:
                values[name] = _value(type_, typed.get("value"), f"{where}: parameter {name}")
                break
        else:
            raise SystemDescriptionError([f"{where}: parameter {name} has no Real, Integer or Boolean value"])
    return values


def read_ssv(path: str | Path, validate: bool = True) -> dict[str, float | int | bool]:
    """The parameter values of an SSP parameter-value file, by name."""
    path = Path(path)
    return _parameter_set(_parse(path, "SystemStructureParameterValues.xsd", validate), str(path))


def write_ssv(path: str | Path, values: dict[str, float | int | bool], name: str = "parameters",
              description: str | None = None) -> Path:
    """Write values as an SSP 1.0 parameter set (bool -> Boolean, int -> Integer, else Real)."""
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
    path = Path(path)
    path.write_bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True))
    return path


def read_ssd(path: str | Path, fmu_dir: str | Path | None = None, validate: bool = True) -> System:
    """A System from an SSP 1.0 system structure file. Component sources and parameter files
    are relative to the .ssd; with fmu_dir, an FMU source is looked up there by file name
    instead (for FMUs that are build outputs)."""
    path = Path(path)
    root = _parse(path, "SystemStructureDescription.xsd", validate)
    base = path.parent
    sys_el = root.find("ssd:System", NS)
    system = System(name=sys_el.get("name") or root.get("name") or path.stem)
    problems: list[str] = []

    def bindings(element, where: str) -> dict[str, float | int | bool]:
        """The parameter values bound to an element, by name (a binding's prefix removed)."""
        values: dict[str, float | int | bool] = {}
        for b in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            prefix = b.get("prefix", "")
            bound: dict[str, float | int | bool] = {}
            if b.get("source"):
                bound.update(read_ssv(base / b.get("source"), validate))
            for inline in b.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
                bound.update(_parameter_set(inline, where))
            values.update({k[len(prefix):] if prefix and k.startswith(prefix) else k: v for k, v in bound.items()})
        return values

    for c in sys_el.findall("ssd:Elements/ssd:Component", NS):
        name, source = c.get("name"), c.get("source")
        kind = c.get("type", "application/x-fmu-sharedlibrary")
        if kind != "application/x-fmu-sharedlibrary":
            problems.append(f"component {name}: type {kind} is not an FMU")
            continue
        fmu = Path(fmu_dir) / Path(source).name if fmu_dir is not None else base / source
        system.components[name] = Component(name, fmu, bindings(c, f"{path}: component {name}"))
    # System-level bindings (as OMSimulator writes them) name 'component.parameter'.
    for key, value in bindings(sys_el, f"{path}: system {system.name}").items():
        comp, sep, var = key.partition(".")
        if sep and comp in system.components:
            system.components[comp].start_values.setdefault(var, value)  # the component's own binding wins
        else:
            problems.append(f"system parameter binding {key}: names no component parameter "
                            "(system-level parameters are not supported)")

    if sys_el.findall("ssd:Elements/ssd:System", NS):
        problems.append("nested systems are not supported")
    for conn in sys_el.findall("ssd:Connectors/ssd:Connector", NS):
        if conn.get("kind") == "input":
            system.inputs[conn.get("name")] = []
        elif conn.get("kind") in ("output", "parameter", "calculatedParameter"):
            problems.append(f"system connector {conn.get('name')}: only system inputs are supported")

    for c in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        start_el, start, end_el, end = (c.get("startElement"), c.get("startConnector"),
                                        c.get("endElement"), c.get("endConnector"))
        if c.find("ssc:LinearTransformation", NS) is not None or c.find("ssd:LinearTransformation", NS) is not None:
            problems.append(f"connection {start_el}.{start} -> {end_el}.{end}: transformations are not supported")
        if end_el is None:
            problems.append(f"connection to system connector {end}: only system inputs are supported")
        elif start_el is None:
            if start not in system.inputs:
                problems.append(f"connection from {start}: the system has no input connector {start!r}")
            else:
                system.inputs[start].append((end_el, end))
        else:
            system.connections.append(Connection((start_el, start), (end_el, end)))

    if problems:
        raise SystemDescriptionError(problems)
    return system
