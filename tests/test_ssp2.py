"""SSP 2.0 beside SSP 1.0 in cosim.ssp: the schemas chosen by the file's version, FMI 3.0's
types read onto cosim's kinds (and what is refused), 2.0 written and checked against the
standard's own schemas, and the FMI 3.0 depth loop as an SSP 2.0 archive run to the bits of
the FMI 2.0 loop as SSP 1.0."""

from __future__ import annotations

import re
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from cosim.simulation import Simulation
from cosim.ssp import read_ssd, read_ssp, read_ssv, ssv_xml, write_ssd, write_ssp, write_ssv
from cosim.ssp.common import SCHEMA_DIR
from cosim.system import Connection, Experiment, SystemDescriptionError
from vdsiflc.depth_loop import RECORD, depth_loop_system, scenario_start_values
from vdsiflc.product_fmus import DEFAULT_OUT, build_all
from vdsiflc.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "cosim" / "ssp" / "schema" / "2.0"  # independent of cosim.ssp.common's own constant
SSD_XSD, SSV_XSD = "SystemStructureDescription.xsd", "SystemStructureParameterValues.xsd"
HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
  xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
  name="loop"
  version="{version}">
"""
# A 2.0 file as OMSimulator lays one out: the start values as system-level ParameterBindings
# naming 'component.parameter' inline, every connector typed, the step in its annotation; and
# SSP 2.0's own: FMI 3.0 type names (Float64, Float32, Int32, UInt16, Boolean) and MetaData.
OMS_20 = HEAD.format(version="2.0") + """  <ssd:System name="root">
    <ssd:Connectors>
      <ssd:Connector name="z_ref" kind="input">
        <ssc:Float64 unit="m" />
      </ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="2.0" name="parameters">
            <ssv:Parameters>
              <ssv:Parameter name="controller.h"><ssv:Float64 value="0.01" /></ssv:Parameter>
              <ssv:Parameter name="controller.mode"><ssv:Int32 value="-2" /></ssv:Parameter>
              <ssv:Parameter name="plant.seed"><ssv:UInt16 value="65535" /></ssv:Parameter>
              <ssv:Parameter name="plant.waves"><ssv:Boolean value="true" /></ssv:Parameter>
              <ssv:Parameter name="plant.gain"><ssv:Float32 value="0.5" /></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="controller" type="application/x-fmu-sharedlibrary" source="resources/controller.fmu">
        <ssd:Connectors>
          <ssd:Connector name="z_ref" kind="input"><ssc:Float64 unit="m" /></ssd:Connector>
          <ssd:Connector name="z" kind="input"><ssc:Float64 unit="m" /></ssd:Connector>
          <ssd:Connector name="u" kind="output"><ssc:Float64 unit="rad" /></ssd:Connector>
          <ssd:Connector name="saturated" kind="output"><ssc:Boolean /></ssd:Connector>
          <ssd:Connector name="mode" kind="parameter"><ssc:Int32 /></ssd:Connector>
          <ssd:Connector name="label" kind="parameter"><ssc:String /></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="plant" type="application/x-fmu-sharedlibrary" source="resources/plant.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Float64 unit="rad" /></ssd:Connector>
          <ssd:Connector name="z" kind="output"><ssc:Float64 unit="m" /></ssd:Connector>
          <ssd:Connector name="surfaced" kind="input"><ssc:Boolean /></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="controller" startConnector="u" endElement="plant" endConnector="u" />
      <ssd:Connection startElement="plant" startConnector="z" endElement="controller" endConnector="z" />
      <ssd:Connection startElement="controller" startConnector="saturated" endElement="plant" endConnector="surfaced" />
      <ssd:Connection startConnector="z_ref" endElement="controller" endConnector="z_ref" />
    </ssd:Connections>
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="0.01" relativeTolerance="0.0001" />
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="30.0" />
  <ssc:MetaData kind="general" type="text/plain">
    <ssc:Content>written by hand, as a 2.0 tool would</ssc:Content>
  </ssc:MetaData>
