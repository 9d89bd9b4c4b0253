"""What an .ssd declares is held to the FMUs, as `cosim` reads it: a component, a connector or a
connection given twice is refused, as is a component's connector whose kind is not its FMU
variable's causality, whose type is not the variable's, or that a connection uses without
declaring it; each naming the file, the component and the connector, all at once. Each case
is the depth loop's .ssp as `vdsiflc export` writes it (SSP 1.0 over FMI 2.0, SSP 2.0 over
FMI 3.0), edited; a file that declares every variable runs to the bits of the system built in
Python."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmu_driver import cli_refused, run_main
from lxml import etree

from cosim.cli import main
from cosim.results import load_csv
from cosim.simulation import simulate
from cosim.ssp import write_ssp
from vdsiflc.depth_loop import default_parameters
from vdsiflc.export_contents import exported_system
from vdsiflc.product_fmus import build_all
from vdsiflc.scenario import load_scenario

SSD = "SystemStructure.ssd"
VERSIONS = {"1.0": 2, "2.0": 3}  # SSP version -> the FMI version of its FMUs, as the export ships them
REAL = {"1.0": "Real", "2.0": "Float64"}  # the type write_ssp gives the loop's connectors, and their variables'
INTEGER = {"1.0": "Integer", "2.0": "Int32"}  # the type of the FMUs' Integer parameters, by their SSP version
Z = '<ssd:Connector name="z" kind="output">'  # the plant's depth: connected to the controller's z


def _system(fmi: int):
    return exported_system(load_scenario("tuning"), default_parameters(), fmi_version=fmi)


@pytest.fixture(scope="module")
def ssps(tmp_path_factory) -> dict[str, Path]:
    """The depth loop of the tuning scenario as each SSP version's .ssp."""
    folder = tmp_path_factory.mktemp("ssp")
    for fmi in VERSIONS.values():
        build_all(fmi_version=fmi)
    return {v: write_ssp(_system(fmi), folder / f"loop{v}.ssp", ssp_version=v) for v, fmi in VERSIONS.items()}


def ssd_text(ssp: Path) -> str:
    with zipfile.ZipFile(ssp) as zf:
        return zf.read(SSD).decode()


def with_ssd(ssp: Path, target: Path, text: str) -> Path:
    """A copy of the archive whose .ssd is text."""
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info.filename, text.encode() if info.filename == SSD else src.read(info))
    return target


def edited(ssp: Path, target: Path, *edits: tuple[str, str]) -> Path:
    """A copy of the archive with each (old, new) replaced in its .ssd; each old occurs exactly once."""
    text = ssd_text(ssp)
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return with_ssd(ssp, target, text)


def cosim(path: Path, tmp_path: Path, *args):
    return run_main(main, [path, "--stop-time", "1", "--output-file", tmp_path / "out.csv", *args], cwd=tmp_path)


def plant_z(version: str) -> str:
    """The plant's connector z as write_ssp lays it out."""
    return f'{Z}\n            <ssc:{REAL[version]} unit="m"/>\n          </ssd:Connector>'


def plant_z_as(kind: str, type_: str | None) -> str:
    """The plant's connector z declared of that kind and type (None: no type element)."""
    typed = f"\n            <ssc:{type_}/>" if type_ else ""
    return f'<ssd:Connector name="z" kind="{kind}">{typed}\n          </ssd:Connector>'


def where(ssp_path: Path) -> str:
    return f"{ssp_path}!{SSD}: component plant: connector z"


# ---------------------------------------------------------------- given twice


@pytest.mark.parametrize("version", VERSIONS)
def test_two_components_of_one_name_are_refused_not_the_first_replaced(ssps, tmp_path, version):
    bad = edited(ssps[version], tmp_path / "two.ssp", ('<ssd:Component name="mission"', '<ssd:Component name="plant"'))
    done = cosim(bad, tmp_path)
    cli_refused(done, f"{bad}!{SSD}: component plant: 2 components have this name", "unique within its system")
    assert "has no variable" not in done.stderr  # what the replaced component's connections used to say


