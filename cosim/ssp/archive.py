"""SSP archives (.ssp): a zip of SystemStructure.ssd and resources/ (the FMUs and one .ssv per
component), written reproducibly, and read as untrusted input (cosim.base.archives)."""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path

from cosim.base.archives import ArchiveError, Unpacker, zip_member
from cosim.base.result_folders import replaced
from cosim.ssp.common import FILE_PROBLEM, SSD_NAME, written_version
from cosim.ssp.ssd import read_ssd
from cosim.ssp.ssd_writer import ssd_xml
from cosim.ssp.ssv import ssv_xml
from cosim.system import Experiment, System, SystemDescriptionError


def write_ssp(system: System, path: str | Path, experiment: Experiment | None = None, *,
              ssp_version: str = "1.0", type_names: str | None = None) -> Path:
    """Write system as a self-contained SSP archive: SystemStructure.ssd, the FMUs in
    resources/ (by file name) and each component's start values as resources/<component>.ssv.
    The same system gives the same bytes. ssp_version: "1.0" or "2.0", of the .ssd and every
    .ssv (2.0: FMI 3.0's type names, cosim.ssp.ssd_writer.ssd_xml); type_names: the version
    whose type names are written, if not ssp_version's (SSP 2.0 keeps 1.0's Real and Integer,
    the only ones OMSimulator and libcosim read)."""
    written_version(ssp_version)
    path = Path(path)
    sources: dict[str, str] = {}
    bindings: dict[str, str] = {}
    files: dict[str, Path] = {}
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
        zip_member(zf, SSD_NAME, ssd_xml(system, sources, bindings, experiment or system.experiment,
                                         ssp_version=ssp_version, type_names=type_names))
        for member, fmu in sorted(files.items()):
            zip_member(zf, member, fmu.read_bytes())
        for name, member in sorted(bindings.items(), key=lambda kv: kv[1]):
            zip_member(zf, member, ssv_xml(system.components[name].start_values, name, ssp_version=ssp_version,
                                                type_names=type_names))
    return path


def read_ssp(path: str | Path, validate: bool = True) -> System:
    """A System from an SSP archive. The archive is checked as a whole (cosim.base.archives: no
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
    for comp in system.components.values():
        comp.shown = str(comp.fmu).replace(folder.name + "/", f"{path}!")
    return system


def read_system(path: str | Path, validate: bool = True) -> System:
    """An .ssp archive or an .ssd file, by its suffix."""
    path = Path(path)
    if not path.is_file():
        raise SystemDescriptionError([f"{path}: no such file"], FILE_PROBLEM)
    return read_ssp(path, validate) if path.suffix.lower() == ".ssp" else read_ssd(path, validate=validate)
