"""`vdsiflc export`: the export folder runs unmodified in libcosim (a peer master) with the
results of cosim's Jacobi mode; cosim on it gives `vdsiflc simulate`'s results; its
cross-check files pass fmpy's validation and fmpy recomputes every _ref.csv; the same
inputs give the same bytes."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.cross_check.validate_vendor_repo import validate_repo
from lxml import etree
from peer_tools import peer
from peers import libcosim_fmu_run, libcosim_run

from cosim.base.result_folders import MARKER
from cosim.cli import main as cosim_main
from cosim.results import load_csv
from cosim.ssp import NS, OMS_NS, OSP_NS, read_ssp
from vdsiflc.cli import main as vdsiflc_main
from vdsiflc.commands.export import export
from vdsiflc.documents.export_readme import fmpy_ssp_call
from vdsiflc.export_contents import FMPY_SCRIPT, LOOP_FMUS, SSP2_COMPAT_NAME, SSP2_NAME, SSP_NAME
from vdsiflc.fmu.cross_check import validate

SIGNALS = [("plant", "z"), ("plant", "q"), ("controller", "u")]


def read_case(folder: Path) -> tuple[Path, np.ndarray, np.ndarray | None, dict]:
    """(fmu, reference, inputs or None, options) of a cross-check case folder, read back as a
    cross-check tool reads it."""
    from fmpy.util import read_csv, read_ref_opt_file

    model = Path(folder).name
    inputs = folder / f"{model}_in.csv"
    return (folder / f"{model}.fmu", read_csv(str(folder / f"{model}_ref.csv")),
            read_csv(str(inputs)) if inputs.is_file() else None, read_ref_opt_file(str(folder / f"{model}_ref.opt")))


@pytest.fixture(scope="module")
def tuning_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "tuning"
    export(out, "tuning")
    return out


@pytest.fixture(scope="module")
def mission_export(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "mission"
    assert vdsiflc_main(["export", "--out", str(out)]) == 0  # the default scenario: the paper mission
    return out


@pytest.mark.parametrize("which,stop", [("tuning", 120.0), pytest.param("mission", 1440.0, marks=pytest.mark.slow)])
def test_libcosim_runs_the_archive_unmodified_as_cosim_jacobi_does(tuning_export, mission_export, tmp_path,
                                                                   which, stop):
    ssp = (tuning_export if which == "tuning" else mission_export) / SSP_NAME
    out = tmp_path / "jacobi.csv"
    record = [".".join(s) for s in SIGNALS]
    assert cosim_main([str(ssp), "--method", "jacobi", "--record", *record, "--output-file", str(out)]) == 0
    ours = load_csv(out)
    theirs = libcosim_run(ssp, stop, 0.01, SIGNALS)
    assert len(ours) == len(theirs["time"]) == round(stop / 0.01) + 1
    np.testing.assert_allclose(theirs["time"], ours["time"], rtol=0, atol=1e-9)  # libcosim counts in ns
    for name in record:
        np.testing.assert_allclose(theirs[name], ours[name], rtol=0, atol=1e-12, err_msg=name)
    assert np.ptp(ours["plant.z"]) > 15  # the loop dives: a run that does something


def test_cosim_on_the_archive_gives_vdsiflc_simulates_results(tuning_export, tmp_path):
    out = tmp_path / "cosim.csv"
    assert cosim_main([str(tuning_export / SSP_NAME), "--output-file", str(out)]) == 0
    assert vdsiflc_main(["simulate", "--scenario", "tuning", "--no-baseline", "--out", str(tmp_path / "sim")]) == 0
    ours, simulate = load_csv(out), load_csv(tmp_path / "sim" / "results.csv")
    assert len(ours) == len(simulate) == 12001
    for name in simulate.dtype.names:
        np.testing.assert_array_equal(ours[name], simulate[name], err_msg=name)


def test_the_system_file_is_valid_ssp_and_tells_each_master_its_step(tuning_export):
    with zipfile.ZipFile(tuning_export / SSP_NAME) as zf:
        names = sorted(zf.namelist())
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    assert names == ["SystemStructure.ssd", "resources/controller.ssv", "resources/mission.ssv", "resources/plant.ssv",
                     "resources/vdsiflc_controller.fmu", "resources/vdsiflc_mission.fmu", "resources/vdsiflc_plant.fmu"]
    system = read_ssp(tuning_export / SSP_NAME)  # validates SystemStructure.ssd and each .ssv (SSP 1.0 schemas)
    assert (system.experiment.start_time, system.experiment.stop_time, system.experiment.step) == (0.0, 120.0, 0.01)
    assert system.inputs == {} and len(system.connections) == 4  # FMU to FMU only
    assert system.components["mission"].start_values == {"n_ref": 1, "n_windows": 0, "ref_time[1]": 0.0,
                                                          "ref_depth[1]": 20.0}
    assert system.components["controller"].start_values["k"] == 1.5124
    osp = root.find(f"ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
                    f"/{{{OSP_NS}}}Algorithm/{{{OSP_NS}}}FixedStepAlgorithm", NS)
    assert osp.attrib == {"baseStepSize": "0.01", "numWorkerThreads": "0"}
    oms = root.find(f"ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/{{{OMS_NS}}}Annotations/"
                    f"{{{OMS_NS}}}SimulationInformation/{{{OMS_NS}}}FixedStepMaster", NS)
    assert oms.get("stepSize") == "0.01"


def test_cross_check_files_pass_fmpy_validation_and_fmpy_recomputes_each_reference(tuning_export):
    fmu_count, _, problems = validate_repo(str(tuning_export))  # FMI 2.0 (all fmpy's tool checks)
    assert problems == [] and fmu_count == 6
    folders = sorted((tuning_export / "fmus").glob("*/cs/*/vdsiflc/*/*"))
    assert [f.parts[-6] for f in folders] == ["2.0"] * 3 + ["3.0"] * 3
    for folder in folders:
        assert validate(folder) == [], folder  # the same checks, called per folder: FMI 3.0 too
        fmu, ref, inputs, opt = read_case(folder)
        assert (inputs is None) == (folder.name == "vdsiflc_mission")
        # an independent importer: fmpy, with the options and inputs of the files only
        result = fmpy.simulate_fmu(str(fmu), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                                   output_interval=opt["StepSize"], input=inputs, output=list(ref.dtype.names[1:]))
        assert len(result) == len(ref) == round(opt["StopTime"] / opt["StepSize"]) + 1
        for name in ref.dtype.names[1:]:
            np.testing.assert_allclose(result[name], ref[name], rtol=0, atol=1e-12, err_msg=f"{folder} {name}")
        assert any(np.ptp(ref[n]) > 0 for n in ref.dtype.names[1:])


def test_the_plant_reference_sees_its_internal_wave_gate(tuning_export):
    folder = next((tuning_export / "fmus").glob("2.0/cs/*/vdsiflc/*/vdsiflc_plant"))
    _, ref, inputs, _ = read_case(folder)
    t = ref["time"]
    gate = inputs["strong"][np.searchsorted(inputs["time"], t + 1e-9, side="right") - 1]  # at each point
    assert gate.sum() == 1000 and np.all(gate[(t >= 10.0 - 1e-9) & (t < 20.0 - 1e-9)] == 1.0)
    # outputs at t are after the step from t - h, which held the gate of t - h:
    # d = d_wave + strong d_strong with that gate
    inside = np.r_[False, gate[:-1] == 1.0]
    np.testing.assert_allclose(ref["d"], ref["d_wave"] + np.where(inside, ref["d_strong"], 0.0), rtol=1e-12, atol=1e-15)


def test_same_inputs_same_bytes_and_checksums_hold(tuning_export, tmp_path):
    again = tmp_path / "again"
    export(again, "tuning")
    first = {p.relative_to(tuning_export): p.read_bytes() for p in tuning_export.rglob("*") if p.is_file()}
    second = {p.relative_to(again): p.read_bytes() for p in again.rglob("*") if p.is_file()}
    assert first.keys() == second.keys() and all(first[k] == second[k] for k in first)
    listed = {}
    for line in (tuning_export / "SHA256SUMS").read_text().splitlines():
        digest, name = line.split("  ", 1)
        listed[name] = digest
    # every file but the checksums themselves and the folder's marker (cosim.base.result_folders: what export wrote)
    assert set(listed) == {k.as_posix() for k in first} - {"SHA256SUMS", MARKER}
    for name, digest in listed.items():
        assert hashlib.sha256((tuning_export / name).read_bytes()).hexdigest() == digest


def test_the_readmes_libcosim_snippet_runs_quietly(tuning_export):
    """The README's libcosim code, as a user pastes it, in the export folder: it runs the archive to
    its stop time and prints a few lines, not libcosim's log of every step."""
    import re

    md = (tuning_export / "README.md").read_text()
    code = next(c for c in re.findall(r"```\n(.*?)```", md, re.S) if "libcosimpy" in c)
    done = subprocess.run([sys.executable, "-c", code + "\nprint(execution.status().current_time)"],
                          cwd=tuning_export, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert int(done.stdout.split()[-1]) == 120 * 10**9  # nanoseconds: the scenario's stop time
    assert len((done.stdout + done.stderr).splitlines()) < 20


def test_the_readmes_fmpy_command_for_the_loop_fmu_runs(tuning_export):
    """The README's lines for the loop as one FMU (fmpy here; OMSimulator, where installed, below,
    with the FMI 3.0 archive OMSimulator reads), as a user pastes them, in the export folder."""
    import re
    import shlex

    md = (tuning_export / "README.md").read_text()
    fmpy_line = next(c for c in re.findall(r"```\n(.*?)```", md, re.S) if LOOP_FMUS[2] in c).strip().splitlines()[0]
    done = subprocess.run([sys.executable, *shlex.split(fmpy_line)[1:]], cwd=tuning_export, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0 and "120.0" in done.stdout, done.stderr[-2000:]  # the last row: the stop time


def test_the_readmes_omsimulator_commands_for_the_loop_fmu_and_the_compat_archive_run(tuning_export, tmp_path):
    import re
    import shlex

    md = (tuning_export / "README.md").read_text()
    oms_line = next(c for c in re.findall(r"```\n(.*?)```", md, re.S) if LOOP_FMUS[2] in c).strip().splitlines()[1]
    oms = next(c for c in re.findall(r"```\n(.*?)```", md, re.S) if SSP2_COMPAT_NAME in c).strip()
    for line in (oms_line, oms):
        words = shlex.split(line)
        assert words[0] == "OMSimulator" and (tuning_export / words[1]).is_file()
        done = subprocess.run([str(peer("OMSimulator")), str(tuning_export / words[1]), *words[2:]], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0 and "error" not in done.stdout, done.stdout[-2000:]


def test_the_readme_names_every_file_and_how_to_run_the_archive(tuning_export):
    md, page = (tuning_export / "README.md").read_text(), (tuning_export / "README.html").read_text()
    for text in (md, page):
        for needle in (SSP_NAME, SSP2_NAME, FMPY_SCRIPT, "SHA256SUMS", "cosim uuv_depth_loop.ssp", "from_ssp_file",
                       "OMSimulator", "simulate_ssp", "vdsiflc_mission", "z_ref", "Jacobi", "fmi-ls-ref"):
            assert needle in text, needle
    assert str(tuning_export) not in md  # nothing in it depends on where it was written


def test_export_refuses_to_replace_a_folder_that_is_not_an_export(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    assert vdsiflc_main(["export", "--out", str(tmp_path / "mine"), "--scenario", "tuning"]) == 2
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "precious"


SSP2_SCHEMAS = Path(__file__).resolve().parents[1] / "cosim" / "ssp" / "schema" / "2.0"


def test_the_ssp2_archive_of_the_fmi3_fmus_validates_and_gives_the_ssp1_archives_results(tuning_export, tmp_path):
    with zipfile.ZipFile(tuning_export / SSP2_NAME) as zf:
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
        assert etree.XMLSchema(file=str(SSP2_SCHEMAS / "SystemStructureDescription.xsd")).validate(ssd)
        assert ssd.get("version") == "2.0"
        types = {etree.QName(t).localname for t in ssd.iterfind(".//ssd:Connector/*", NS)}
        assert types == {"Float64"}  # every connector of the loop is a Float64 in FMI 3.0
        for member in (n for n in zf.namelist() if n.endswith(".ssv")):
            ssv = etree.fromstring(zf.read(member))
            assert etree.XMLSchema(file=str(SSP2_SCHEMAS / "SystemStructureParameterValues.xsd")).validate(ssv)
            assert {etree.QName(t).localname for t in ssv.iterfind(".//ssv:Parameter/*", NS)} <= {
                "Float64", "Int32", "Boolean"}
        for member in (n for n in zf.namelist() if n.endswith(".fmu")):
            with zipfile.ZipFile(zf.open(member)) as fmu:
                assert b'fmiVersion="3.0"' in fmu.read("modelDescription.xml")
    runs = {}
    for name in (SSP_NAME, SSP2_NAME):
        out = tmp_path / f"{name}.csv"
        assert cosim_main([str(tuning_export / name), "--output-file", str(out)]) == 0
        runs[name] = load_csv(out)
    assert runs[SSP_NAME].dtype.names == runs[SSP2_NAME].dtype.names and len(runs[SSP_NAME]) == 12001
    for column in runs[SSP_NAME].dtype.names:
        np.testing.assert_array_equal(runs[SSP2_NAME][column], runs[SSP_NAME][column], err_msg=column)


def _jacobi(ssp: Path, out: Path) -> np.ndarray:
    assert cosim_main([str(ssp), "--method", "jacobi", "--output-file", str(out)]) == 0
    return load_csv(out)


def test_run_with_fmpy_gives_the_jacobi_masters_results_bit_for_bit(tuning_export, tmp_path):
    """The shipped script, with fmpy alone (no vdsiflc or cosim imported), in the export folder."""
    done = subprocess.run([sys.executable, "-I", FMPY_SCRIPT, SSP_NAME, "--output", str(tmp_path / "fmpy.csv")],
                          cwd=tuning_export, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    ours, theirs = _jacobi(tuning_export / SSP_NAME, tmp_path / "jacobi.csv"), load_csv(tmp_path / "fmpy.csv")
    assert ours.dtype.names == theirs.dtype.names and len(theirs) == 12001
    for column in ours.dtype.names:
        np.testing.assert_array_equal(theirs[column], ours[column], err_msg=column)


@pytest.mark.slow  # fmpy's SSP master over the paper mission: ~12 s
def test_the_readmes_fmpy_ssp_call_differs_as_it_says(mission_export, tmp_path, monkeypatch):
    """The README's simulate_ssp call, run as printed: its results differ from the Jacobi masters'
    from the first step to about the end of the first block (300 s), by what the README says, and
    after it z is theirs bit for bit, u and q within 1e-15 of their range."""
    monkeypatch.chdir(mission_export)
    scope = {}
    exec(fmpy_ssp_call(1440.0), scope)
    r, ours = scope["result"], _jacobi(mission_export / SSP_NAME, tmp_path / "jacobi.csv")
    assert len(r) == len(ours)  # it steps while t < stop, t += h: one step past the stop time
    last, biggest, t = 0.0, {}, ours["time"][1:]
    for name in ("plant.z", "plant.q", "controller.u"):
        diff = np.abs(r[name][:-1] - ours[name][1:])  # fmpy's row k is cosim's row k + 1
        scale = np.abs(ours[name]).max()
        assert t[np.flatnonzero(diff)[0]] == 0.01  # from the first step on
        last = max(last, t[np.flatnonzero(diff > 1e-9 * scale)[-1]])
        biggest[name] = diff.max()
        late = diff[t > 300.1]
        assert np.all(late == 0) if name == "plant.z" else late.max() <= 1e-15 * scale, (name, late.max())
    assert 100.0 < last < 300.1 and round(biggest["controller.u"], 1) == 6.1
    assert round(biggest["plant.z"], 2) == 0.04


def test_two_exports_of_the_same_inputs_hash_alike(tmp_path):
    """What the export's README promises: the same inputs give the same bytes (also its marker),
    two fresh exports compared path by path, folders included."""
    from cli_runs import tree

    a, b = tmp_path / "a", tmp_path / "b"
    export(a, "tuning")
    export(b, "tuning")
    digest = lambda d: {k: hashlib.sha256(v).hexdigest() for k, v in tree(d).items()}
    assert digest(a) == digest(b)


# ------------------------------------------------ the loop as one FMU, the FMI 3.0 loop OMSimulator runs


def _cosim(ssp: Path, method: str, tmp_path: Path) -> np.ndarray:
    out = tmp_path / f"{ssp.stem}_{method}.csv"
    assert cosim_main([str(ssp), "--method", method, "--output-file", str(out)]) == 0
    return load_csv(out)


def test_the_compat_archive_is_valid_ssp_2_0_in_real_and_integer_with_the_same_results(tuning_export, tmp_path):
    compat = tuning_export / SSP2_COMPAT_NAME
    read_ssp(compat)  # validated against the SSP 2.0 schemas
    with zipfile.ZipFile(compat) as zf:
        texts = [zf.read(n).decode() for n in zf.namelist() if n.endswith((".ssd", ".ssv"))]
        assert zf.namelist() == zipfile.ZipFile(tuning_export / SSP2_NAME).namelist()
    assert all('version="2.0"' in t for t in texts)
    assert not [t for t in texts if "Float64" in t or "Int32" in t]
    assert any("ssc:Real" in t for t in texts) and any("ssv:Integer" in t for t in texts)
    for method in ("gauss-seidel", "jacobi"):
        ours, theirs = _cosim(tuning_export / SSP_NAME, method, tmp_path), _cosim(compat, method, tmp_path)
        for name in ours.dtype.names:
            np.testing.assert_array_equal(theirs[name], ours[name], err_msg=name)


@pytest.mark.parametrize("version", [2, 3])
def test_the_loop_fmu_gives_the_archives_gauss_seidel_results_in_fmpy(tuning_export, tmp_path, version):
    ours = _cosim(tuning_export / SSP_NAME, "gauss-seidel", tmp_path)
    names = [n for n in ours.dtype.names if n != "time"]
    theirs = fmpy.simulate_fmu(str(tuning_export / LOOP_FMUS[version]), output_interval=0.01, output=names)
    assert len(theirs) == len(ours) == 12001
    for name in names:
        np.testing.assert_array_equal(theirs[name], ours[name], err_msg=name)


def test_libcosim_runs_the_loop_fmu_as_cosim_gauss_seidel_runs_the_archive(tuning_export, tmp_path):
    ours = _cosim(tuning_export / SSP_NAME, "gauss-seidel", tmp_path)
    record = [".".join(s) for s in SIGNALS]
    theirs = libcosim_fmu_run(tuning_export / LOOP_FMUS[2], 120.0, 0.01, record)
    np.testing.assert_allclose(theirs["time"], ours["time"], rtol=0, atol=1e-9)  # libcosim counts in ns
    for name in record:
        np.testing.assert_array_equal(theirs[f"fmu.{name}"], ours[name], err_msg=name)


def _omsimulator(target: Path, stop: float, tmp_path: Path) -> dict:
    from interop.run_peers import read_dymola_mat

    done = subprocess.run([str(peer("OMSimulator")), str(target), f"--stopTime={stop:g}", "--resultFile=res.mat"],
                          cwd=tmp_path, capture_output=True, text=True)
    errors = [line for line in (done.stdout + done.stderr).splitlines() if line.startswith("error")]
    assert done.returncode == 0 and not errors, (done.returncode, errors[:5])
    r = read_dymola_mat(tmp_path / "res.mat")
    keep = np.r_[np.flatnonzero(np.diff(r["time"]) != 0), len(r["time"]) - 1]  # each time twice: the later row
    return {k: v[keep] for k, v in r.items() if len(v) == len(r["time"])}  # parameters: two values


@pytest.mark.parametrize("target,method", [(SSP2_COMPAT_NAME, "jacobi"), (LOOP_FMUS[2], "gauss-seidel"),
                                           (LOOP_FMUS[3], "gauss-seidel")])
def test_omsimulator_runs_the_fmi3_compat_archive_and_the_loop_fmus(tuning_export, tmp_path, target, method):
    r = _omsimulator(tuning_export / target, 120.0, tmp_path)
    ours = _cosim(tuning_export / SSP_NAME, method, tmp_path)
    n = len(ours)
    assert len(r["time"]) in (n, n + 1)  # its t += h may end short of the stop time: then one more, tiny step
    np.testing.assert_allclose(r["time"][:n], ours["time"], rtol=0, atol=1e-9)
    for name in [".".join(s) for s in SIGNALS]:
        column = next(k for k in r if k.endswith(name))
        # the last step is from its sum of steps to the stop time: a step a rounding off h, which
        # the archive's plant integrates as given (the loop FMU keeps to its grid)
        np.testing.assert_array_equal(r[column][:n - 1], ours[name][:n - 1], err_msg=name)
        np.testing.assert_allclose(r[column][n - 1], ours[name][n - 1], rtol=0, atol=1e-9, err_msg=name)
