"""SSP system structure (.ssd), SSP 1.0 or 2.0, read into a cosim System (cosim.ssp.ssd_writer writes one)."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path, PurePosixPath

from lxml import etree

from cosim.base.archives import ArchiveError, confined, inside, why_not_confined
from cosim.base.number_text import NumberTextError, parse_number
from cosim.ssp.common import (
    CONNECTOR_KINDS,
    FILE_PROBLEM,
    KINDS,
    NS,
    OMS,
    OMS_NS,
    OSP,
    OSP_NS,
    TAKEN,
    UNFIT_KINDS,
    parse,
    schema_dir,
    type_element,
)
from cosim.ssp.ssv import parameter_set, read_ssv
from cosim.system import Component, Connection, Experiment, System, SystemDescriptionError, with_article

FMU_TYPE = "application/x-fmu-sharedlibrary"


class _Folder:
    """The files a system file names, each inside its folder (cosim.base.archives.inside)."""

    def __init__(self, base: Path):
        self.base = base

    def path(self, reference: str, what: str) -> Path:
        return inside(self.base, reference, what)


class _Reader:
    """One .ssd being read: the files it may name, and every problem found (all reported at once)."""

    def __init__(self, path: Path, files, validate: bool, version: str | None = None):
        self.path, self.files, self.validate = path, files, validate
        self.ssp = "2.0" if version == "2.0" else "1.0"  # parse() has refused any other version
        self.problems: list[str] = []
        self.repeated: set[str] = set()  # component names given more than once

    def located(self, reference: str | None, what: str) -> Path | None:
        try:
            return self.files.path(reference or "", what)
        except ArchiveError as exc:
            self.problems.append(str(exc))
            return None

    def bindings(self, el, where: str) -> dict[str, float | int | bool]:
        """The parameter values bound to an element, by name (a binding's prefix removed)."""
        values: dict[str, float | int | bool] = {}
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            prefix = b.get("prefix", "")
            bound: dict[str, float | int | bool] = {}
            if b.find("ssd:ParameterMapping", NS) is not None:
                self.problems.append(f"{where}: parameter binding {b.get('source') or '(inline)'}: parameter "
                                     "mappings are not supported")
            if b.get("source") is not None:
                ssv = self.located(b.get("source"), f"{where}: parameter binding source")
                if ssv is not None:
                    bound.update(read_ssv(ssv, self.validate))
            for inline in b.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
                schema_dir(inline.get("version"), f"{where}: inline parameter set")  # not validated: laxly in the .ssd
                bound.update(parameter_set(inline, where))
            values.update({k[len(prefix):] if prefix and k.startswith(prefix) else k: v for k, v in bound.items()})
        return values

    def components(self, sys_el, system: System, fmu_dir) -> None:
        elements = sys_el.findall("ssd:Elements/ssd:Component", NS)
        for name, n in _repeated(c.get("name") for c in elements):
            self.repeated.add(name)
            self.problems.append(f"{self.path}: component {name}: {n} components have this name (SSP: an element's "
                                 "name is unique within its system)")
        for c in elements:
            name, source = c.get("name"), c.get("source")
            if name in system.components:  # a repeated name (refused above): the first is kept, not replaced
                continue
            if c.get("type", FMU_TYPE) != FMU_TYPE:
                self.problems.append(f"component {name}: type {c.get('type')} is not an FMU")
                continue
            if source is None:  # SSP 2.0 allows it: a component of a design, not yet implemented
                self.problems.append(f"component {name} has no source (an architecture placeholder): "
                                     "cosim needs an FMU")
                continue
            what = f"component {name}: source"
            if fmu_dir is not None:  # the file name only, but the reference must be a confined one too
                if confined(source or "") is None:
                    self.problems.append(f"{what} {source!r} is not a path inside {self.path.parent}: "
                                         f"{why_not_confined(source or '')}")
                    continue
                fmu: Path | None = Path(fmu_dir) / PurePosixPath(source).name
            elif (fmu := self.located(source, what)) is None:
                continue
            assert fmu is not None
            system.components[name] = Component(name, fmu, self.bindings(c, f"{self.path}: component {name}"))
        # System-level bindings (as OMSimulator writes them) name 'component.parameter'.
        for key, value in self.bindings(sys_el, f"{self.path}: system {system.name}").items():
            comp, sep, var = key.partition(".")
            if sep and comp in system.components:
                system.components[comp].start_values.setdefault(var, value)  # the component's own binding wins
            else:
                self.problems.append(f"system parameter binding {key}: names no component parameter "
                                     "(system-level parameters are not supported)")
        if sys_el.findall("ssd:Elements/ssd:System", NS):
            self.problems.append("nested systems are not supported")

    def connector(self, conn, where: str) -> None:
        """A connector cosim uses (a system connector, or one a connection names): a scalar of a
        type cosim has a kind for, not clocked; else the problem is reported."""
        typed = type_element(conn, "ssc")
        problem = None
        if typed is not None and etree.QName(typed).localname not in KINDS:
            problem = f"{where} is of type {etree.QName(typed).localname}: cosim takes {TAKEN} connectors only"
        elif conn.find("ssc:Dimension", NS) is not None:
            problem = f"{where} is an array connector (ssc:Dimension): array connectors are not supported"
        elif conn.find("ssd:Clock", NS) is not None:
            problem = f"{where} is clocked (ssd:Clock): clocks are not supported"
        if problem and problem not in self.problems:
            self.problems.append(problem)

    def declarations(self, sys_el, system: System) -> None:
        """Each component's connectors: each name once, and, where its FMU can be read, each as
        its FMU has it (_mismatches). An FMU that cannot be read is not reported here: the
        system's check reports it (System.check)."""
        for c in sys_el.findall("ssd:Elements/ssd:Component", NS):
            name, declared = c.get("name"), c.findall("ssd:Connectors/ssd:Connector", NS)
            for conn, n in _repeated(k.get("name") for k in declared):
                self.problems.append(f"{self.path}: component {name}: connector {conn}: declared {n} times (SSP: a "
                                     "connector's name is unique within its component)")
            comp = system.components.get(name)
            if name in self.repeated or comp is None or not self.readable(comp):
                continue
            for k in declared:
                self.problems.extend(f"{self.path}: component {name}: connector {k.get('name')} {why}"
                                     for why in _mismatches(comp, k, self.ssp))

    def readable(self, comp: Component) -> bool:
        """Whether the component's FMU can be read; one that cannot is System.check's to report
        (a system file can be read for its structure before its FMUs are there)."""
        try:
            _ = comp.variables
        except SystemDescriptionError:
            return False
        return True

    def undeclared(self, system: System, el: str, name: str, what: str) -> str:
        """A connection's connector that its component does not declare, with what the FMU has."""
        comp, has = system.components.get(el), ""
        if comp is not None and el not in self.repeated and self.readable(comp):
            found = comp.element(name)
            has = f"; the FMU's variable {name} is {with_article(found[0].causality)}" if found else \
                f"; the FMU has no variable {name}"
        return (f"{self.path}: component {el}: connector {name} is not declared in its Connectors, but {what} uses "
                f"it (SSP: a connection joins declared connectors{has})")

    def system_connectors(self, sys_el, system: System) -> None:
        declared = sys_el.findall("ssd:Connectors/ssd:Connector", NS)
        for name, n in _repeated(k.get("name") for k in declared):
            self.problems.append(f"{self.path}: system connector {name}: declared {n} times (SSP: a connector's name "
                                 "is unique within its system)")
        for conn in declared:
            self.connector(conn, f"system connector {conn.get('name')}")
            if conn.get("kind") == "input":
                system.inputs[conn.get("name")] = []
            else:  # output, inout, the parameters, unspecified...: nothing cosim can feed or read
                self.problems.append(f"system connector {conn.get('name')}: kind={conn.get('kind')!r}: only system "
                                     "inputs (kind=\"input\") are supported")

    def connections(self, sys_el, system: System) -> None:
        self.system_connectors(sys_el, system)
        elements = sys_el.findall("ssd:Elements/ssd:Component", NS)
        names = {c.get("name") for c in elements}
        ports = {(c.get("name"), k.get("name")): k for c in elements
                 for k in c.findall("ssd:Connectors/ssd:Connector", NS)}
        listed = sys_el.findall("ssd:Connections/ssd:Connection", NS)
        ends = ("startElement", "startConnector", "endElement", "endConnector")
        for (start_el, start, end_el, end), n in _repeated(tuple(c.get(a) for a in ends) for c in listed):
            self.problems.append(f"{self.path}: connection {_port(start_el, start)} -> {_port(end_el, end)}: "
                                 f"listed {n} times (SSP: no input is fed by more than one connection)")
        for c in listed:
            start_el, start, end_el, end = (c.get(a) for a in ends)
            what = f"connection {_port(start_el, start)} -> {_port(end_el, end)}"
            if any(isinstance(t.tag, str) and t.tag.endswith("Transformation") for t in c):
                self.problems.append(f"{what}: transformations are not supported")
            if c.get("startIndices") is not None or c.get("endIndices") is not None:
                self.problems.append(f"{what}: startIndices/endIndices (array elements) are not supported")
            for port in ((start_el, start), (end_el, end)):
                if port in ports:
                    self.connector(ports[port], f"connector {port[0]}.{port[1]}")
                elif port[0] in names:  # (a component the file lacks is reported by System.check)
                    self.problems.append(self.undeclared(system, *port, what))
            if end_el is None:
                self.problems.append(f"connection to system connector {end}: only system inputs are supported")
            elif start_el is None:
                if start not in system.inputs:
                    self.problems.append(f"connection from {start}: the system has no input connector {start!r}")
                else:
                    system.inputs[start].append((end_el, end))
            else:
                system.connections.append(Connection((start_el, start), (end_el, end)))


def read_ssd(path: str | Path, fmu_dir: str | Path | None = None, validate: bool = True, files=None) -> System:
    """A System from an SSP 1.0 or 2.0 system structure file. Component sources and parameter files
    are paths inside the .ssd's folder (an absolute path, a backslash, a drive letter or a '..'
    that leads outside is refused); with fmu_dir, an FMU source is looked up there by file
    name instead (for FMUs that are build outputs). `files` resolves those paths (read_ssp
    passes the archive's members). Names are unique (components, connectors, connections), and
    a component's connectors are its FMU's variables, as declared (kind, type): else refused."""
    path = Path(path)
    root = parse(path, "SystemStructureDescription.xsd", validate)
    reader = _Reader(path, files or _Folder(path.parent), validate, root.get("version"))
    sys_el = root.find("ssd:System", NS)
    system = System(name=sys_el.get("name") or root.get("name") or path.stem)
    reader.components(sys_el, system, fmu_dir)
    reader.declarations(sys_el, system)
    reader.connections(sys_el, system)
    system.experiment = _experiment(root, sys_el, path, reader.problems)
    if reader.problems:
        raise SystemDescriptionError(reader.problems, FILE_PROBLEM)
    return system


def _repeated(names) -> list[tuple]:
    """The names given more than once, each with its count, in the order first given."""
    return [(name, n) for name, n in Counter(names).items() if n > 1]


def _port(el: str | None, connector: str | None) -> str:
    return str(connector) if el is None else f"{el}.{connector}"  # no element: a connector of the system


def _mismatches(comp: Component, conn, ssp: str) -> list[str]:
    """What a component's declared connector says that its FMU does not: SSP has a component's
    connector name a variable of its FMU (cosim.system's Component.element, so also an FMI 3.0
    array's element), of kind the variable's causality (for FMI 2.0 and 3.0) and of the
    variable's type where it gives a type (it may leave it out); types compare by cosim kind
    (cosim.ssp.common.KINDS: SSP 1.0's Real is FMI 3.0's Float64)."""
    name, declared = conn.get("name") or "", conn.get("kind")
    found = comp.element(name)
    if found is None:
        aliased = [v.name for v in comp.model_description.modelVariables
                   if name in (a.name for a in getattr(v, "aliases", None) or ())]
        return [f"names the FMI 3.0 alias of the FMU's variable {aliased[0]}: cosim does not resolve aliases"
                if aliased else f"names no variable of the FMU {Path(comp.fmu).name}"]
    variable, problems = found[0], []
    has = f"the FMU's variable {name} is {with_article(variable.causality)}"
    if declared not in CONNECTOR_KINDS[ssp]:  # read unvalidated: else the schema has refused it
        problems.append(f"has no kind, and {has}" if declared is None else
                        f'is declared kind="{declared}", which SSP {ssp} does not define; {has}')
    elif declared != variable.causality:
        problems.append(f'is declared kind="{declared}", but {has}{UNFIT_KINDS.get(declared, "")}')
    typed = type_element(conn, "ssc")
    given = etree.QName(typed).localname if typed is not None else None
    if given is not None and KINDS.get(given, given) != KINDS.get(variable.type, variable.type):
        problems.append(f"is declared of type {given}, but the FMU's variable {name} is of type {variable.type}")
    return problems


def _annotation(parent: etree._Element, type_: str) -> etree._Element | None:
    for a in parent.findall("ssd:Annotations/ssc:Annotation", NS):
        if a.get("type") == type_:
            return a
    return None


def _number(text: str | None, where: str, problems: list[str], positive: bool = False) -> float | None:
    if text is None:
        return None
    try:
        value = float(parse_number(text))
    except NumberTextError:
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