</ssd:SystemStructureDescription>
"""


def xsd(folder: Path, name: str) -> etree.XMLSchema:
    return etree.XMLSchema(file=str(folder / name))


def put(tmp_path: Path, text: str, name: str = "loop.ssd") -> Path:
    (tmp_path / "resources").mkdir(exist_ok=True)
    for fmu in ("controller", "plant"):
        (tmp_path / "resources" / f"{fmu}.fmu").write_bytes(b"")  # read_ssd opens no FMU
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(path: Path, *, validate: bool = True, reader=read_ssd) -> SystemDescriptionError:
    with pytest.raises(SystemDescriptionError) as info:
        reader(path, validate=validate)
    return info.value


# ---------------------------------------------------------------- the schemas


def test_the_shipped_schemas_are_the_tags_and_include_each_other_locally():
    readme = (SHIPPED / "README.txt").read_text()
    assert len(readme.splitlines()) == 3 and "modelica/ssp-standard" in readme and "v2.0" in readme
    assert re.search(r"commit [0-9a-f]{40}", readme)
    assert "BSD 2-Clause" in (SHIPPED / "LICENSE.txt").read_text()
    for f in SHIPPED.glob("*.xsd"):
        text = f.read_text()
        assert "Version: 2.0" in text and "Redistribution and use in source and binary forms" in text, f.name
        for location in re.findall(r'schemaLocation="([^"]*)"', text):
            assert "/" not in location and (SHIPPED / location).is_file(), (f.name, location)  # no network path
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "schema/**/*" in data["cosim.ssp"]


def test_the_handwritten_file_is_valid_ssp_2_0_and_not_ssp_1_0():
    """The facts the reader's choice of schema rests on, checked with lxml alone."""
    doc = etree.fromstring(OMS_20.encode())
    assert xsd(SHIPPED, SSD_XSD).validate(doc)
    assert not xsd(SCHEMA_DIR, SSD_XSD).validate(doc)  # fmpy's 1.0 schemas: version 2.0, MetaData, Float64
    one = etree.fromstring((ROOT / "models" / "uuv_depth_loop.ssd").read_bytes())
    assert xsd(SHIPPED, SSD_XSD).validate(one) and xsd(SCHEMA_DIR, SSD_XSD).validate(one)  # 2.0's accept 1.0


# ---------------------------------------------------------------- reading


def test_a_2_0_file_with_fmi3_types_reads_into_the_system(tmp_path):
    system = read_ssd(put(tmp_path, OMS_20))
    assert list(system.components) == ["controller", "plant"]
    assert system.components["controller"].fmu == tmp_path / "resources" / "controller.fmu"
    starts = {n: c.start_values for n, c in system.components.items()}
    assert starts == {"controller": {"h": 0.01, "mode": -2}, "plant": {"seed": 65535, "waves": True, "gain": 0.5}}
    assert [type(starts["controller"][k]) for k in ("h", "mode")] == [float, int]
    assert [type(starts["plant"][k]) for k in ("seed", "waves", "gain")] == [int, bool, float]
    assert system.connections == [Connection(("controller", "u"), ("plant", "u")),
                                  Connection(("plant", "z"), ("controller", "z")),
                                  Connection(("controller", "saturated"), ("plant", "surfaced"))]
    assert system.inputs == {"z_ref": [("controller", "z_ref")]}
    assert system.experiment == Experiment(0.0, 30.0, 0.01)


def test_a_1_0_file_still_reads_and_is_still_held_to_the_1_0_schemas(tmp_path):
    system = read_ssd(ROOT / "models" / "uuv_depth_loop.ssd", fmu_dir=tmp_path)
    assert list(system.components) == ["controller", "plant", "mission"] and len(system.connections) == 4
    one = OMS_20.replace('version="2.0"', 'version="1.0"').replace("Float64", "Real").replace("Int32", "Integer")
    one = re.sub(r"\s*<ssc:MetaData.*</ssc:MetaData>", "", one, flags=re.S)
    one = one.replace("UInt16", "Integer").replace("Float32", "Real")
    assert read_ssd(put(tmp_path, one)).components["plant"].start_values["seed"] == 65535
    with_2_0 = one.replace("<ssc:Real unit=\"rad\" />", "<ssc:Float64 unit=\"rad\" />", 1)
    err = refused(put(tmp_path, with_2_0))
    assert err.headline == "the file is not valid SSP 1.0" and "Float64" in str(err)


def test_an_invalid_2_0_file_is_named_as_such(tmp_path):
    err = refused(put(tmp_path, OMS_20.replace('<ssd:Connector name="z" kind="input">', '<ssd:Connector name="z">')))
    assert err.headline == "the file is not valid SSP 2.0" and "kind" in str(err)


