"""The builder: a valid FMU from the declaration, sources that rebuild, deterministic GUIDs,
a C interface that agrees with the XML, and rebuilds only when an input changed."""

import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import replace

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary
from fmpy.validation import validate_fmu
from fmu_driver import run_controller, run_mission, run_plant

from vdsiflc.declarations import ALL, CONTROLLER
from vdsiflc.fmu import c_interface
from vdsiflc.fmu.builder import aarch64_compiler, build_fmu, win64_compiler
from vdsiflc.fmu.declaration import Variable
from vdsiflc.fmu.versions import FMI2


def test_fmpy_validator_finds_no_problem(fmus):
    for path in fmus.values():
        assert validate_fmu(str(path)) == []


def test_fmu_layout(controller_fmu):
    names = zipfile.ZipFile(controller_fmu).namelist()
    assert "modelDescription.xml" in names
    assert "binaries/linux64/vdsiflc_controller.so" in names
    assert "documentation/index.html" in names
    md = read_model_description(str(controller_fmu))
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert set(listed) <= {n[len("sources/"):] for n in names if n.startswith("sources/")}
    assert "sources/model_interface.h" in names and "sources/model.h" in names


def test_simulate_fmu_runs_the_plant(fmus):
    signal = np.array([(0.0, 1.0, 0.0), (60.0, 1.0, 0.0)], dtype=[("time", float), ("u", float), ("strong", float)])
    result = simulate_fmu(str(fmus["vdsiflc_plant"]), stop_time=60.0, output_interval=0.01, input=signal,
                          start_values={"waves": False}, output=["z", "theta_deg"])
    assert result["theta_deg"][-1] == pytest.approx(-2.109, abs=1e-3)  # docs/models.md section 1's open-loop dive


def test_simulate_fmu_runs_it(controller_fmu):
    signal = np.array([(0.0, 20.0, 0.0), (1.0, 20.0, 5.0)], dtype=[("time", float), ("z_ref", float), ("z", float)])
    result = simulate_fmu(str(controller_fmu), stop_time=1.0, output_interval=0.01, input=signal,
                          output=["u", "e"])
    assert len(result) == 101 and np.all(np.isfinite(result["u"]))
    assert result["e"][0] == 20.0


def _signature_run(ident, unzipdir, md):
    """A short run that exercises the model: the controller on a closing depth, the plant in a sea."""
    if ident == "vdsiflc_controller":
        z = 20 * (1 - np.exp(-0.1 * np.arange(500) * 0.01))
        return run_controller(unzipdir, md, 20.0, z)
    if ident == "vdsiflc_mission":  # the paper mission's breakpoints, stepped across all of them
        return run_mission(unzipdir, md, 1440, 1.0)
    return run_plant(unzipdir, md, np.sin(0.01 * np.arange(500)), 0.01, strong=1.0)


@pytest.mark.parametrize("ident", sorted(ALL))
def test_sources_rebuild_with_fmpy_into_a_binary_that_gives_the_same_outputs(fmus, ident, tmp_path):
    assert shutil.which("cmake"), "fmpy.build needs cmake (.ci/run installs it)"
    shipped, rebuilt = tmp_path / "shipped", tmp_path / "rebuilt"
    extract(str(fmus[ident]), str(shipped))
    extract(str(fmus[ident]), str(rebuilt))
    binary = rebuilt / "binaries" / "linux64" / f"{ident}.so"
    binary.unlink()
    (tmp_path / "cmake").mkdir()
    build_platform_binary(str(rebuilt), build_dir=str(tmp_path / "cmake"))
    assert binary.is_file()
    md = read_model_description(str(shipped))
    ours, theirs = _signature_run(ident, shipped, md), _signature_run(ident, rebuilt, md)
    for name, values in ours.items():
        if isinstance(values, np.ndarray):
            np.testing.assert_allclose(theirs[name], values, rtol=1e-12, atol=1e-12, err_msg=name)


def test_guid_is_a_hash_of_the_interface():
    assert CONTROLLER.guid == replace(CONTROLLER).guid
    assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}", CONTROLLER.guid)
    other = replace(CONTROLLER, variables=CONTROLLER.variables[:-1])
    assert other.guid != CONTROLLER.guid
    assert replace(CONTROLLER, sources=CONTROLLER.sources[:1]).guid == CONTROLLER.guid  # not the C code


