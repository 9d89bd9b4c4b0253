"""`vdsiflc export`: what a supplier hands over, in one folder.

    README.md, README.html    what each file is, the FMUs' interfaces and timing, how to run
    uuv_depth_loop.ssp        the depth loop for one scenario and parameter set (SSP 1.0, FMI 2.0 FMUs)
    uuv_depth_loop_fmi3.ssp   the same loop in SSP 2.0 with the FMI 3.0 FMUs (the same results)
    uuv_depth_loop_fmi3_compat.ssp  the same, typed Real and Integer (SSP 1.0's names, which 2.0
                              keeps): the FMI 3.0 loop that OMSimulator runs
    uuv_depth_loop.fmu        the same loop as one FMU (FMI 2.0; uuv_depth_loop_fmi3.fmu: FMI 3.0),
                              the same results (vdsiflc.loop_fmu)
    run_with_fmpy.py          the .ssp in fmpy alone, as the Jacobi masters run it (models/export/)
    uuv_depth_acceptance.toml the loop's acceptance plan (cosim verify), with the paper mission
                              and the controller's defaults only: its requirements and cases are theirs
    fmus/...                  every FMU that was built (FMI 2.0 and 3.0), each with its
                              cross-check results (vdsiflc.fmu.cross_check: the smoke test
                              each FMU carries, vdsiflc.fmu_attachments)
    SHA256SUMS                a checksum of every other file (sha256sum -c SHA256SUMS)

The same inputs (FMUs, scenario, parameter files) give the same bytes: nothing in the folder
depends on when, where or by whom it was written.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from cosim.base.refusal import Refusal
from cosim.base.result_folders import MARKER, check_replaceable, written_whole
from cosim.ssp import write_ssp
from vdsiflc._version import __version__
from vdsiflc.depth_loop import default_parameters, parameter_values
from vdsiflc.documents.export_readme import readme
from vdsiflc.export_contents import (
    ACCEPTANCE_PLAN,
    CAMPAIGN_PLAN,
    FALSIFY_PLAN,
    FMPY_SCRIPT,
    LOOP_FMUS,
    SSP2_COMPAT_NAME,
    SSP2_NAME,
    SSP_NAME,
    STEP,
    exported_system,
)
from vdsiflc.fmu import cross_check
from vdsiflc.fmu.builder import fmu_platforms
from vdsiflc.loop_fmu import build_loop_fmu
from vdsiflc.paths import FMU_CACHE, MODELS, OUTPUT_ROOT
from vdsiflc.product_fmus import DEFAULT_OUT, build_all
from vdsiflc.scenario import load_scenario

EXPORT_DIR = OUTPUT_ROOT / "export"
SUMS = "SHA256SUMS"
WRITER = "vdsiflc export"


class ExportError(Refusal, RuntimeError):
    """The export cannot be written, or what it wrote failed its own checks."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _loop_fmus(system, stage: Path) -> dict[str, str]:
    """The loop as one FMU, FMI 2.0 and 3.0, into stage; built once per system in the user's FMU
    cache (never into an installed package's prebuilt FMUs)."""
    files = {}
    for version, name in LOOP_FMUS.items():
        fmu = build_loop_fmu(system, FMU_CACHE / "systems", version)
        shutil.copyfile(fmu, stage / name)
        files[name] = (f"the same loop as one FMI {version}.0 FMU (binaries {', '.join(fmu_platforms(fmu))}): the "
                       "three models linked into one binary, the start values of the .ssv files, the results of the "
                       "archives bit for bit")
    return files


