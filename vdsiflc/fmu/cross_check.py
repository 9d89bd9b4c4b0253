"""FMI cross-check results for our FMUs, in the layout of modelica/fmi-cross-check:

    fmus/<FMI version>/cs/<platform>/<tool>/<tool version>/<model>/
        <model>.fmu, <model>_ref.csv, <model>_in.csv (if the FMU has inputs), <model>_ref.opt, ReadMe.md

An importer that takes part in the cross-check simulates <model>.fmu with its default start
values from StartTime to StopTime at the communication step StepSize, with the inputs of
_in.csv (a value holds from its row on; two rows with one time are a step there), and
compares its outputs with _ref.csv. Our reference results come from cosim; the tests recompute
them with fmpy. Checked with fmpy's own validation of vendor repositories.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, write_csv

from cosim.simulation import Simulation
from cosim.signals import Timeline
from cosim.system import System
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
    about: str  # what the experiment shows, for the ReadMe


def case_folder(root: Path, fmi_version: int, tool_version: str, model: str) -> Path:
    v = version(fmi_version)  # the platform the reference results are computed on: this one
    return Path(root) / "fmus" / v.name / "cs" / v.platforms["linux"] / TOOL / tool_version / model


def reference_result(fmu: Path, case: Case) -> np.ndarray:
    """The FMU alone in cosim over the case, with its default start values: 'time' and every
    scalar Real output, by its FMU name."""
    system = System(case.model)
    system.add_component("fmu", fmu)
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


def write_case(root: Path, fmu: Path, fmi_version: int, tool_version: str, case: Case) -> Path:
    """The case's folder: the FMU, _in.csv, _ref.csv (computed here), _ref.opt, ReadMe.md."""
    folder = case_folder(root, fmi_version, tool_version, case.model)
    folder.mkdir(parents=True)
    shutil.copyfile(fmu, folder / f"{case.model}.fmu")
    if case.inputs is not None:
        write_csv(folder / f"{case.model}_in.csv", case.inputs)
    write_csv(folder / f"{case.model}_ref.csv", reference_result(fmu, case))
    (folder / f"{case.model}_ref.opt").write_text(
        f"StartTime, 0.0\nStopTime, {case.stop_time!r}\nStepSize, {case.step!r}\nRelTol, {REL_TOL!r}\n")
    inputs = (f"Inputs: {', '.join(case.inputs.dtype.names[1:])} from {case.model}_in.csv, {len(case.inputs)} rows."
              if case.inputs is not None else "No inputs.")
    (folder / "ReadMe.md").write_text(
        f"# {case.model}, FMI {fmi_version}.0 co-simulation\n\n"
        f"Exported by {TOOL} {tool_version}. The FMU runs with its default start values from 0 to "
        f"{case.stop_time:g} s at a communication step of {case.step:g} s. {inputs}\n\n{case.about}\n\n"
        f"{case.model}_ref.csv: every output at every communication point, computed with the co-simulation master "
        "cosim (this project); fmpy's simulate_fmu with the same options and inputs gives the same numbers.\n")
    return folder


def read_case(folder: Path) -> tuple[Path, np.ndarray, np.ndarray | None, dict]:
    """(fmu, reference, inputs or None, options) of a case folder."""
    from fmpy.util import read_ref_opt_file

    model = Path(folder).name
    inputs = folder / f"{model}_in.csv"
    return (folder / f"{model}.fmu", read_csv(str(folder / f"{model}_ref.csv")),
            read_csv(str(inputs)) if inputs.is_file() else None, read_ref_opt_file(str(folder / f"{model}_ref.opt")))


def validate(folder: Path) -> list[str]:
    """fmpy's checks of a vendor repository's test FMU (model description, _ref.opt, CSVs, sizes)."""
    return validate_test_fmu(str(folder))
