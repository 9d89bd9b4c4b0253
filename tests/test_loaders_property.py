"""Property-based tests (Hypothesis) of the loaders: randomly corrupted scenario TOML, .ssv and
.ssd files and random --set strings give a clear error naming their source, or exactly the
values written; never a traceback of another kind, never a changed meaning."""

from __future__ import annotations

import math
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.ssp import read_ssd
from cosim.system import SystemDescriptionError
from vdsiflc.depth_loop import COMPONENTS, SSD, parameter_values
from vdsiflc.paths import MODELS
from vdsiflc.scenario import load_scenario

# derandomize: CI sees the same 80 examples every run (a wider search: raise max_examples locally)
SETTINGS = settings(max_examples=80, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
SCENARIO = (MODELS / "scenarios" / "paper_mission.toml").read_text()
PARAMETERS = [(comp, v) for comp, decl in COMPONENTS.items() for v in decl.variables if v.causality == "parameter"]
NAMES = [v.name if comp == "controller" else f"{comp}.{v.name}" for comp, v in PARAMETERS]

toml_values = st.one_of(
    st.integers(-10**6, 10**6).map(str), st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr),
    st.sampled_from(["true", "false", "nan", "inf", "-inf", '"text"', "[]", "[1.0, 2.0]", "[[1.0, 2.0]]", "{}"]),
    st.text(max_size=8))


@st.composite
def corrupted(draw, text: str) -> str:
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "key", "value", "insert"]))
        line = lines[i]
        if op == "delete":
            lines.pop(i)
            if not lines:
                lines = [""]
        elif op == "key" and "=" in line:
            lines[i] = draw(st.from_regex(r"[a-z_]{1,12}", fullmatch=True)) + " =" + line.split("=", 1)[1]
        elif op == "value" and "=" in line:
            lines[i] = line.split("=", 1)[0] + "= " + draw(toml_values)
        else:
            lines.insert(i, draw(st.text(max_size=20)))
    return "\n".join(lines) + "\n"


def _same(a, b) -> bool:
    return a == b and type(a) is type(b)


@SETTINGS
@given(corrupted(SCENARIO))
def test_a_corrupted_scenario_is_refused_or_read_as_written(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_text(text)
        try:
            sc = load_scenario(path)
        except ValueError as exc:
            assert str(path) in str(exc)  # the error names its file
            return
    data = tomllib.loads(text)  # it loaded: every value is the one written
    assert sc.stop_time == data["stop_time"] and sc.seed == data.get("seed", 1)
    assert sc.times == tuple(float(x) for x in data["reference"]["times"])
    assert sc.depths == tuple(float(x) for x in data["reference"]["depths"])
    windows = data.get("internal_waves", {}).get("windows", [])
    assert sc.windows == tuple(sorted(tuple(float(x) for x in w) for w in windows))
    assert sc.plant == data.get("plant", {}) and sc.z_initial == data.get("z_initial", 0.0)
    assert sc.name == data.get("name", "s") and sc.description == data.get("description", "")


set_texts = st.one_of(
    st.tuples(st.sampled_from(NAMES + ["nope", "plant.nope", "mission.x", "controller.k", ""]),
              st.one_of(toml_values, st.sampled_from(["1", "0", "1.0", "0.5", "2", "-1", "1e60", "12"]))).map(
        lambda kv: f"{kv[0]}={kv[1]}"),
    st.text(max_size=30))


@SETTINGS
@given(set_texts)
def test_a_random_set_string_is_refused_or_taken_exactly(item):
    try:
        values = parameter_values([], [item])
    except ValueError as exc:
        assert "--set" in str(exc)
        return
    (key, value), = values.items()
    name, _, text = item.partition("=")
    comp, v = next((c, v) for c, v in PARAMETERS if (v.name if c == "controller" else f"{c}.{v.name}") ==
                   name.strip().removeprefix("controller.") or (c == "controller" and f"controller.{v.name}" ==
                                                                name.strip()))
    t = text.strip()
    assert t.lower() in ("true", "false") or set(t) <= NUMBER_CHARS  # no 1_5, no other scripts' digits
    if v.type == "Boolean":
        assert _same(value, {"true": True, "false": False, "1": True, "0": False}[t.lower()])
    elif v.type == "Integer":
        assert isinstance(value, int) and value == float(t) and float(t).is_integer()
    else:
        assert isinstance(value, float) and value == float(t) and math.isfinite(value)
    assert v.in_range(float(value)) if v.type != "Boolean" else True


NUMBER_CHARS = set("0123456789+-.eE")
number_texts = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False).map(repr), st.integers().map(str),
    st.from_regex(r"[+-]?[0-9_]{0,4}\.?[0-9_]{0,4}([eE][+-]?[0-9]{1,3})?", fullmatch=True),
    st.text(alphabet="0123456789_.eE+-１２５٣ infa", max_size=10), st.text(max_size=10))


@SETTINGS
@given(number_texts)
def test_number_text_is_the_json_grammar_or_a_little_more_never_other_scripts(text):
    """cosim.base.number_text against independent references: every finite JSON number is taken, with the
    value json reads; whatever is taken is made of ASCII digits, sign, point and exponent only,
    with the value float() gives it, and finite."""
    import json

    from cosim.base.number_text import NumberTextError, parse_number

    try:
        as_json = json.loads(text)
        json_number = isinstance(as_json, (int, float)) and not isinstance(as_json, bool) and math.isfinite(as_json)
    except ValueError:
        json_number = False
    try:
        value = parse_number(text)
    except NumberTextError:
        assert not json_number, text
        return
    t = text.strip(" \t")
    assert set(t) <= NUMBER_CHARS and math.isfinite(value) and value == float(t), text
    if json_number:
        assert value == as_json and type(value) is type(as_json), text