def test_a_connector_twice_on_a_component_and_on_the_system_are_refused(ssps, tmp_path):
    z = plant_z("1.0")
    depth = '      <ssd:Connector name="depth" kind="input"><ssc:Real/></ssd:Connector>\n'
    extra = f"\n    <ssd:Connectors>\n{2 * depth}    </ssd:Connectors>"
    bad = edited(ssps["1.0"], tmp_path / "twice.ssp", (z, z + "\n          " + z),
                 ('<ssd:System name="depth_loop">', '<ssd:System name="depth_loop">' + extra))
    cli_refused(cosim(bad, tmp_path), f"{where(bad)}: declared 2 times", "unique within its component",
                f"{bad}!{SSD}: system connector depth: declared 2 times", "unique within its system")


def test_a_connection_listed_twice_is_refused(ssps, tmp_path):
    line = '<ssd:Connection startElement="plant" startConnector="z" endElement="controller" endConnector="z"/>'
    bad = edited(ssps["2.0"], tmp_path / "twice.ssp", (line, line + "\n      " + line))
    done = cosim(bad, tmp_path)
    cli_refused(done, f"{bad}!{SSD}: connection plant.z -> controller.z: listed 2 times")
    assert "already fed by" not in done.stderr


# ---------------------------------------------------------------- declared otherwise than the FMU has it


@pytest.mark.parametrize("version,kind,why", [
    ("1.0", "input", ""), ("1.0", "parameter", ""), ("1.0", "calculatedParameter", ""),
    ("1.0", "inout", "inout is for signal dictionary references"),
    ("2.0", "input", ""), ("2.0", "parameter", ""), ("2.0", "local", ""), ("2.0", "structuralParameter", ""),
    ("2.0", "inout", "inout is for signal dictionary references"),
    ("2.0", "constant", "FMI 2.0 and 3.0 have no causality constant"),
    ("2.0", "unspecified", "an FMU's variable has a causality")])
def test_a_kind_other_than_the_variables_causality_is_refused(ssps, tmp_path, version, kind, why):
    bad = edited(ssps[version], tmp_path / "kind.ssp", (Z, f'<ssd:Connector name="z" kind="{kind}">'))
    cli_refused(cosim(bad, tmp_path), f'{where(bad)} is declared kind="{kind}", but the FMU\'s variable z is an output',
                why)


def test_kinds_ssp_1_0_does_not_have_are_refused_by_its_schema(ssps, tmp_path):
    for kind in ("local", "structuralParameter", "constant", "unspecified"):
        bad = edited(ssps["1.0"], tmp_path / f"{kind}.ssp", (Z, f'<ssd:Connector name="z" kind="{kind}">'))
        cli_refused(cosim(bad, tmp_path), "the file is not valid SSP 1.0", kind)


@pytest.mark.parametrize("version,type_", [("1.0", "Integer"), ("1.0", "Boolean"), ("2.0", "Int32"),
                                           ("2.0", "UInt8"), ("2.0", "Boolean"), ("2.0", "String")])
def test_a_type_other_than_the_variables_is_refused(ssps, tmp_path, version, type_):
    bad = edited(ssps[version], tmp_path / "type.ssp", (plant_z(version), plant_z_as("output", type_)))
    cli_refused(cosim(bad, tmp_path),
                f"{where(bad)} is declared of type {type_}, but the FMU's variable z is of type {REAL[version]}")


@pytest.mark.parametrize("version", VERSIONS)
def test_a_connector_a_connection_uses_must_be_declared(ssps, tmp_path, version):
    bad = edited(ssps[version], tmp_path / "gone.ssp", ("\n          " + plant_z(version), ""))
    cli_refused(cosim(bad, tmp_path), f"{where(bad)} is not declared in its Connectors, but connection plant.z -> "
                "controller.z uses it", "a connection joins declared connectors", "the FMU's variable z is an output")