@pytest.mark.parametrize("ident", sorted(ALL))
def test_c_interface_agrees_with_the_model_description(fmus, ident):
    decl = ALL[ident]
    md = read_model_description(str(fmus[ident]))
    header = c_interface.header(decl, FMI2)
    source = c_interface.source(decl, FMI2)
    vrs = {m.group(1): int(m.group(2)) for m in re.finditer(r"#define VR_(\w+) (\d+)u", header)}
    for v in md.modelVariables:
        c_name = v.name.replace("der(", "der__").replace(")", "").replace("[", "_").replace("]", "").replace(",", "_")
        assert vrs[c_name] == v.valueReference
        row = re.search(r'\{ "' + re.escape(v.name) + r'", (\w+), (\w+), (\w+), offsetof\(ModelVariables, '
                        r'[\w\[\]]+\), ([^,]+), ([^,]+), ([^,}]+) \},', source)
        assert row, v.name
        assert row.group(1) == f"VT_{v.type.upper()}"
        assert row.group(2) == f"CAUS_{v.causality.upper()}"
        c_float = lambda text: float(text.replace("INFINITY", "inf"))
        if v.type == "Boolean":
            assert c_float(row.group(4)) == (1.0 if v.start == "true" else 0.0)
        elif v.start is not None:
            assert c_float(row.group(4)) == float(v.start)
        if v.min is not None:
            assert c_float(row.group(5)) == float(v.min)
        if v.max is not None:
            assert c_float(row.group(6)) == float(v.max)
    assert md.guid in header


def test_model_structure_lists_every_output(controller_md):
    outputs = [v for v in controller_md.modelVariables if v.causality == "output"]
    assert [u.variable for u in controller_md.outputs] == outputs
    assert [u.variable for u in controller_md.initialUnknowns] == outputs
    assert all(u.dependencies == [] for u in controller_md.outputs)


def test_builds_only_what_changed(tmp_path):
    first = build_fmu(CONTROLLER, tmp_path)
    stamp = first.stat().st_mtime_ns
    assert build_fmu(CONTROLLER, tmp_path).stat().st_mtime_ns == stamp  # nothing changed: no build
    changed = replace(CONTROLLER, description="another description")
    build_fmu(changed, tmp_path)
    assert first.stat().st_mtime_ns != stamp
    assert read_model_description(str(first)).description == "another description"


def test_builds_are_reproducible(tmp_path):
    a = build_fmu(CONTROLLER, tmp_path / "a").read_bytes()
    b = build_fmu(CONTROLLER, tmp_path / "b", force=True).read_bytes()
    assert a == b


@pytest.mark.parametrize("kwargs,words", [
    (dict(name="2bad", type="Real", causality="input", variability="continuous", description="", start=0.0),
     "not a structured FMI name"),
    (dict(name="x", type="Real", causality="output", variability="discrete", description="", start=1.0),
     "take no start"),
    (dict(name="x", type="Real", causality="parameter", variability="fixed", description="", start=3.0,
          min=0.0, max=2.0), "outside"),
    (dict(name="x", type="Real", causality="parameter", variability="fixed", description="", start=float("inf")),
     "not finite"),
    (dict(name="x", type="Real", causality="parameter", variability="fixed", description="", start=1.0,
          max=float("inf")), "not finite"),
    (dict(name="x", type="Real", causality="parameter", variability="fixed", description="", start=1.0,
          min=2.0, max=0.0), "exceeds"),
    (dict(name="x", type="Integer", causality="input", variability="continuous", description="", start=0),
     "cannot be continuous"),
    (dict(name="x", type="Real", causality="input", variability="continuous", description=""), "needs a start"),
])
def test_declarations_reject_inconsistent_variables(kwargs, words):
    with pytest.raises(ValueError, match=words):
        Variable(**kwargs)


@pytest.mark.slow  # builds every FMU afresh
def test_build_command_prints_the_fmu_paths(tmp_path):
    out = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "build", "--out", str(tmp_path)],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    platforms = "[linux64, win64]" if win64_compiler() else "[linux64]"
    platforms3 = "[" + ", ".join(sorted(["x86_64-linux"] + ["x86_64-windows"] * bool(win64_compiler())
                                        + ["aarch64-linux"] * bool(aarch64_compiler()))) + "]"
    assert sorted(out) == sorted([f"{tmp_path / f'{ident}.fmu'}  {platforms}" for ident in ALL] +
                                 [f"{tmp_path / 'fmi3' / f'{ident}.fmu'}  {platforms3}" for ident in ALL])
