"""What each product FMU carries beside its model, its attachments (FMI-LS-REF's related files,
vdsiflc.fmu.ls_ref): its cross-check experiment as a smoke test, the reference results, the
controller's parameter sets, and the pointers to its sources and documentation.
product_fmus.build_all attaches them after building.

The experiments are the FMI cross-check cases that `vdsiflc export` also writes in the layout of
modelica/fmi-cross-check (vdsiflc.fmu.cross_check): the FMU alone with its default start values
(and, for the controller, each parameter set), the controller's and the plant's inputs taken
from the closed loop of the three FMUs at their defaults (Pareto solution 1 on the paper
mission, sea seed 1), first CHECK_STOP seconds. The references are computed with cosim on this
machine's binary; the other platforms' binaries give the same bits (tests/test_platforms.py)."""

from __future__ import annotations

import hashlib
import html
import tempfile
import zipfile
from pathlib import Path

import numpy as np
from fmpy.util import write_csv

from cosim.simulation import Simulation
from cosim.ssp import ssv_xml
from vdsiflc.declarations import ALL, controller
from vdsiflc.declarations.controller import baseline_of
from vdsiflc.depth_loop import depth_loop_system
from vdsiflc.fmu import cross_check, ls_ref
from vdsiflc.fmu.builder import build_key
from vdsiflc.fmu.ls_ref import EXPERIMENTS_TYPE, FOLDER, Experiment, Related, attach, experiments_xml, references_key
from vdsiflc.paper import pareto_solution

STEP = 0.01  # the controller's sample period: the loop's communication step, as in the export
CHECK_STOP = 30.0  # the controller's and the plant's experiments (their references stay under 1 MB)
MISSION_STEP = 0.1  # the mission source's experiment step, over the whole paper mission
GATE_WINDOW = (10.0, 20.0)  # the internal-wave gate of the plant's inputs
TOLERANCE = 1e-6  # a re-run meets a reference when |y - y_ref| <= TOLERANCE max|y_ref|, per output
EXP_FILE = "smoke-test.exp"


def parameter_sets(model: str) -> list[tuple[str, str, dict]]:
    """(file stem, description, start values) of each parameter set the FMU carries."""
    if model != "vdsiflc_controller":
        return []
    p1 = {"mode": 0, **pareto_solution(1)}
    return [("pareto_solution_1", "VD-SIFLC with Pareto solution 1 of the paper's Table 5 (the FMU's defaults)", p1),
            ("siflc_b", "SIFLC-B, the paper's baseline: SIFLC mode, K_s = b of Pareto solution 1, order 1",
             baseline_of(p1))]


def loop_inputs(out_dir: Path, fmi_version: int) -> dict[str, np.ndarray | None]:
    """Each FMU's experiment inputs (structured: 'time', then one column per input; None: no inputs)."""
    system = depth_loop_system(out_dir, fmi_version)  # the .ssd binds no start values: the FMUs' defaults
    with Simulation(system, STEP, record=["mission.z_ref", "plant.z", "controller.u"]) as sim:
        loop = sim.run(CHECK_STOP)
    t = loop["time"]
    controller = np.zeros(len(t), dtype=[("time", "f8"), ("z_ref", "f8"), ("z", "f8")])
    controller["time"], controller["z_ref"], controller["z"] = t, loop["mission.z_ref"], loop["plant.z"]
    # the plant steps after the controller: over [t_i, t_i + h] it holds the command of row i + 1
    u = np.append(loop["controller.u"][1:], loop["controller.u"][-1])
    a, b = GATE_WINDOW
    ia, ib = int(np.searchsorted(t, a)), int(np.searchsorted(t, b))
    # a step of the gate is two rows with one time (0 then 1 at a, 1 then 0 at b)
    plant = np.zeros(len(t) + 2, dtype=[("time", "f8"), ("u", "f8"), ("strong", "f8")])
    plant["time"] = np.concatenate([t[:ia + 1], t[ia:ib + 1], t[ib:]])
    plant["u"] = np.concatenate([u[:ia + 1], u[ia:ib + 1], u[ib:]])
    plant["strong"] = np.concatenate([np.zeros(ia + 1), np.ones(ib - ia + 1), np.zeros(len(t) - ib)])
    return {"vdsiflc_controller": controller, "vdsiflc_plant": plant, "vdsiflc_mission": None}


