"""SSP 1.0 files: system structure (.ssd), parameter values (.ssv) and .ssp archives.

Parsed with lxml (what fmpy itself uses) and validated against the SSP 1.0 schemas that
fmpy ships, so a file another SSP tool wrote (OMSimulator, the SSP examples) reads the same,
and a file we write is one they accept. Supported: one System with Components of type
application/x-fmu-sharedlibrary, system-level input connectors, Connections, and
ParameterBindings (an external .ssv via `source`, or inline ParameterValues) on components
and on the system (there, names are 'component.parameter', as OMSimulator writes them).
Anything else that would change the meaning (transformations, nested systems, system outputs
or parameters) is reported as unsupported rather than ignored. A system file is its own world:
every path it names (FMUs, parameter files) lies inside its archive or its folder
(cosim.archives), and an archive is unpacked only as far as the system uses it.

The DefaultExperiment gives the start and stop time; the fixed communication step is read
from the vendor annotations that the fixed-step masters use (and `write_ssd` writes both):
libcosim's `osp:FixedStepAlgorithm baseStepSize` in the DefaultExperiment and OMSimulator's
`oms:FixedStepMaster stepSize` on the system. An .ssp archive (`read_ssp`, `write_ssp`) is a
zip of SystemStructure.ssd and resources/ (the FMUs and one .ssv per component).
"""

from __future__ import annotations

import math
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

import fmpy.ssp.ssd as fmpy_ssd
from lxml import etree

from cosim.archives import ArchiveError, Unpacker, confined, inside, why_not_confined
from cosim.files import replaced, zip_member
from cosim.numbers import NumberTextError, parse_number
from cosim.system import Component, Connection, Experiment, System, SystemDescriptionError, kind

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
_SCHEMA_DIR = Path(fmpy_ssd.__file__).parent / "schema"
_TYPES = ("Real", "Integer", "Boolean")


def _parse(path: Path, schema: str, validate: bool, headline: str = FILE_PROBLEM) -> etree._Element:
    if not path.is_file():
        raise SystemDescriptionError([f"{path}: no such file"], headline)
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as exc:
        raise SystemDescriptionError([f"{path}: cannot be read as XML ({exc})"], headline) from exc
    if validate:
        xsd = etree.XMLSchema(file=str(_SCHEMA_DIR / schema))
        if not xsd.validate(tree):
            raise SystemDescriptionError([f"{path}:{e.line}: {e.message}" for e in xsd.error_log],
                                         "the file is not valid SSP 1.0")
    return tree.getroot()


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


def _parameter_set(element: etree._Element, where: str) -> dict[str, float | int | bool]:
    values: dict[str, float | int | bool] = {}
    for p in element.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        if name in values:
            raise SystemDescriptionError([f"{where}: parameter {name} is given twice"], PARAMETER_PROBLEM)
        for type_ in _TYPES:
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
    return _parameter_set(_parse(path, "SystemStructureParameterValues.xsd", validate, PARAMETER_PROBLEM), str(path))


def write_ssv(path: str | Path, values: dict[str, float | int | bool], name: str = "parameters",
              description: str | None = None) -> Path:
    """Write values as an SSP 1.0 parameter set (bool -> Boolean, int -> Integer, else Real)."""
    path = Path(path)
    path.write_bytes(_ssv_xml(values, name, description))
    return path


def _ssv_xml(values: dict[str, float | int | bool], name: str, description: str | None = None) -> bytes:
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


class _Folder:
    """The files a system file names, each inside its folder (cosim.archives.inside)."""

    def __init__(self, base: Path):
        self.base = base

    def path(self, reference: str, what: str) -> Path:
        return inside(self.base, reference, what)


def read_ssd(path: str | Path, fmu_dir: str | Path | None = None, validate: bool = True, files=None) -> System:
    """A System from an SSP 1.0 system structure file. Component sources and parameter files
    are paths inside the .ssd's folder (an absolute path, a backslash, a drive letter or a '..'
    that leads outside is refused); with fmu_dir, an FMU source is looked up there by file
    name instead (for FMUs that are build outputs). `files` resolves those paths (read_ssp
    passes the archive's members)."""
    path = Path(path)
    root = _parse(path, "SystemStructureDescription.xsd", validate)
    files = files or _Folder(path.parent)
    sys_el = root.find("ssd:System", NS)
    system = System(name=sys_el.get("name") or root.get("name") or path.stem)
    problems: list[str] = []

    def located(reference: str | None, what: str) -> Path | None:
        try:
            return files.path(reference or "", what)
        except ArchiveError as exc:
            problems.append(str(exc))
            return None

    def bindings(element, where: str) -> dict[str, float | int | bool]:
        """The parameter values bound to an element, by name (a binding's prefix removed)."""
        values: dict[str, float | int | bool] = {}
        for b in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            prefix = b.get("prefix", "")
            bound: dict[str, float | int | bool] = {}
            if b.get("source") is not None:
                ssv = located(b.get("source"), f"{where}: parameter binding source")
                if ssv is not None:
                    bound.update(read_ssv(ssv, validate))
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
        what = f"component {name}: source"
        if fmu_dir is not None:  # the file name only, but the reference must be a confined one too
            if confined(source or "") is None:
                problems.append(f"{what} {source!r} is not a path inside {path.parent}: "
                                f"{why_not_confined(source or '')}")
                continue
            fmu = Path(fmu_dir) / PurePosixPath(source).name
        else:
            fmu = located(source, what)
            if fmu is None:
                continue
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

    system.experiment = _experiment(root, sys_el, path, problems)
    if problems:
        raise SystemDescriptionError(problems, FILE_PROBLEM)
    return system


