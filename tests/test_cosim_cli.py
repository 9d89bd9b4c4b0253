"""The general master command `cosim` (console script and `python -m cosim`) and SSP archives:
results equal the Python API's, defaults come from the file, and every bad input is a clear
error with exit status 2 and no traceback."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmu_driver import cli_refused

from cosim.cli import main
from cosim.results import load_csv
from cosim.simulation import simulate
from cosim.ssp import read_ssd, read_ssp, write_ssd, write_ssp
from cosim.system import Experiment, System, SystemDescriptionError
from cosim.timeline import Timeline

RECORD = ["plant.z", "plant.q", "controller.u"]


def beside(fmus, folder: Path) -> dict[str, Path]:
    """The FMUs copied into folder/resources/: a system file names only files inside its folder."""
    (folder / "resources").mkdir(exist_ok=True)
    return {k: Path(shutil.copy(v, folder / "resources")) for k, v in fmus.items()}


def open_loop(fmus) -> System:
    """Controller and plant with the reference and the gate as system inputs (no mission FMU)."""
    s = System("open_loop")
    s.add_component("controller", fmus["vdsiflc_controller"], h=0.01)
    s.add_component("plant", fmus["vdsiflc_plant"], seed=4)
    s.connect("controller.u", "plant.u")
    s.connect("plant.z", "controller.z")
    s.add_input("z_ref", "controller.z_ref")
    s.add_input("strong", "plant.strong")
    s.experiment = Experiment(0.0, 20.0, 0.01)
    return s


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """cosim's main in this process (tests/fmu_driver.run_main); test_the_console_script_is_installed
    and the README's run start real processes."""
    from fmu_driver import run_main

    return run_main(main, args, cwd)


def test_cli_on_an_ssd_with_an_input_file_equals_the_api(fmus, tmp_path):
    system = open_loop(beside(fmus, tmp_path))
    ssd = write_ssd(system, tmp_path / "loop.ssd")
    inputs = tmp_path / "in.csv"
    inputs.write_text('"time","z_ref","strong"\n0.0,20.0,0.0\n8.0,25.0,0.0\n12.0,25.0,1.0\n')
    out = tmp_path / "out.csv"
    done = run_cli(ssd, "--input-file", inputs, "--record", *RECORD, "--start", "controller.k=2.5",
                   "--output-file", out)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(out)
    ours = load_csv(out)
    api = simulate(open_loop(fmus), 20.0, 0.01, record=RECORD, start_values={"controller.k": 2.5},
                   inputs={"z_ref": Timeline.of([(0.0, 20.0), (8.0, 25.0)]),
                           "strong": Timeline.of([(0.0, 0.0), (12.0, 1.0)])})
    assert ours.dtype.names == ("time", *RECORD) and len(ours) == 2001  # DefaultExperiment and step of the file
    for name in ours.dtype.names:
        np.testing.assert_array_equal(ours[name], api[name], err_msg=name)


def test_an_input_file_may_feed_an_unconnected_fmu_input(fmus, tmp_path):
    s = System("plant_only")
    s.add_component("plant", beside(fmus, tmp_path)["vdsiflc_plant"], waves=False)
    ssd = write_ssd(s, tmp_path / "plant.ssd")
    inputs = tmp_path / "in.csv"
    inputs.write_text('"time","plant.u"\n0.0,0.1\n')
    out = tmp_path / "out.csv"
    assert main([str(ssd), "--stop-time", "10", "--step", "0.05", "--input-file", str(inputs),
                 "--record", "plant.u_applied", "--output-file", str(out)]) == 0
    r = load_csv(out)
    assert len(r) == 201 and np.all(r["plant.u_applied"][1:] == 0.1)


def test_ssp_archive_round_trip(fmus, tmp_path):
    system = open_loop(fmus)
    path = write_ssp(system, tmp_path / "loop.ssp")
    back = read_ssp(path)
    assert set(back.components) == {"controller", "plant"} and back.inputs == system.inputs
    assert back.components["plant"].start_values == {"seed": 4}
    assert back.experiment == system.experiment
    assert [(c.source, c.target) for c in back.connections] == [(c.source, c.target) for c in system.connections]
    assert Path(back.components["plant"].fmu).read_bytes() == Path(fmus["vdsiflc_plant"]).read_bytes()
    assert write_ssp(system, tmp_path / "again.ssp").read_bytes() == path.read_bytes()