ABOUT = {
    "vdsiflc_controller": "The inputs are the depth reference and the depth of a closed-loop run of the three FMUs at "
                          "their defaults; with the defaults the outputs are then those of that run.",
    "vdsiflc_plant": "u is the command of a closed-loop run of the three FMUs at their defaults, held over each "
                     f"step; the internal-wave gate strong is 1 from {GATE_WINDOW[0]:g} s to {GATE_WINDOW[1]:g} s "
                     "(steps: two rows with one time).",
    "vdsiflc_mission": "The paper mission: every reference step and internal-wave window of the defaults.",
}


def _csv(array: np.ndarray) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:  # fmpy's writer takes a file name
        write_csv(Path(tmp) / "data.csv", array)
        return (Path(tmp) / "data.csv").read_bytes()


def _model_files(fmu: Path, model: str, inputs) -> tuple[dict[str, bytes], list[Experiment], list[Related]]:
    """The experiment files of one FMU (by name in FOLDER), its experiments and their entries."""
    stop, step = (ALL[model].default_stop, MISSION_STEP) if inputs is None else (CHECK_STOP, STEP)
    files, experiments, related = {}, [], []
    if inputs is not None:
        files[f"{model}_in.csv"] = _csv(inputs)
        related.append(Related(f"{model}_in.csv", "other", "text/csv", "the inputs of the experiments of "
                               f"{EXP_FILE} (a value holds from its row on; two rows with one time are a step)"))
    runs = [("defaults", None, {}, f"{model}_ref.csv", "the FMU's default start values")]
    for stem, description, values in parameter_sets(model):
        files[f"{stem}.ssv"] = ssv_xml(values, stem, description, ssp_version="2.0")
        related.append(Related(f"{stem}.ssv", "parameter", "application/x-ssp-parameter-set", description))
        if any(ALL[model].variable(k).start != v for k, v in values.items()):  # not the defaults: a run of its own
            runs.append((stem, f"{stem}.ssv", values, f"{model}_{stem}_ref.csv", description))
    for name, ssv, values, ref, description in runs:
        case = cross_check.Case(model, stop, step, inputs, ABOUT[model], values)
        files[ref] = _csv(cross_check.reference_result(fmu, case))
        experiments.append(Experiment(name, f"Start values: {description}.", 0.0, stop, step, TOLERANCE,
                                      ref, f"{model}_in.csv" if inputs is not None else None, ssv))
        related.append(Related(ref, "result", "text/csv", f"the reference result of experiment {name} of {EXP_FILE}"))
    return files, experiments, related


_TYPES = {".c": "text/x-c", ".h": "text/x-c", ".xml": "application/xml", ".html": "text/html"}
_WHAT = {"buildDescription.xml": "how to compile the C sources (FMI 3.0 build description)",
         "index.html": "the FMU's documentation: its equations' choices, timing, logging and every variable",
         "fmi-ls-ref.html": "how to run the smoke test and judge its results, and the parameter sets"}


def _fmu_related(members: list[str]) -> list[Related]:
    """The sources (role model) and the documentation (role document) the FMU holds."""
    related = []
    for member in sorted(members):
        top, _, name = member.partition("/")
        if top in ("sources", "documentation") and "/" not in name:
            role = "model" if top == "sources" else "document"
            what = _WHAT.get(name, "a C source file of the FMU (the model description lists those to compile)")
            related.append(Related(f"../../{member}", role, _TYPES.get(Path(name).suffix, "application/octet-stream"),
                                   what))
    return related