def _annotation(parent: etree._Element, type_: str) -> etree._Element | None:
    for a in parent.findall("ssd:Annotations/ssc:Annotation", NS):
        if a.get("type") == type_:
            return a
    return None


def _number(text: str | None, where: str, problems: list[str], positive: bool = False) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or (positive and value <= 0):
        problems.append(f"{where} = {text!r} is not a {'positive ' if positive else ''}number")
        return None
    return value


def _experiment(root, sys_el, path: Path, problems: list[str]) -> Experiment:
    """DefaultExperiment's times and the fixed step of the OSP and OpenModelica annotations."""
    de = root.find("ssd:DefaultExperiment", NS)
    start = stop = None
    steps = {}
    if de is not None:
        start = _number(de.get("startTime"), f"{path}: DefaultExperiment startTime", problems)
        stop = _number(de.get("stopTime"), f"{path}: DefaultExperiment stopTime", problems)
        osp = _annotation(de, OSP)
        algorithm = osp.find(f"{{{OSP_NS}}}Algorithm/{{{OSP_NS}}}FixedStepAlgorithm") if osp is not None else None
        if algorithm is not None:
            steps["osp:FixedStepAlgorithm baseStepSize"] = _number(
                algorithm.get("baseStepSize"), f"{path}: osp:FixedStepAlgorithm baseStepSize", problems, True)
    oms = _annotation(sys_el, OMS)
    master = oms.find(f"{{{OMS_NS}}}Annotations/{{{OMS_NS}}}SimulationInformation/{{{OMS_NS}}}FixedStepMaster") \
        if oms is not None else None
    if master is not None:
        steps["oms:FixedStepMaster stepSize"] = _number(
            master.get("stepSize"), f"{path}: oms:FixedStepMaster stepSize", problems, True)
    found = {v for v in steps.values() if v is not None}
    if len(found) > 1:
        problems.append(f"{path}: the annotations give different steps: " +
                        ", ".join(f"{k} = {v!r}" for k, v in steps.items()))
    start = 0.0 if start is None else start
    if stop is not None and stop <= start:
        problems.append(f"{path}: DefaultExperiment stopTime {stop!r} is not after startTime {start!r}")
    return Experiment(start, stop, found.pop() if len(found) == 1 else None)


# ------------------------------------------------------------------ writing


def _el(parent, ns: str, tag: str, **attrs) -> etree._Element:
    return etree.SubElement(parent, f"{{{NS.get(ns, ns)}}}{tag}", {k: v for k, v in attrs.items() if v is not None})


def _connectors(parent, comp: Component) -> None:
    """The FMU's scalar inputs and outputs as the component's connectors (with their units)."""
    connectors = _el(parent, "ssd", "Connectors")
    for v in comp.model_description.modelVariables:
        if v.causality in ("input", "output") and not v.dimensions and kind(v) in ("Real", "Integer", "Boolean"):
            c = _el(connectors, "ssd", "Connector", name=v.name, kind=v.causality)
            _el(c, "ssc", kind(v), unit=getattr(v, "unit", None) if kind(v) == "Real" else None)
    if not len(connectors):
        parent.remove(connectors)


