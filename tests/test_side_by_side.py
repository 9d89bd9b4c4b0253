"""Source-code FMUs linked side by side (FMI 2.0 section 2.1, FMI 3.0 section 2.4.4): the three
FMUs' shipped sources, each compiled with its function prefix (FMI2_FUNCTION_PREFIX or
FMI3_FUNCTION_PREFIX = '<model identifier>_'), with the standard FMI 2.0.0 headers and with
fmpy's (which drop the prefix on their own), export nothing but names that start with their
model identifier, link into one library, and run the closed loop from it (tests/c/closed_loop.c)
with the results of the shipped binaries, bit for bit."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_harness import C_DIR, fmi2_0_0_headers
from fmpy import extract, read_model_description

from vdsiflc.fmu.builder import WARNINGS, fmi_headers_dir

MODELS = ("vdsiflc_controller", "vdsiflc_plant", "vdsiflc_mission")
STOP = 120.0


def fmu_file(fmus, ident: str, fmi_version: int) -> Path:
    path = Path(fmus[ident])
    return path if fmi_version == 2 else path.parent / "fmi3" / path.name


@pytest.fixture(scope="module")
def fmi3_built(fmus):
    from vdsiflc.product_fmus import build_all

    return build_all(fmi_version=3)


def compile_side_by_side(fmus, tmp: Path, fmi_version: int, headers: Path) -> tuple[Path, dict]:
    """The three FMUs' sources, each with its prefix, compiled into objects and linked into one
    library; returns it and each FMU's unzipped folder."""
    cc = os.environ.get("CC", "cc")
    objects, folders = [], {}
    for ident in MODELS:
        folders[ident] = Path(extract(str(fmu_file(fmus, ident, fmi_version)), str(tmp / ident)))
        sources = folders[ident] / "sources"
        for c in sorted(sources.glob("*.c")):
            obj = tmp / f"{ident}-{c.stem}.o"
            subprocess.run([cc, "-std=c99", "-O2", "-fPIC", *WARNINGS, f"-DFMI{fmi_version}_FUNCTION_PREFIX={ident}_",
                            f"-I{sources}", f"-I{headers}", "-c", str(c), "-o", str(obj)], check=True)
            objects.append(obj)
    names = subprocess.run(["nm", "-g", "--defined-only", *map(str, objects)], check=True, capture_output=True,
                           text=True).stdout
    external = {line.split()[-1] for line in names.splitlines() if len(line.split()) == 3}
    strays = sorted(n for n in external if not n.startswith(MODELS))
    assert not strays, f"external names without a model identifier: {strays}"
    assert {f"{ident}_fmi{fmi_version}DoStep" for ident in MODELS} <= external
    library = tmp / "three_fmus.so"
    subprocess.run([cc, "-shared", *map(str, objects), "-lm", "-o", str(library)], check=True)
    return library, folders


def run_loop(tmp: Path, fmi_version: int, libs: dict, mds: dict, prefixes: tuple[str, str] | None) -> np.ndarray:
    exe = tmp / f"closed_loop{fmi_version}"
    if not exe.exists():
        subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-DFMI_VERSION={fmi_version}",
                        f"-I{fmi_headers_dir()}", str(C_DIR / "closed_loop.c"), "-ldl", "-o", str(exe)], check=True)
    vr = lambda ident, n: str(next(v.valueReference for v in mds[ident].modelVariables if v.name == n))
    vrs = [vr("vdsiflc_controller", n) for n in ("z_ref", "z", "u")] + \
          [vr("vdsiflc_plant", n) for n in ("u", "strong", "z", "q", "theta", "d")]
    identity = lambda md: md.guid if fmi_version == 2 else md.instantiationToken
    args = [str(libs["vdsiflc_controller"]), identity(mds["vdsiflc_controller"]), str(libs["vdsiflc_plant"]),
            identity(mds["vdsiflc_plant"]), ",".join(vrs), str(STOP), "0.01", "default", *(prefixes or ())]
    out = subprocess.run([str(exe), *args], check=True, capture_output=True, text=True).stdout
    return np.array([[int(x, 16) for x in line.split()] for line in out.splitlines()], dtype=np.uint64)


@pytest.mark.parametrize("fmi_version, headers", [(2, "2.0.0"), (2, "fmpy"), (3, "fmpy")])
def test_three_source_code_fmus_link_into_one_library_and_run_the_loop(fmus, fmi3_built, tmp_path, fmi_version,
                                                                      headers):
    include = fmi2_0_0_headers() if headers == "2.0.0" else fmi_headers_dir()
    library, folders = compile_side_by_side(fmus, tmp_path, fmi_version, include)
    mds = {ident: read_model_description(str(folders[ident])) for ident in MODELS}
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    shipped = {ident: folders[ident] / "binaries" / platform / f"{ident}.so" for ident in MODELS}
    reference = run_loop(tmp_path, fmi_version, shipped, mds, None)
    linked = run_loop(tmp_path, fmi_version, dict.fromkeys(MODELS, library), mds,
                      ("vdsiflc_controller_", "vdsiflc_plant_"))
    assert reference.shape == (round(STOP / 0.01), 6)
    np.testing.assert_array_equal(linked, reference)