def test_a_connector_must_name_a_variable_of_the_fmu(ssps, tmp_path):
    bad = edited(ssps["2.0"], tmp_path / "typo.ssp", ('<ssd:Connector name="delta"', '<ssd:Connector name="dleta"'))
    cli_refused(cosim(bad, tmp_path), f"{bad}!{SSD}: component plant: connector dleta names no variable of the FMU "
                "vdsiflc_plant.fmu")


def test_every_problem_is_reported_at_once(ssps, tmp_path):
    u = '<ssd:Connector name="u" kind="input">'
    bad = edited(ssps["1.0"], tmp_path / "all.ssp", (plant_z("1.0"), plant_z_as("input", "Integer")),
                 (f'{u}\n            <ssc:Real unit="rad"/>\n          </ssd:Connector>', ""),
                 ('<ssd:Component name="mission"', '<ssd:Component name="controller"'))
    done = cosim(bad, tmp_path)
    cli_refused(done, f'{where(bad)} is declared kind="input", but the FMU\'s variable z is an output',
                f"{where(bad)} is declared of type Integer, but the FMU's variable z is of type Real",
                "component plant: connector u is not declared in its Connectors, but connection controller.u -> "
                "plant.u uses it", "component controller: 2 components have this name")
    assert done.stderr.count("\n  ") == 4 and "has no variable" not in done.stderr


def test_an_fmu_the_archive_lacks_is_one_problem_not_one_per_connector(ssps, tmp_path):
    bad = tmp_path / "nofmu.ssp"
    with zipfile.ZipFile(ssps["1.0"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            if info.filename != "resources/vdsiflc_plant.fmu":
                dst.writestr(info.filename, src.read(info))
    done = cosim(bad, tmp_path)
    cli_refused(done, "component plant: source 'resources/vdsiflc_plant.fmu'", "has no member")
    assert done.stderr.count("\n  ") == 1


# ---------------------------------------------------------------- correct files run as before


def declare_everything(text: str, system) -> str:
    """The .ssd with every variable of each FMU declared as a connector (the parameters too), of
    the variable's type (SSP 1.0 has FMI 2.0's names, SSP 2.0 FMI 3.0's), but for FMI 3.0's
    independent time, which no SSP connector kind fits, and in SSP 1.0 the locals (the plant's
    Model Exchange states and derivatives), which its connector kinds do not name."""
    root = etree.fromstring(text.encode())
    unfit = {"independent", "local"} if root.get("version") == "1.0" else {"independent"}
    ns = {"ssd": root.nsmap["ssd"], "ssc": root.nsmap["ssc"]}
    for comp in root.iterfind(".//ssd:Component", ns):
        connectors = comp.find("ssd:Connectors", ns)
        have = {c.get("name") for c in connectors}
        md = read_model_description(str(system.components[comp.get("name")].fmu))
        for v in md.modelVariables:
            if v.name not in have and v.causality not in unfit:
                c = etree.SubElement(connectors, f"{{{ns['ssd']}}}Connector", name=v.name, kind=v.causality)
                etree.SubElement(c, f"{{{ns['ssc']}}}{v.type}")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8").decode()


@pytest.mark.parametrize("version", VERSIONS)
def test_a_file_declaring_every_variable_runs_to_the_bits_of_the_system_built_in_python(ssps, tmp_path, version):
    system = _system(VERSIONS[version])
    full = with_ssd(ssps[version], tmp_path / "full.ssp", declare_everything(ssd_text(ssps[version]), system))
    text = ssd_text(full)
    assert 'kind="parameter"' in text and "<ssc:Boolean/>" in text and f"<ssc:{INTEGER[version]}/>" in text
    untyped = edited(ssps[version], tmp_path / "untyped.ssp", (plant_z(version), plant_z_as("output", None)))
    api = simulate(system, 1.0, 0.01)
    for path in (full, untyped):  # a connector's type may be left out (SSP: the variable's is used)
        done = cosim(path, tmp_path)
        assert done.returncode == 0, done.stderr
        ours = load_csv(tmp_path / "out.csv")
        assert len(ours) == 101 and "plant.z" in ours.dtype.names
        for name in ours.dtype.names:
            np.testing.assert_array_equal(ours[name], api[name], err_msg=name)