@pytest.mark.parametrize("validate", [True, False])
def test_an_unknown_version_is_refused_naming_it(tmp_path, validate):
    err = refused(put(tmp_path, OMS_20.replace('name="loop"\n  version="2.0"', 'name="loop"\n  version="3.0"')),
                  validate=validate)
    assert "SSP version '3.0' is not supported" in str(err) and "2.0" in str(err) and "1.0" in str(err)
    ssv = tmp_path / "p.ssv"
    ssv.write_bytes(ssv_xml({"k": 1.0}, "p", ssp_version="2.0").replace(b'version="2.0"', b'version="3.0"'))
    assert "SSP version '3.0' is not supported" in str(refused(ssv, validate=validate, reader=read_ssv))


def _parameter(tmp_path, element: str) -> Path:
    return put(tmp_path, re.sub(r'<ssv:Parameter name="plant.seed">.*?</ssv:Parameter>',
                                f'<ssv:Parameter name="plant.seed">{element}</ssv:Parameter>', OMS_20))


@pytest.mark.parametrize("value", ["300", "-1"])
def test_an_integer_outside_its_declared_type_is_refused(tmp_path, value):
    err = refused(_parameter(tmp_path, f'<ssv:UInt8 value="{value}" />'))  # inline: the .ssd schema takes it laxly
    assert f"parameter plant.seed: '{value}' is outside the range of a UInt8 [0, 255]" in str(err)
    ssv = tmp_path / "p.ssv"
    ssv.write_text(f'<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                   f'version="2.0" name="p"><ssv:Parameters><ssv:Parameter name="seed"><ssv:UInt8 value="{value}"/>'
                   '</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
    assert "unsignedByte" in str(refused(ssv, reader=read_ssv))  # the schema's own cause
    assert "outside the range of a UInt8 [0, 255]" in str(refused(ssv, validate=False, reader=read_ssv))
    assert read_ssd(_parameter(tmp_path, '<ssv:UInt8 value="255" />')).components["plant"].start_values["seed"] == 255
    assert "outside the range of an Int8 [-128, 127]" in str(refused(_parameter(tmp_path, '<ssv:Int8 value="128"/>')))


@pytest.mark.parametrize("element,cause", [
    ('<ssv:String value="north" />', "parameter plant.seed is of type String"),
    ('<ssv:Binary value="00ff" />', "parameter plant.seed is of type Binary"),
    ('<ssv:Int32 value="1 2" />', "is an array value (2 elements): array parameters are not supported"),
    ('<ssv:Float32 value="1e39" />', "parameter plant.seed: '1e39' is outside the range of a Float32"),
    ('<ssv:Float64 value="1" /><ssc:Dimension size="1" />', "parameter plant.seed is an array (ssc:Dimension)")])
def test_a_parameter_cosim_cannot_take_is_refused_with_its_cause(tmp_path, element, cause):
    assert cause in str(refused(_parameter(tmp_path, element)))


def test_an_array_or_string_connector_that_is_used_is_refused(tmp_path):
    plant_u = '<ssd:Connector name="u" kind="input"><ssc:Float64 unit="rad" />'
    array = OMS_20.replace(plant_u, plant_u + '<ssc:Dimension size="3" />')
    assert array != OMS_20
    assert "connector plant.u is an array connector (ssc:Dimension): array connectors are not supported" in str(
        refused(put(tmp_path, array)))
    indexed = OMS_20.replace('endConnector="u"', 'endConnector="u" endIndices="1"')
    assert "startIndices/endIndices (array elements) are not supported" in str(refused(put(tmp_path, indexed)))
    string = OMS_20.replace('<ssd:Connector name="saturated" kind="output"><ssc:Boolean />',
                            '<ssd:Connector name="saturated" kind="output"><ssc:String />')
    assert "connector controller.saturated is of type String" in str(refused(put(tmp_path, string)))
    # the String parameter connector 'label' of the file itself is not used: it is no problem (read above)


def test_a_component_without_source_is_refused(tmp_path):
    err = refused(put(tmp_path, OMS_20.replace(' source="resources/plant.fmu"', "")))
    assert "component plant has no source (an architecture placeholder): cosim needs an FMU" in str(err)


# ---------------------------------------------------------------- writing


@pytest.fixture(scope="module")
def loops():
    """The depth loop's FMUs as FMI 2.0 and as FMI 3.0, with the tuning scenario's start values."""
    build_all(), build_all(fmi_version=3)
    values = scenario_start_values(load_scenario("tuning"))
    systems = {}
    for version in (2, 3):
        system = depth_loop_system(DEFAULT_OUT, version)
        for key, value in values.items():
            comp, _, name = key.partition(".")
            system.components[comp].start_values[name] = value
        systems[version] = system
    return systems


def _types(doc: etree._Element) -> set[str]:
    return {etree.QName(e).localname for e in doc.iter() if etree.QName(e).localname in
            ("Real", "Integer", "Boolean", "Float64", "Int32", "Float32", "UInt8")}


def test_write_ssp_2_0_is_valid_against_the_standards_schemas_and_reads_back(loops, tmp_path):
    for fmi, system in loops.items():
        path = write_ssp(system, tmp_path / f"loop{fmi}.ssp", Experiment(0.0, 30.0, 0.01), ssp_version="2.0")
        with zipfile.ZipFile(path) as zf:
            docs = {n: etree.fromstring(zf.read(n)) for n in zf.namelist() if n.endswith((".ssd", ".ssv"))}
        assert sorted(docs) == ["SystemStructure.ssd", "resources/controller.ssv", "resources/mission.ssv",
                                "resources/plant.ssv"]
        for name, doc in docs.items():
            schema = xsd(SHIPPED, SSD_XSD if name.endswith(".ssd") else SSV_XSD)
            assert schema.validate(doc), (name, schema.error_log)
            assert doc.get("version") == "2.0"
        assert _types(docs["SystemStructure.ssd"]) == {"Float64"}  # the loop's connectors are all Float64
        assert _types(docs["resources/plant.ssv"]) == {"Float64", "Int32", "Boolean"}
        back = read_ssp(path)
        assert {n: c.start_values for n, c in back.components.items()} == \
            {n: c.start_values for n, c in system.components.items()}
        assert back.connections == system.connections and back.experiment == Experiment(0.0, 30.0, 0.01)


def test_write_ssd_and_ssv_2_0_validate_and_1_0_is_as_before(loops, tmp_path):
    moved = depth_loop_system(DEFAULT_OUT, 3)  # with its FMUs beside the .ssd, as write_ssd wants them
    for name, comp in moved.components.items():
        (tmp_path / Path(comp.fmu).name).write_bytes(Path(comp.fmu).read_bytes())
        comp.fmu, comp.start_values = tmp_path / Path(comp.fmu).name, dict(loops[3].components[name].start_values)
    moved.inputs["extra"] = [("plant", "strong")]
    two = write_ssd(moved, tmp_path / "two.ssd", Experiment(0.0, 30.0, 0.01), ssp_version="2.0")
    assert xsd(SHIPPED, SSD_XSD).validate(etree.parse(str(two)))
    assert b'version="2.0"' in two.read_bytes() and b"<ssc:Real" not in two.read_bytes()
    assert b'<ssd:Connector name="extra" kind="input">\n        <ssc:Float64/>' in two.read_bytes()
    assert b'<ssv:ParameterSet version="2.0" name="plant" generationTool="cosim">' in two.read_bytes()  # inline
    back = read_ssd(two)
    assert {n: c.start_values for n, c in back.components.items()} == \
        {n: c.start_values for n, c in moved.components.items()} and back.inputs == moved.inputs
    one = write_ssd(moved, tmp_path / "one.ssd", Experiment(0.0, 30.0, 0.01)).read_bytes()
    assert b'version="1.0" name="depth_loop">' in one and b'<ssc:Real unit="m"/>' in one
    assert b"Float64" not in one and b"Int32" not in one and b'version="2.0"' not in one
    values = {"k": 1.25, "mode": 2, "waves": False}
    ssv = write_ssv(tmp_path / "p.ssv", values, "p", ssp_version="2.0")
    assert xsd(SHIPPED, SSV_XSD).validate(etree.parse(str(ssv))) and read_ssv(ssv) == values
    assert ssv_xml(values, "p") == (
        b"<?xml version='1.0' encoding='UTF-8'?>\n<ssv:ParameterSet xmlns:ssv=\"http://ssp-standard.org/SSP1/"
        b'SystemStructureParameterValues" version="1.0" name="p" generationTool="cosim">\n'
        b'  <ssv:Parameters>\n    <ssv:Parameter name="k">\n'
        b'      <ssv:Real value="1.25"/>\n    </ssv:Parameter>\n    <ssv:Parameter name="mode">\n'
        b'      <ssv:Integer value="2"/>\n    </ssv:Parameter>\n    <ssv:Parameter name="waves">\n'
        b'      <ssv:Boolean value="false"/>\n    </ssv:Parameter>\n  </ssv:Parameters>\n</ssv:ParameterSet>\n')
    assert ssv_xml(values, "p", ssp_version="2.0") == ssv_xml(values, "p").replace(b'version="1.0"', b'version="2.0"') \
        .replace(b"ssv:Real", b"ssv:Float64").replace(b"ssv:Integer", b"ssv:Int32")


def test_writing_refuses_an_unknown_version_and_an_integer_beyond_int32(loops, tmp_path):
    for write in (lambda: write_ssp(loops[3], tmp_path / "x.ssp", ssp_version="1.1"),
                  lambda: write_ssd(loops[3], tmp_path / "x.ssd", ssp_version="2"),
                  lambda: write_ssv(tmp_path / "x.ssv", {"k": 1.0}, ssp_version="3.0")):
        with pytest.raises(ValueError, match="ssp_version"):
            write()
    assert not (tmp_path / "x.ssp").exists()
    with pytest.raises(ValueError, match="outside the range of an Int32"):
        ssv_xml({"n": 2**31}, "p", ssp_version="2.0")
    assert b'<ssv:Int32 value="-2147483648"/>' in ssv_xml({"n": -2**31}, "p", ssp_version="2.0")


# ---------------------------------------------------------------- end to end


def test_the_fmi3_loop_as_ssp_2_0_runs_to_the_bits_of_the_fmi2_loop_as_ssp_1_0(loops, tmp_path):
    results = {}
    for fmi, ssp_version in ((2, "1.0"), (3, "2.0")):
        path = write_ssp(loops[fmi], tmp_path / f"loop{fmi}.ssp", ssp_version=ssp_version)
        system = read_ssp(path)
        assert [c.fmi_version for c in system.components.values()] == [fmi] * 3
        with Simulation(system, 0.01, record=RECORD) as sim:
            results[fmi] = sim.run(30.0)
    assert results[2].dtype.names == results[3].dtype.names == ("time", *RECORD)
    assert len(results[2]) == 3001
    for name in results[2].dtype.names:
        assert np.array_equal(results[3][name], results[2][name]), name
    z = results[2]["plant.z"]
    assert z[0] == 0.0 and 5.0 < z[-1] < 25.0  # the tuning dive to 20 m is under way
    with Simulation(depth_loop_system(DEFAULT_OUT, 2), 0.01, record=RECORD) as sim:
        defaults = sim.run(30.0)  # without the archive's start values: another run
    assert not np.array_equal(defaults["plant.z"], z)


@pytest.mark.parametrize("old,new,cause", [
    ('endConnector="surfaced" />', 'endConnector="surfaced"><ssc:BooleanMappingTransformation><ssc:MapEntry '
     'source="true" target="false" /></ssc:BooleanMappingTransformation></ssd:Connection>',
     "connection controller.saturated -> plant.surfaced: transformations are not supported"),
    ("</ssd:ParameterValues>\n", '</ssd:ParameterValues>\n        <ssd:ParameterMapping source="m.ssm" />\n',
     "parameter mappings are not supported"),
    ('<ssv:ParameterSet version="2.0"', '<ssv:ParameterSet version="3.0"', "SSP version '3.0' is not supported"),
    ('<ssd:Connector name="saturated" kind="output"><ssc:Boolean />',
     '<ssd:Connector name="saturated" kind="output"><ssc:Boolean /><ssd:Clock name="tick" />',
     "connector controller.saturated is clocked (ssd:Clock): clocks are not supported")])
def test_other_meanings_cosim_does_not_have_are_refused(tmp_path, old, new, cause):
    assert OMS_20.count(old) == 1
    assert cause in str(refused(put(tmp_path, OMS_20.replace(old, new))))