path_parts = st.sampled_from(["a", "b", "..", ".", "", "x.fmu", "C:", "\\", "..\\", "%2e%2e", "~", "\x00", " "])
references = st.one_of(st.lists(path_parts, max_size=6).map("/".join), st.text(max_size=12),
                       st.lists(path_parts, max_size=4).map(lambda p: "/" + "/".join(p)))


@SETTINGS
@given(references)
def test_a_path_a_system_file_names_is_refused_or_stays_inside(reference):
    """cosim.base.archives.inside against os.path: a path it takes lies inside the root after
    normalisation; what it refuses is absolute, has a backslash, a colon or a control
    character (C0, DEL or C1), or climbs out (checked by os.path.normpath, an independent resolver)."""
    import os

    from cosim.base.archives import ArchiveError, inside

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        try:
            path = inside(root, reference, "component source")
        except ArchiveError as exc:
            assert repr(reference) in str(exc)
            climbs = os.path.normpath(os.path.join("r", reference)).split(os.sep)[0] != "r"
            assert (reference.startswith("/") or "\\" in reference or ":" in reference or climbs
                    or not reference.strip("/.") or any(ord(c) < 32 or 127 <= ord(c) < 160 for c in reference)
                    or os.path.normpath(os.path.join("r", reference)) == "r"), reference
            return
        assert os.path.commonpath([os.path.abspath(path), str(root)]) == str(root)
        assert os.path.abspath(path) != str(root)


member_names = st.one_of(references, st.sampled_from(["../x", "a/../../x", "/etc/x", "a\\..\\x", "ok/x.txt"]))


@pytest.mark.filterwarnings("ignore:Duplicate name")  # zipfile's, as the archive is written: refused on reading
@SETTINGS
@given(st.lists(member_names, min_size=1, max_size=4))
def test_an_archive_with_random_member_names_unpacks_inside_or_is_refused(names):
    import zipfile

    from cosim.base.archives import ArchiveError, Unpacker

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        archive = root / "a.zip"
        with zipfile.ZipFile(archive, "w") as zf:
            for name in names:  # (zipfile itself cuts a name at a NUL and cannot write an empty one)
                zf.writestr(name.replace("\x00", "") or "empty", b"x")
        target = root / "unpacked"
        target.mkdir()
        try:
            with zipfile.ZipFile(archive) as zf:
                unpacker = Unpacker(zf, str(archive), target)
                for name in unpacker.members:
                    unpacker.path(name, "member")
        except ArchiveError as exc:
            assert str(archive) in str(exc)
            return
        for p in root.rglob("*"):  # nothing was written beside the folder it was unpacked into
            assert p == archive or p.is_relative_to(target), p


ssv_values = st.one_of(st.booleans(), st.integers(-5, 10**9), st.floats(-1e9, 1e9, allow_nan=False))


def _file_values(path: Path) -> dict:
    """What a parameter file holds, read independently of cosim (the standard library's XML parser)."""
    import xml.etree.ElementTree as ET

    ns = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    held = {}
    for p in ET.parse(path).getroot().iter(f"{ns}Parameter"):
        (typed,) = list(p)
        text = typed.get("value")
        tag = typed.tag[len(ns):]
        held[p.get("name")] = (float(text) if tag == "Real" else int(text) if tag == "Integer"
                               else text in ("true", "1"))
    return held


@SETTINGS
@given(st.dictionaries(st.sampled_from(NAMES + ["nope", "plant.nope"]), ssv_values, min_size=1, max_size=5),
       st.integers(0, 10**6), st.booleans())
def test_a_random_or_damaged_parameter_file_is_refused_or_taken_exactly(values, cut, damage):
    from cosim.ssp import write_ssv

    with tempfile.TemporaryDirectory() as tmp:
        path = write_ssv(Path(tmp) / "p.ssv", values)
        if damage:  # one byte less: the file may still be valid and then says something else
            raw = path.read_bytes()
            path.write_bytes(raw[:cut % len(raw)] + raw[cut % len(raw) + 1:])
        try:
            got = parameter_values([path])
        except ValueError as exc:
            assert str(path) in str(exc)
            return
        held = _file_values(path)
    assert len(got) == len(held)
    for name, written in held.items():
        key = name.removeprefix("controller.")
        comp, v = next((c, v) for c, v in PARAMETERS if (v.name if c == "controller" else f"{c}.{v.name}") == key)
        if v.type == "Boolean":
            assert _same(got[key], bool(written)) and written in (0, 1, True, False)
        elif v.type == "Integer":
            assert isinstance(got[key], int) and got[key] == written and not isinstance(written, bool)
        else:
            assert isinstance(got[key], float) and got[key] == written and not isinstance(written, bool)


SSD_TEXT = SSD.read_text()


@SETTINGS
@given(corrupted(SSD_TEXT))
def test_a_corrupted_system_file_is_refused_or_consistent(fmus, text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "loop.ssd"
        path.write_text(text)
        try:
            system = read_ssd(path, fmu_dir=Path(fmus["vdsiflc_controller"]).parent)
            system.check()
        except SystemDescriptionError as exc:
            assert exc.problems and all(p for p in exc.problems)
            return
    # it was accepted: every connection joins an output to an input of the FMUs it names
    for c in system.connections:
        assert system.components[c.source[0]].variables[c.source[1]].causality == "output"
        assert system.components[c.target[0]].variables[c.target[1]].causality == "input"
