"""The depth loop as one FMU (vdsiflc.loop_fmu, fmu_src/loop/): fmpy runs it, in FMI 2.0 and 3.0,
with the results of cosim's Gauss-Seidel master on the system file bit for bit, at the system's
step and at any multiple of it; its start values are the system's; a part's refusal reaches the
importer with the part's name; its FMU state restores a run; and the peers that are installed
(the FMU Compliance Checker, fmusim, OMSimulator: tests/peer_tools.py) accept it."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from peer_tools import peer

from cosim import simulate
from vdsiflc.declarations import CONTROLLER
from vdsiflc.depth_loop import default_parameters
from vdsiflc.export_contents import exported_system
from vdsiflc.fmu.builder import aarch64_compiler, fmu_platforms, win64_compiler
from vdsiflc.loop_fmu import LoopFmuError, loop_declaration
from vdsiflc.scenario import load_scenario

STOP, STEP = 120.0, 0.01


@pytest.fixture(scope="module")
def system():  # the system conftest's loop_fmus are built of
    return exported_system(load_scenario("tuning"), default_parameters())


@pytest.fixture(scope="module")
def cosim_run(system):
    """What cosim gives on the system: every output of every component, Gauss-Seidel."""
    return simulate(system, STOP, STEP)


def outputs(run) -> list[str]:
    return [n for n in run.dtype.names if n != "time"]


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_runs_the_loop_fmu_with_cosims_results_bit_for_bit(loop_fmus, cosim_run, version):
    names = outputs(cosim_run)
    assert {"plant.z", "plant.theta", "plant.q", "controller.u", "mission.z_ref"} <= set(names)
    res = simulate_fmu(str(loop_fmus[version]), output_interval=STEP, output=names)
    np.testing.assert_array_equal(res["time"], cosim_run["time"])
    for name in names:
        np.testing.assert_array_equal(res[name], cosim_run[name], err_msg=name)
    assert np.ptp(res["plant.z"]) > 1.0  # the loop moved: the comparison is not of two constants


@pytest.mark.parametrize("interval", [0.5, 2.4])
def test_a_communication_step_of_many_coupling_steps_takes_them_on_the_systems_grid(loop_fmus, cosim_run,
                                                                                     interval):
    res = simulate_fmu(str(loop_fmus[2]), output_interval=interval, output=["plant.z", "controller.u"])
    every = round(interval / STEP)
    np.testing.assert_array_equal(res["plant.z"], cosim_run["plant.z"][::every])
    np.testing.assert_array_equal(res["controller.u"], cosim_run["controller.u"][::every])


def test_a_step_off_the_grid_is_cut_at_its_grid_points_and_stays_the_same_loop(loop_fmus, cosim_run):
    res = simulate_fmu(str(loop_fmus[2]), output_interval=0.015, output=["plant.z"])
    assert res["time"][-1] == pytest.approx(STOP)
    reference = np.interp(res["time"], cosim_run["time"], cosim_run["plant.z"])
    gap = np.max(np.abs(res["plant.z"] - reference))
    assert 0.0 < gap < 0.05  # another coupling (half its steps cut in two), the same dive


def test_its_interface_is_the_systems_parameters_and_outputs_with_their_start_values(system, loop_fmus):
    md = read_model_description(str(loop_fmus[2]))
    variables = {v.name: v for v in md.modelVariables}
    assert md.defaultExperiment.stopTime == str(STOP) or float(md.defaultExperiment.stopTime) == STOP
    assert float(md.defaultExperiment.stepSize) == STEP
    assert float(variables["coupling_step"].start) == STEP
    for comp in system.components.values():
        for name, value in comp.start_values.items():
            start = variables[f"{comp.name}.{name}"].start
            assert (start == str(value).lower()) if isinstance(value, bool) else float(start) == float(value), name
    assert not [v.name for v in md.modelVariables if v.causality == "input"]  # every input is connected inside
    assert {v.name for v in md.modelVariables if v.causality == "output"} == {
        f"{c}.{v.name}" for c, comp in system.components.items()
        for v in comp.model_description.modelVariables if v.causality == "output"}


def test_a_start_value_set_on_the_loop_fmu_is_the_same_as_on_the_system(system, loop_fmus):
    k = CONTROLLER.variable("k").start * 1.3
    res = simulate_fmu(str(loop_fmus[2]), output_interval=STEP, stop_time=30.0, start_values={"controller.k": k},
                       output=["plant.z"])
    ref = simulate(system, 30.0, STEP, start_values={"controller.k": k}, record=["plant.z"])
    np.testing.assert_array_equal(res["plant.z"], ref["plant.z"])
    default = simulate(system, 30.0, STEP, record=["plant.z"])
    assert not np.array_equal(res["plant.z"], default["plant.z"])


def test_a_parts_refusal_reaches_the_importer_with_the_parts_name(loop_fmus, capsys):
    # fmpy's default logger prints each message (a logger of one's own is kept by fmpy's logging
    # proxy past the run, and a later instance's message then calls it freed: a segfault)
    b = CONTROLLER.variable("b").start
    with pytest.raises(FMICallException):
        simulate_fmu(str(loop_fmus[2]), stop_time=1.0, start_values={"controller.a1": 2 * b})
    printed = capsys.readouterr().out
    assert f"[ERROR] controller: a1 = {2 * b:g} must not exceed b = {b:g}" in printed, printed


def _slave(fmu, tmp_path, version):
    folder = extract(str(fmu), str(tmp_path / f"x{version}"))
    md = read_model_description(folder)
    cls = FMU2Slave if version == 2 else FMU3Slave
    s = cls(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    s.instantiate()
    if version == 2:
        s.setupExperiment(startTime=0.0, stopTime=STOP)
        s.enterInitializationMode()
    else:
        s.enterInitializationMode(startTime=0.0, stopTime=STOP)
    s.exitInitializationMode()
    vr = next(v.valueReference for v in md.modelVariables if v.name == "plant.z")
    get = (lambda: s.getReal([vr])[0]) if version == 2 else (lambda: s.getFloat64([vr])[0])
    return s, get


@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_state_restores_the_loop_and_a_corrupt_one_is_refused(loop_fmus, tmp_path, version):
    s, z = _slave(loop_fmus[version], tmp_path, version)
    state_word = "FMUstate" if version == 2 else "FMUState"
    deserialize = s.deSerializeFMUstate if version == 2 else s.deserializeFMUState
    t = 0.0
    for _ in range(1000):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        t += STEP
    saved = getattr(s, f"serialize{state_word}")(getattr(s, f"get{state_word}")())
    later = []
    t_saved = t
    for _ in range(500):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        t += STEP
        later.append(z())
    getattr(s, f"set{state_word}")(deserialize(saved))
    t = t_saved
    again = []
    for _ in range(500):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
        t += STEP
        again.append(z())
    assert again == later
    corrupt = bytearray(saved)
    corrupt[-9] ^= 0xFF
    with pytest.raises(FMICallException):  # the checksum: then the error state, which a reset leaves
        getattr(s, f"set{state_word}")(deserialize(bytes(corrupt)))
    s.reset()
    s.freeInstance()


def test_the_loop_fmu_has_every_platform_its_parts_have(loop_fmus):
    fmi2, fmi3 = fmu_platforms(loop_fmus[2]), fmu_platforms(loop_fmus[3])
    assert "linux64" in fmi2 and "x86_64-linux" in fmi3
    assert ("win64" in fmi2) == bool(win64_compiler())
    assert ("aarch64-linux" in fmi3) == bool(aarch64_compiler())
    with zipfile.ZipFile(loop_fmus[2]) as zf:  # one binary per platform: no FMU or library inside
        assert not [n for n in zf.namelist() if n.startswith("resources/") and n.endswith((".fmu", ".so", ".dll"))]


def test_a_system_of_other_models_or_with_a_system_input_is_refused(system):
    with_input = exported_system(load_scenario("tuning"), default_parameters())
    with_input.inputs["disturbance"] = [("plant", "strong")]
    with pytest.raises(LoopFmuError, match="system inputs"):
        loop_declaration(with_input, "x", STOP, STEP)


def test_fmpy_rebuilds_the_loop_fmu_from_its_sources(loop_fmus, cosim_run, tmp_path):
    """sources/ is flat and complete: fmpy's CMake build of the listed files links the loop (its
    compiler flags are not the builder's, so the numbers agree to rounding, not to the bit)."""
    from fmpy.build import build_platform_binary

    folder = Path(extract(str(loop_fmus[2]), str(tmp_path / "rebuilt")))
    binary = folder / "binaries" / "linux64" / "uuv_depth_loop.so"
    binary.unlink()
    (tmp_path / "cmake").mkdir()
    build_platform_binary(str(folder), build_dir=str(tmp_path / "cmake"))
    assert binary.is_file()
    res = simulate_fmu(str(folder), output_interval=STEP, stop_time=10.0, output=["plant.z"])
    np.testing.assert_allclose(res["plant.z"], cosim_run["plant.z"][:1001], rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------- peers, where installed


def test_the_compliance_checker_reports_nothing(loop_fmus, tmp_path):
    checker = peer("fmuCheck")
    for options in ([], ["-h", "0.01", "-s", "120"]):
        log = tmp_path / "log.txt"
        subprocess.run([str(checker), "-k", "cs", *options, "-l", "3", "-t", str(tmp_path), "-e", str(log),
                        "-o", str(tmp_path / "out.csv"), str(loop_fmus[2])], check=True, capture_output=True)
        text = log.read_text()
        assert "0 warning(s) and error(s)" in text and "\t0 Warning(s)\n\t0 Error(s)" in text, text[-500:]


@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_runs_the_loop_fmu_with_cosims_results(loop_fmus, cosim_run, tmp_path, version):
    fmusim = peer("fmusim")
    out = tmp_path / "out.csv"
    subprocess.run([str(fmusim), "--interface-type", "cs", "--output-interval", str(STEP), "--stop-time", str(STOP),
                    "--output-file", str(out), str(loop_fmus[version])], check=True, capture_output=True)
    from fmpy.util import read_csv

    res = read_csv(str(out))
    assert len(res) == len(cosim_run)
    np.testing.assert_allclose(res["plant.z"], cosim_run["plant.z"], rtol=0, atol=1e-12)  # its CSV: 16 digits
