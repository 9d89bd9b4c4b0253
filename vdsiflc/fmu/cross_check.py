"""FMI cross-check results for our FMUs, in the layout of modelica/fmi-cross-check:

    fmus/<FMI version>/cs/<platform>/<tool>/<tool version>/<model>/
        <model>.fmu, <model>_ref.csv, <model>_in.csv (if the FMU has inputs), <model>_ref.opt, ReadMe.md

An importer that takes part in the cross-check simulates <model>.fmu with its default start
values from StartTime to StopTime at the communication step StepSize, with the inputs of
_in.csv (a value holds from its row on; two rows with one time are a step there), and
compares its outputs with _ref.csv. A case is the FMU's own smoke test (FMI-LS-REF, the
experiment at its default start values), computed with cosim (reference_result) when the FMU is
built and copied out of the FMU here; the tests recompute it with fmpy. Checked with fmpy's own
validation of vendor repositories.
"""

from __future__ import annotations

import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

from cosim.simulation import Simulation
from cosim.system import System
from cosim.timeline import Timeline
from vdsiflc.fmu.ls_ref import ReferenceError, read_experiments, resolve
from vdsiflc.fmu.versions import version

TOOL = "vdsiflc"
REL_TOL = 1e-6  # asked for by the file format; no solver of ours uses it (the FMUs integrate exactly)


@dataclass(frozen=True)
class Case:
    """One FMU's cross-check experiment."""

    model: str  # the model identifier
    stop_time: float
    step: float
    inputs: np.ndarray | None  # structured: 'time' first, then one column per FMU input
    about: str  # what the experiment shows
    start_values: dict = field(default_factory=dict)  # beside the FMU's defaults


def case_folder(root: Path, fmi_version: int, tool_version: str, model: str) -> Path:
    v = version(fmi_version)  # the platform the reference results are computed on: this one
    return Path(root) / "fmus" / v.name / "cs" / v.platforms["linux"] / TOOL / tool_version / model


def reference_result(fmu: Path, case: Case) -> np.ndarray:
    """The FMU alone in cosim over the case, with its default start values and the case's:
    'time' and every scalar Real output, by its FMU name."""
    system = System(case.model)
    system.add_component("fmu", fmu, **case.start_values)
    signals = {}
    if case.inputs is not None:
        times = tuple(case.inputs["time"].tolist())
        for name in case.inputs.dtype.names[1:]:
            system.add_input(name, f"fmu.{name}")
            signals[name] = Timeline(times, tuple(case.inputs[name].tolist()))
    with Simulation(system, case.step) as sim:
        result = sim.run(case.stop_time, inputs=signals)
    outputs = [n for n in result.dtype.names if n.startswith("fmu.")]
    ref = np.zeros(len(result), dtype=[("time", "f8")] + [(n[len("fmu."):], "f8") for n in outputs])
    ref["time"] = result["time"]
    for n in outputs:
        ref[n[len("fmu."):]] = result[n]
    return ref


def write_case(root: Path, fmu: Path, fmi_version: int, tool_version: str) -> Path:
    """The FMU's case folder, from the smoke test it carries (the experiment at its default start
    values in its FMI-LS-REF manifest, vdsiflc.fmu.ls_ref): the FMU, _in.csv and _ref.csv as in
    the FMU, _ref.opt, ReadMe.md."""
    model = Path(fmu).stem  # the builder names each FMU by its model identifier
    with zipfile.ZipFile(fmu) as zf:
        found = [(base, e) for base, e in read_experiments(zf) if e.parameters is None]
        if len(found) != 1:
            raise ReferenceError(f"{fmu}: {len(found)} smoke-test experiments at the default start values, not one")
        base, exp = found[0]
        reference = zf.read(resolve(base, exp.references))
        inputs = zf.read(resolve(base, exp.stimuli)) if exp.stimuli else None
    folder = case_folder(root, fmi_version, tool_version, model)
    folder.mkdir(parents=True)
    shutil.copyfile(fmu, folder / f"{model}.fmu")
    (folder / f"{model}_ref.csv").write_bytes(reference)
    about = "No inputs."
    if inputs is not None:
        (folder / f"{model}_in.csv").write_bytes(inputs)
        header, *rows = inputs.decode().splitlines()
        about = f"Inputs: {', '.join(n.strip(chr(34)) for n in header.split(',')[1:])} from {model}_in.csv, " \
                f"{len(rows)} rows."
    (folder / f"{model}_ref.opt").write_text(
        f"StartTime, {exp.start!r}\nStopTime, {exp.stop!r}\nStepSize, {exp.step!r}\nRelTol, {REL_TOL!r}\n")
    (folder / "ReadMe.md").write_text(
        f"# {model}, FMI {fmi_version}.0 co-simulation\n\n"
        f"Exported by {TOOL} {tool_version}. The FMU runs with its default start values from {exp.start:g} to "
        f"{exp.stop:g} s at a communication step of {exp.step:g} s. {about}\n\n{exp.description}\n\n"
        f"{model}_ref.csv: every output at every communication point, computed with the co-simulation master "
        "cosim (this project); fmpy's simulate_fmu with the same options and inputs gives the same numbers. "
        f"The FMU carries this experiment itself (extra/org.fmi-standard.fmi-ls-ref/, FMI-LS-REF).\n")
    return folder


def validate(folder: Path) -> list[str]:
    """fmpy's checks of a vendor repository's test FMU (model description, _ref.opt, CSVs, sizes)."""
    return validate_test_fmu(str(folder))