def _documentation(model: str, experiments: list[Experiment], sets: list[tuple[str, str, dict]]) -> bytes:
    rows = "".join(f"<tr><td>{e.name}</td><td>{e.start:g}</td><td>{e.stop:g}</td><td>{e.step:g}</td>"
                   f"<td>{e.parameters or 'the defaults'}</td><td>{e.stimuli or 'none'}</td><td>{e.references}</td>"
                   f"</tr>" for e in experiments)
    set_items = "".join(f"<li><code>{stem}.ssv</code>: {html.escape(d)}</li>" for stem, d, _ in sets)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{model}: related files (FMI-LS-REF)</title></head>
<body>
<h1>{model}: related files</h1>
<p>The FMU carries, in <code>{FOLDER}/</code> and named in its manifest <code>fmi-ls-manifest.xml</code>
(FMI-LS-REF), a smoke test to run it in a new simulation environment, the results that test must give,
{"its parameter sets, " if sets else ""}and pointers to its C sources and documentation.</p>
<h2>Smoke test</h2>
<p><code>{EXP_FILE}</code> (EXP format of FMI-LS-REF 1.0.0-alpha.1). {html.escape(ABOUT[model])}
Run each experiment as a co-simulation from its start to its stop time at the fixed communication step
stepSize, with the FMU's default start values and those of its parameter file (applied by name before
initialisation), the inputs of the stimuli file set at every communication point (a value holds from its
row on; at a time with two rows, the second holds from that point), and every output recorded at every
communication point.</p>
<table border="1" cellspacing="0" cellpadding="3">
<tr><th>experiment</th><th>start</th><th>stop</th><th>step</th><th>parameters</th><th>stimuli</th><th>reference</th></tr>
{rows}
</table>
<p>The FMU integrates exactly (no solver tolerance), so the experiment's tolerance, {TOLERANCE:g}, is the
one a re-run must meet its reference to: for every output at every reference time,
|y - y_ref| &lt;= tolerance &times; max |y_ref| of that output over the experiment. The references were
computed with cosim (vdsiflc's co-simulation master) on the x86_64-linux binary; fmpy's simulate_fmu
gives them too, and the other platforms' binaries give the same numbers.</p>
{f"<h2>Parameter sets</h2><ul>{set_items}</ul><p>Each applies as-is (SSP 2.0 .ssv, names as the "
 "FMU's variables).</p>" if sets else ""}
</body></html>
""".encode()


def _code() -> list[str]:
    """Digests of the code that makes the files (this module, the FMI-LS-REF writer, the
    cross-check runner, the parameter sets' definitions): a change to it makes them again."""
    modules = (__file__, ls_ref.__file__, cross_check.__file__, controller.__file__)
    return [hashlib.sha256(Path(m).read_bytes()).hexdigest() for m in modules]


def attach_all(out_dir: Path, fmi_version: int, fmus: dict[str, Path]) -> None:
    """Give every FMU of `fmus` (the three product FMUs of one FMI version, as built in out_dir)
    its attachments, unless each has those of the FMUs as they are."""
    key = hashlib.sha256("\0".join([*(f"{m}:{build_key(fmus[m])}" for m in sorted(fmus)), *_code()]).encode()
                         ).hexdigest()
    if all(references_key(fmu) == key for fmu in fmus.values()):
        return
    inputs = loop_inputs(out_dir, fmi_version)
    for model, fmu in fmus.items():
        files, experiments, related = _model_files(fmu, model, inputs[model])
        files[EXP_FILE] = experiments_xml(f"{model} smoke test", ABOUT[model], experiments)
        related.insert(0, Related(EXP_FILE, "experiment/smoke-test", EXPERIMENTS_TYPE,
                                  f"the cross-check experiments of {model} (start, stop, step, tolerance, inputs, "
                                  "reference results)"))
        with zipfile.ZipFile(fmu) as zf:
            members = [n for n in zf.namelist() if not n.startswith(FOLDER + "/")]
        doc = "documentation/fmi-ls-ref.html"
        related += _fmu_related(sorted(set(members) | {doc}))
        in_fmu = {f"{FOLDER}/{name}": data for name, data in files.items()}
        in_fmu[doc] = _documentation(model, experiments, parameter_sets(model))
        attach(fmu, in_fmu, related, key)
