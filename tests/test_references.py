"""FMI-LS-REF in every product FMU: the manifest and the experiment files validate against the
standard's schemas, every file they name is in the FMU, and an independent importer (fmpy),
given only what the manifest names, re-runs every smoke-test experiment within the tolerance
the experiment states. Read here with lxml and fmpy alone, not with vdsiflc's own reader."""

from __future__ import annotations

import posixpath
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.util import read_csv
from lxml import etree

from vdsiflc.fmu.ls_ref import FOLDER, MANIFEST, ReferenceError, Related, attach, references_key
from vdsiflc.product_fmus import build_all

SCHEMAS = Path(__file__).resolve().parents[1] / "vdsiflc" / "fmu" / "schema" / "fmi-ls-ref"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
MODELS = ("vdsiflc_controller", "vdsiflc_plant", "vdsiflc_mission")


@pytest.fixture(scope="module")
def product_fmus():
    return {v: build_all(fmi_version=v) for v in (2, 3)}


def _fmus():
    return [(v, m) for v in (2, 3) for m in MODELS]


def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(file=str(SCHEMAS / name))


def _member(base: str, source: str) -> str:
    return posixpath.normpath(posixpath.join(base, source))


@pytest.mark.parametrize("version,model", _fmus())
def test_every_manifest_validates_and_names_only_files_the_fmu_holds(product_fmus, version, model):
    with zipfile.ZipFile(product_fmus[version][model]) as zf:
        names = set(zf.namelist())
        manifest = etree.fromstring(zf.read(MANIFEST))
        assert _schema("fmi3LayeredStandardReferenceManifest.xsd").validate(manifest)
        related = manifest.findall("Related")
        for r in related:
            assert _member(FOLDER, r.get("source")) in names, r.get("source")
        roles = {r.get("role") for r in related}
        assert {"experiment/smoke-test", "result", "model", "document"} <= roles
        assert ("parameter" in roles) == (model == "vdsiflc_controller")
        sources = {_member(FOLDER, r.get("source")) for r in related if r.get("role") == "model"}
        assert sources == {n for n in names if n.startswith("sources/")}  # every source file, and only those
        for r in related:
            if r.get("role") == "experiment/smoke-test":
                assert _schema("fmi3LayeredStandardReferenceExperiments.xsd").validate(
                    etree.fromstring(zf.read(_member(FOLDER, r.get("source")))))
        assert "fmi-ls-ref.html" in zf.read("documentation/index.html").decode()
        assert "documentation/fmi-ls-ref.html" in names


def _ssv_values(data: bytes) -> dict:
    values = {}
    for p in etree.fromstring(data).iter(f"{SSV}Parameter"):
        typed = p[0]
        kind, text = etree.QName(typed).localname, typed.get("value")
        values[p.get("name")] = (text == "true" if kind == "Boolean" else int(text) if kind.startswith(("Int", "UInt"))
                                 else float(text))
    return values


def _smoke_tests(fmu: Path, tmp: Path) -> list[dict]:
    """Every smoke-test experiment the manifest names, run with fmpy from its files alone."""
    runs = []
    with zipfile.ZipFile(fmu) as zf:
        manifest = etree.fromstring(zf.read(MANIFEST))
        for r in manifest.findall("Related[@role='experiment/smoke-test']"):
            exp_member = _member(FOLDER, r.get("source"))
            base = posixpath.dirname(exp_member)
            for e in etree.fromstring(zf.read(exp_member)).findall("Experiment"):
                files = {}
                for tag in ("Parameters", "Stimuli", "References"):
                    el = e.find(tag)
                    if el is not None:
                        files[tag] = tmp / f"{e.get('name')}_{tag}"
                        files[tag].write_bytes(zf.read(_member(base, el.get("source"))))
                start = _ssv_values(files["Parameters"].read_bytes()) if "Parameters" in files else {}
                inputs = read_csv(str(files["Stimuli"])) if "Stimuli" in files else None
                reference = read_csv(str(files["References"]))
                result = fmpy.simulate_fmu(str(fmu), start_time=float(e.get("startTime")),
                                           stop_time=float(e.get("stopTime")),
                                           output_interval=float(e.get("stepSize")), start_values=start, input=inputs,
                                           output=list(reference.dtype.names[1:]))
                runs.append(dict(name=e.get("name"), tolerance=float(e.get("tolerance")), start=start,
                                 result=result, reference=reference))
    return runs


@pytest.mark.parametrize("version,model", _fmus())
def test_every_smoke_test_reruns_from_the_manifest_within_its_tolerance(product_fmus, tmp_path, version, model):
    runs = _smoke_tests(product_fmus[version][model], tmp_path)
    assert [r["name"] for r in runs] == (["defaults", "siflc_b"] if model == "vdsiflc_controller" else ["defaults"])
    for run in runs:
        ref, res, tol = run["reference"], run["result"], run["tolerance"]
        assert tol == 1e-6 and len(res) == len(ref)
        np.testing.assert_allclose(res["time"], ref["time"], rtol=0, atol=1e-9)
        for name in ref.dtype.names[1:]:
            scale = np.max(np.abs(ref[name]))
            assert np.all(np.abs(res[name] - ref[name]) <= tol * scale), f"{run['name']} {name}"
        assert sum(np.ptp(ref[n]) > 0 for n in ref.dtype.names[1:]) >= 2  # a test that exercises the FMU
    if model == "vdsiflc_controller":  # the parameter set is SIFLC-B, and it changes what the controller does
        defaults, siflc_b = runs
        assert siflc_b["start"]["mode"] == 1 and siflc_b["start"]["K_s"] == siflc_b["start"]["b"]
        assert np.max(np.abs(siflc_b["reference"]["u"] - defaults["reference"]["u"])) > 0.1


def test_attaching_is_skipped_when_the_fmus_are_as_they_were(product_fmus):
    before = {m: p.read_bytes() for m, p in product_fmus[2].items()}
    again = build_all(fmi_version=2)
    assert {m: p.read_bytes() for m, p in again.items()} == before
    assert len({references_key(p) for p in again.values()}) == 1 and references_key(again["vdsiflc_plant"])


def test_a_manifest_that_names_a_missing_file_or_leaves_the_fmu_is_refused(tmp_path):
    fmu = tmp_path / "m.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", "<fmiModelDescription/>")
    for source, words in (("missing.csv", "does not hold"), ("../../../outside.txt", "leads outside"),
                          ("/etc/passwd", "not a relative path"), ("https://example.org/x", "not a relative path")):
        with pytest.raises(ReferenceError, match=words):
            attach(fmu, {}, [Related(source, "other", "text/plain", "x")], "k")
    with pytest.raises(ReferenceError, match="not valid"):
        attach(fmu, {}, [Related("x", "no-such-role", "text/plain", "x")], "k")
    with zipfile.ZipFile(fmu) as zf:
        assert zf.namelist() == ["modelDescription.xml"]  # a refusal leaves the FMU as it was