def _ssd_xml(system: System, sources: dict[str, str], bindings: dict[str, str | None],
             experiment: Experiment) -> bytes:
    """The .ssd of system: component c's FMU at sources[c], its start values in the .ssv at
    bindings[c] (a relative path), or inline where bindings[c] is None."""
    nsmap = {"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS, "oms": OMS_NS}
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription", nsmap=nsmap, version="1.0",
                         name=system.name)
    sys_el = _el(root, "ssd", "System", name=system.name)
    if system.inputs:
        connectors = _el(sys_el, "ssd", "Connectors")
        for name in system.inputs:
            _el(_el(connectors, "ssd", "Connector", name=name, kind="input"), "ssc", "Real")
    elements = _el(sys_el, "ssd", "Elements")
    for name in system.order or system.components:  # the order is the Gauss-Seidel order read back
        comp = system.components[name]
        c = _el(elements, "ssd", "Component", name=name, type="application/x-fmu-sharedlibrary",
                source=sources[name])
        _connectors(c, comp)
        if comp.start_values:
            pb = _el(_el(c, "ssd", "ParameterBindings"), "ssd", "ParameterBinding", source=bindings.get(name))
            if bindings.get(name) is None:
                pb.append(_parameter_set_element(comp.start_values, name))
    connections = _el(sys_el, "ssd", "Connections")
    for conn in system.connections:
        _el(connections, "ssd", "Connection", startElement=conn.source[0], startConnector=conn.source[1],
            endElement=conn.target[0], endConnector=conn.target[1])
    for name, ports in system.inputs.items():
        for comp, var in ports:
            _el(connections, "ssd", "Connection", startConnector=name, endElement=comp, endConnector=var)
    if not len(connections):
        sys_el.remove(connections)
    step = repr(float(experiment.step)) if experiment.step else None
    if step:  # OMSimulator takes the system's type (a fixed-step master) from this annotation only
        oms = _el(_el(_el(sys_el, "ssd", "Annotations"), "ssc", "Annotation", type=OMS), OMS_NS, "Annotations")
        _el(_el(oms, OMS_NS, "SimulationInformation"), OMS_NS, "FixedStepMaster", description="oms-ma",
            stepSize=step, relativeTolerance="0.0001")
    de = _el(root, "ssd", "DefaultExperiment", startTime=repr(float(experiment.start_time)),
             stopTime=None if experiment.stop_time is None else repr(float(experiment.stop_time)))
    if step:  # libcosim: its fixed-step algorithm at this step, stepping in the calling thread
        annotations = _el(de, "ssd", "Annotations")
        _el(_el(_el(annotations, "ssc", "Annotation", type=OSP), OSP_NS, "Algorithm"), OSP_NS,
            "FixedStepAlgorithm", baseStepSize=step, numWorkerThreads="0")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _parameter_set_element(values: dict, name: str) -> etree._Element:
    wrapper = etree.Element(f"{{{NS['ssd']}}}ParameterValues")
    wrapper.append(etree.fromstring(_ssv_xml(values, name)))
    return wrapper


def write_ssd(system: System, path: str | Path, experiment: Experiment | None = None) -> Path:
    """Write system as an .ssd: FMU sources relative to the file's folder, start values inline.
    Every FMU must lie inside that folder (a system file names nothing outside it: read_ssd
    refuses such a path); write_ssp packs FMUs from anywhere. experiment: default
    system.experiment."""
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
    path.write_bytes(_ssd_xml(system, sources, {}, experiment or system.experiment))
    return path


def write_ssp(system: System, path: str | Path, experiment: Experiment | None = None) -> Path:
    """Write system as a self-contained SSP 1.0 archive: SystemStructure.ssd, the FMUs in
    resources/ (by file name) and each component's start values as resources/<component>.ssv.
    The same system gives the same bytes."""
    path = Path(path)
    sources, bindings, files = {}, {}, {}
    for name, comp in system.components.items():
        fmu = Path(comp.fmu)
        member = f"resources/{fmu.name}"
        if member in files and files[member] != fmu.resolve():
            raise SystemDescriptionError([f"components share the FMU file name {fmu.name} but not the FMU"],
                                         "the system cannot be written as an .ssp")
        files[member] = fmu.resolve()
        sources[name] = member
        if comp.start_values:
            bindings[name] = f"resources/{name}.ssv"
    with replaced(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zip_member(zf, SSD_NAME, _ssd_xml(system, sources, bindings, experiment or system.experiment))
        for member, fmu in sorted(files.items()):
            zip_member(zf, member, fmu.read_bytes())
        for name, member in sorted(bindings.items(), key=lambda kv: kv[1]):
            zip_member(zf, member, _ssv_xml(system.components[name].start_values, name))
    return path


def read_ssp(path: str | Path, validate: bool = True) -> System:
    """A System from an SSP archive. The archive is checked as a whole (cosim.archives: no
    member name that leads outside, no duplicate, a bounded count), then only what the system
    uses is unpacked, on demand and within the size limits, into a temporary folder that lives
    as long as the System (system.resources): SystemStructure.ssd, the FMUs its components name
    and the .ssv files its parameter bindings name."""
    path = Path(path)
    folder = tempfile.TemporaryDirectory(prefix="cosim-ssp-")
    try:
        with zipfile.ZipFile(path) as zf:
            files = Unpacker(zf, str(path), Path(folder.name))
            if SSD_NAME not in files.members:
                raise ArchiveError(f"{path}: no {SSD_NAME} at the archive's root")
            system = read_ssd(files.path(SSD_NAME, "system structure"), validate=validate, files=files)
    except (OSError, zipfile.BadZipFile) as exc:
        folder.cleanup()
        raise SystemDescriptionError([f"{path}: not a readable SSP archive ({exc})"], FILE_PROBLEM) from exc
    except ArchiveError as exc:
        folder.cleanup()
        raise SystemDescriptionError([str(exc)], FILE_PROBLEM) from None
    except SystemDescriptionError as exc:
        folder.cleanup()
        raise SystemDescriptionError([p.replace(folder.name + "/", f"{path}!").replace(folder.name, f"{path}!")
                                      for p in exc.problems], exc.headline) from None
    system.resources = folder
    return system


def read_system(path: str | Path, validate: bool = True) -> System:
    """An .ssp archive or an .ssd file, by its suffix."""
    path = Path(path)
    if not path.is_file():
        raise SystemDescriptionError([f"{path}: no such file"], FILE_PROBLEM)
    return read_ssp(path, validate) if path.suffix.lower() == ".ssp" else read_ssd(path, validate=validate)