def _archive(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


@pytest.mark.parametrize("make,words", [
    (lambda p: p / "missing.ssp", ["missing.ssp: no such file"]),
    (lambda p: (p / "junk.ssp").write_bytes(b"not a zip") and p / "junk.ssp", ["not a readable SSP archive"]),
    (lambda p: _archive(p / "empty.ssp", {"readme.txt": b"x"}), ["no SystemStructure.ssd"]),
    (lambda p: _archive(p / "slip.ssp", {"SystemStructure.ssd": b"<x/>", "../evil.fmu": b"x"}), ["outside"]),
    (lambda p: _archive(p / "bad.ssp", {"SystemStructure.ssd": b"<unclosed"}), ["cannot be read as XML"]),
])
def test_bad_files_are_clear_errors(tmp_path, make, words):
    path = make(tmp_path)
    done = run_cli(path, cwd=tmp_path)
    cli_refused(done, *words)
    assert done.stderr.startswith("cosim: ")
    assert not (tmp_path / "../evil.fmu").exists()


@pytest.mark.parametrize("args,words", [
    (["--start", "plant.seed=1.5"], ["--start plant.seed = 1.5: an Integer takes whole numbers only"]),
    (["--start", "plant.waves=yes"], ["--start plant.waves = yes: a Boolean is true or false"]),
    (["--start", "plant.waves=0.5"], ["a Boolean is true or false"]),
    (["--start", "controller.k=abc"], ["--start controller.k = abc: 'abc' is not a number"]),
    (["--start", "controller.mode=2"], ["outside the declared range [0, 1]"]),
    (["--start", "nope.k=1"], ["no component 'nope'"]),
    (["--start", "controller.kk=1"], ["controller has no variable 'kk'"]),
    (["--start", "controller.k"], ["expected component.variable=value"]),
    (["--step", "0"], ["argument --step: 0 must be a positive number"]),
    (["--stop-time", "1.005"], ["not a whole number of steps"]),
    (["--record", "plant.nope"], ["plant has no variable 'nope'"]),
    (["--start", "plant.z=1"], ["--start plant.z=1: plant.z is an output, which takes no start value"]),
    (["--start", "controller.u=1"], ["controller.u is an output, which"]),
    (["--start", "controller.seed=1"], ["controller has no variable 'seed'"]),
])
def test_bad_options_are_clear_errors(fmus, tmp_path, args, words):
    ssd = write_ssd(open_loop(beside(fmus, tmp_path)), tmp_path / "loop.ssd")
    inputs = tmp_path / "in.csv"
    inputs.write_text('"time","z_ref","strong"\n0.0,20.0,0.0\n')
    cli_refused(run_cli(ssd, "--input-file", inputs, *args, cwd=tmp_path), *words)
    assert not list(tmp_path.glob("*_out.csv*"))  # nothing written


def test_missing_signals_and_steps_are_named(fmus, tmp_path):
    system = open_loop(beside(fmus, tmp_path))
    system.experiment = Experiment(0.0, 20.0, None)
    ssd = write_ssd(system, tmp_path / "nostep.ssd")
    assert read_ssd(ssd).experiment.step is None
    cli_refused(run_cli(ssd, cwd=tmp_path), "no fixed-step annotation", "--step")
    cli_refused(run_cli(ssd, "--step", "0.01", cwd=tmp_path), "system input strong has no signal")
    inputs = tmp_path / "in.csv"
    inputs.write_text('"time","z","strong"\n0.0,1.0,0.0\n')
    cli_refused(run_cli(ssd, "--step", "0.01", "--input-file", inputs, cwd=tmp_path), "is neither a system input")


def test_annotations_that_disagree_on_the_step_are_refused(fmus, tmp_path):
    ssd = write_ssd(open_loop(beside(fmus, tmp_path)), tmp_path / "loop.ssd")
    text = ssd.read_text()
    ssd.write_text(text.replace('baseStepSize="0.01"', 'baseStepSize="0.02"'))
    with pytest.raises(SystemDescriptionError, match="different steps"):
        read_ssd(ssd)


def test_the_console_script_is_installed():
    script = Path(sys.executable).parent / "cosim"
    done = subprocess.run([str(script), "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and "--stop-time" in done.stdout and "--method" in done.stdout
