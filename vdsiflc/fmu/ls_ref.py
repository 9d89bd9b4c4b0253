"""FMI-LS-REF (modelica/fmi-ls-ref, the layered standard for the files a supplier puts beside
the model inside an FMU): the manifest extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml
naming each related file with its role, experiment files in the standard's EXP format
(1.0.0-alpha.1 appendix: start, stop, step, tolerance, parameters, stimuli, references),
written, validated against local copies of the schemas (schema/fmi-ls-ref/, never a network
path), attached to a built FMU and read back. General: nothing here knows the UUV.

Every `source` is a relative URI from the manifest's folder and resolves to a member of the
FMU (attach refuses one that does not); the FMI 2.0 FMUs carry the same files (FMI 2.0.4 allows
extra/)."""

from __future__ import annotations

import posixpath
import zipfile
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from cosim.base.archives import zip_member
from cosim.base.refusal import Refusal
from cosim.base.result_folders import replaced

FOLDER = "extra/org.fmi-standard.fmi-ls-ref"
MANIFEST = f"{FOLDER}/fmi-ls-manifest.xml"
VERSION = "1.0.0-alpha.1"  # the value the standard's text gives for fmi-ls-version
DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
LS_NS = "http://fmi-standard.org/fmi-ls-manifest"
EXPERIMENTS_TYPE = "application/x-ma-ls-experiments"
SCHEMAS = Path(__file__).parent / "schema" / "fmi-ls-ref"
_COMMENT_PREFIX = b"\nvdsiflc-references-key:"  # after the build key in the FMU's zip comment


class ReferenceError(Refusal):
    """A manifest or experiment file that does not validate, or a source that is not in the FMU."""


@dataclass(frozen=True)
class Related:
    """One <Related> entry: source relative to the manifest's folder."""

    source: str
    role: str  # document, model, parameter, experiment/smoke-test, result, other, ...
    type: str  # MIME type
    description: str


@dataclass(frozen=True)
class Experiment:
    """One <Experiment> of an EXP file; sources relative to the EXP file's folder."""

    name: str
    description: str
    start: float
    stop: float
    step: float
    tolerance: float  # the FMUs integrate exactly: this is the tolerance a re-run must meet the reference to
    references: str
    stimuli: str | None = None
    parameters: str | None = None  # an .ssv


def _validated(root: etree._Element, schema: str) -> bytes:
    xsd = etree.XMLSchema(file=str(SCHEMAS / schema))
    if not xsd.validate(root):
        raise ReferenceError(f"not valid against {schema}: " + "; ".join(e.message for e in xsd.error_log))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def manifest_xml(related: list[Related]) -> bytes:
    root = etree.Element("fmiReferences", nsmap={"fmi-ls": LS_NS})
    root.set(f"{{{LS_NS}}}fmi-ls-name", "org.fmi-standard.fmi-ls-ref")
    root.set(f"{{{LS_NS}}}fmi-ls-version", VERSION)
    root.set(f"{{{LS_NS}}}fmi-ls-description", DESCRIPTION)
    for r in related:
        etree.SubElement(root, "Related", type=r.type, source=r.source, role=r.role, description=r.description)
    return _validated(root, "fmi3LayeredStandardReferenceManifest.xsd")


def experiments_xml(name: str, description: str, experiments: list[Experiment]) -> bytes:
    root = etree.Element("Experiments", name=name, description=description)
    for e in experiments:
        el = etree.SubElement(root, "Experiment", name=e.name, description=e.description, startTime=repr(e.start),
                              stopTime=repr(e.stop), tolerance=repr(e.tolerance), stepSize=repr(e.step))
        if e.parameters:
            etree.SubElement(el, "Parameters", source=e.parameters)
        if e.stimuli:
            etree.SubElement(el, "Stimuli", source=e.stimuli)
        etree.SubElement(el, "References", source=e.references)
    return _validated(root, "fmi3LayeredStandardReferenceExperiments.xsd")


def resolve(base: str, source: str) -> str:
    """The FMU member a relative `source` names from the folder `base` (ReferenceError if it leaves the FMU)."""
    if "://" in source or source.startswith("/") or "\\" in source:
        raise ReferenceError(f"{source!r} is not a relative path inside the FMU")
    member = posixpath.normpath(posixpath.join(base, source))
    if member.startswith("../") or member == "..":
        raise ReferenceError(f"{source!r} leads outside the FMU")
    return member


def references_key(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as zf:
            comment = zf.comment
    except (OSError, zipfile.BadZipFile):
        return None
    _, sep, key = comment.partition(_COMMENT_PREFIX)
    return key.decode() if sep else None


def attach(fmu: Path, files: dict[str, bytes], related: list[Related], key: str) -> None:
    """Rewrite fmu with `files` (FMU member -> bytes, replacing earlier ones under extra/ and
    documentation/fmi-ls-ref.html) and the manifest of `related`, every source checked to be a
    member; `key` goes into the zip comment (references_key)."""
    with zipfile.ZipFile(fmu) as zf:
        kept = {n: zf.read(n) for n in zf.namelist()
                if not n.startswith(FOLDER + "/") and n not in files}
        comment = zf.comment.partition(_COMMENT_PREFIX)[0]
    members = {**kept, **files, MANIFEST: manifest_xml(related)}
    missing = [r.source for r in related if resolve(FOLDER, r.source) not in members]
    if missing:
        raise ReferenceError(f"{fmu.name}: the manifest names files the FMU does not hold: {missing}")
    with replaced(fmu) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(members):
            zip_member(zf, name, members[name])
        zf.comment = comment + _COMMENT_PREFIX + key.encode()


def read_experiments(zf: zipfile.ZipFile, role: str = "experiment/smoke-test") -> list[tuple[str, Experiment]]:
    """(the EXP file's folder in the FMU, experiment) for every experiment of every EXP file
    the manifest lists with `role`, each file validated."""
    manifest = etree.fromstring(zf.read(MANIFEST))
    found = []
    for r in manifest.findall("Related"):
        if r.get("role") != role or r.get("type") != EXPERIMENTS_TYPE:
            continue
        member = resolve(FOLDER, r.get("source"))
        root = etree.fromstring(zf.read(member))
        _validated(root, "fmi3LayeredStandardReferenceExperiments.xsd")
        folder = posixpath.dirname(member)
        for e in root.findall("Experiment"):
            source = lambda tag, e=e: e.find(tag).get("source") if e.find(tag) is not None else None
            found.append((folder, Experiment(e.get("name"), e.get("description", ""), float(e.get("startTime")),
                                             float(e.get("stopTime")), float(e.get("stepSize")),
                                             float(e.get("tolerance")), source("References"), source("Stimuli"),
                                             source("Parameters"))))
    return found