def export(out: Path = EXPORT_DIR, scenario_name: str = "paper_mission", param_files: list[str] = (),
           fmu_dir: Path = DEFAULT_OUT, progress=lambda line: None) -> list[Path]:
    """Write the export folder `out` whole (cosim.base.result_folders.written_whole: an earlier export there is
    replaced only when this one is complete, and a folder holding anything an export did not
    write is refused, untouched); returns the files written."""
    out = Path(out)
    check_replaceable(out, WRITER)  # before anything is built or run
    scenario = load_scenario(scenario_name)
    parameters = {**default_parameters(), **parameter_values(list(param_files))}
    fmus = {version: build_all(fmu_dir, fmi_version=version) for version in (2, 3)}
    with written_whole(out, WRITER) as stage:
        system = exported_system(scenario, parameters, fmu_dir)
        write_ssp(system, stage / SSP_NAME)
        system3 = exported_system(scenario, parameters, fmu_dir, 3)
        write_ssp(system3, stage / SSP2_NAME, ssp_version="2.0")
        write_ssp(system3, stage / SSP2_COMPAT_NAME, ssp_version="2.0", type_names="1.0")
        progress(f"{SSP_NAME}, {SSP2_NAME}, {SSP2_COMPAT_NAME}: scenario {scenario.name}, {scenario.stop_time:g} s "
                 f"at {STEP:g} s")
        files = {SSP_NAME: "the depth loop as an SSP 1.0 archive: SystemStructure.ssd, resources/ with the three "
                           "FMI 2.0 FMUs and one .ssv parameter set per component (libcosim reads this one)",
                 SSP2_NAME: "the same loop as an SSP 2.0 archive of the three FMI 3.0 FMUs (Float64, Int32 and "
                            "Boolean connectors and parameters); it gives the results of the first bit for bit",
                 SSP2_COMPAT_NAME: f"{SSP2_NAME} with its connectors and parameters typed Real and Integer, SSP "
                                   "1.0's names, which the SSP 2.0 schema keeps: the FMI 3.0 loop that OMSimulator "
                                   "runs (it reads no Float64 or Int32); the same results"}
        files.update(_loop_fmus(system, stage))
        progress(f"{', '.join(LOOP_FMUS.values())}: the loop as one FMU")
        shutil.copyfile(MODELS / "export" / FMPY_SCRIPT, stage / FMPY_SCRIPT)
        files[FMPY_SCRIPT] = (f"runs {SSP_NAME} with fmpy alone as the Jacobi masters do, bit for bit (fmpy's own "
                              "SSP master cannot: see below)")
        plan = scenario.name == "paper_mission" and not param_files
        if plan:
            shutil.copyfile(MODELS / ACCEPTANCE_PLAN, stage / ACCEPTANCE_PLAN)
            files[ACCEPTANCE_PLAN] = ("the loop's acceptance plan: the paper mission over 24 seas, the cross-check "
                                      "references and five faults, with the outcome each must have (cosim verify)")
            shutil.copyfile(MODELS / CAMPAIGN_PLAN, stage / CAMPAIGN_PLAN)
            files[CAMPAIGN_PLAN] = ("the loop's campaign: the paper mission in up to 1,000 random seas, P(settles) >= "
                                    "0.95 at 95 % confidence, a sequential test (cosim verify)")
            shutil.copyfile(MODELS / FALSIFY_PLAN, stage / FALSIFY_PLAN)
            files[FALSIFY_PLAN] = ("a search of sea states and depth-sensor biases for a case that takes the vehicle "
                                   "out of its depth envelope, expected to find one (cosim falsify)")
        problems = []
        for model in fmus[2]:
            for version in (2, 3):
                folder = cross_check.write_case(stage, fmus[version][model], version, __version__)
                problems += cross_check.validate(folder)
                rel = folder.relative_to(stage).as_posix()
                files[f"{rel}/"] = (f"{model}.fmu (FMI {version}.0, binaries "
                                    f"{', '.join(fmu_platforms(fmus[version][model]))}) and its cross-check "
                                    "results (the smoke test the FMU carries)")
            progress(f"cross-check: {model}")
        if problems:
            raise ExportError("the cross-check files fail fmpy's validation:\n  " + "\n  ".join(problems))
        files.update({"README.md, README.html": "this text", SUMS: "SHA-256 of each file above",
                      MARKER: "the list of the files vdsiflc export wrote here (it replaces only these)"})
        readme(system, scenario, [Path(p).name for p in param_files], files, SUMS, plan).write(stage, "README")
        written = sorted(p for p in stage.rglob("*") if p.is_file() and p.name != MARKER)  # the marker: last
        (stage / SUMS).write_text("".join(f"{_sha256(p)}  {p.relative_to(stage).as_posix()}\n" for p in written))
    return sorted(p for p in out.rglob("*") if p.is_file() and p.name != MARKER)
