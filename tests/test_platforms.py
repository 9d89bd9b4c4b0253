"""The FMUs' Linux binaries on other machines: no glibc newer than 2.17 is needed (read from the
ELF files by vdsiflc.fmu.elf, cross-checked against binutils' objdump), the builder refuses a
binary that needs more, and the FMI 3.0 FMUs' aarch64-linux binaries run the closed loop
(tests/c/closed_loop.c) under qemu-user with the x86_64 results, bit for bit."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from c_harness import C_DIR
from fmpy import extract, read_model_description

from vdsiflc.fmu.builder import (
    AARCH64_CC,
    GLIBC_FLOOR,
    BuildError,
    aarch64_compiler,
    check_glibc_floor,
    fmi_headers_dir,
)
from vdsiflc.fmu.elf import glibc_version, needed_versions

MODELS = ("vdsiflc_controller", "vdsiflc_plant", "vdsiflc_mission")
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross
needs_aarch64 = pytest.mark.skipif(not (aarch64_compiler() and shutil.which("qemu-aarch64")
                                        and AARCH64_SYSROOT.is_dir()),
                                   reason=f"{AARCH64_CC}, qemu-user or libc6-arm64-cross not installed "
                                          "(.ci/run installs them)")


@pytest.fixture(scope="module")
def fmus3(fmus):
    from vdsiflc.product_fmus import build_all

    return build_all(fmi_version=3)


def linux_binaries(fmus, fmus3, tmp: Path) -> list[Path]:
    out = []
    for fmu in [*fmus.values(), *fmus3.values()]:
        with zipfile.ZipFile(fmu) as zf:
            for name in zf.namelist():
                if name.endswith(".so"):
                    path = tmp / Path(fmu).parent.name / Path(fmu).stem / name
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.write_bytes(zf.read(name))
                    out.append(path)
    return out


def objdump_versions(path: Path) -> dict[str, str]:
    """The undefined dynamic symbols and their versions as binutils sees them."""
    tool = "aarch64-linux-gnu-objdump" if "aarch64" in str(path) else "objdump"
    text = subprocess.run([tool, "-T", str(path)], check=True, capture_output=True, text=True).stdout
    found = {}
    for line in text.splitlines():
        m = re.search(r"\*UND\*\s+\S+\s+\(?(\S+?)\)?\s+(\S+)$", line)
        if m and m.group(1).startswith("GLIBC_"):
            found[m.group(2)] = m.group(1)
    return found


def test_every_linux_binary_needs_no_glibc_above_the_floor(fmus, fmus3, tmp_path):
    binaries = linux_binaries(fmus, fmus3, tmp_path)
    platforms = {p.parent.name for p in binaries}
    assert {"linux64", "x86_64-linux"} <= platforms
    for path in binaries:
        ours = {s: v for s, v in needed_versions(path).items() if v.startswith("GLIBC_")}
        assert ours == objdump_versions(path), path
        newest = max(glibc_version(v) for v in ours.values())
        assert newest <= GLIBC_FLOOR, (path, newest)
        assert {"exp", "log", "pow", "log2"} & set(ours) or "mission" in path.name  # the pinned ones are there
        check_glibc_floor(path.stem, path)  # the builder's own check passes


def test_the_builder_refuses_a_binary_above_the_floor(tmp_path):
    source = tmp_path / "new.c"
    source.write_text("#include <math.h>\ndouble f(double x) { return exp(x) + log(x); }\n")
    lib = tmp_path / "new.so"
    subprocess.run(["cc", "-O2", "-fPIC", "-shared", str(source), "-lm", "-o", str(lib)], check=True)
    if not any(glibc_version(v) > GLIBC_FLOOR for v in needed_versions(lib).values() if glibc_version(v)):
        pytest.skip("this machine's glibc is older than 2.29: its exp is the old one already")
    with pytest.raises(BuildError, match=r"needs a glibc newer than 2\.17: exp \(GLIBC_2\.29\), log \(GLIBC_2\.29\)"):
        check_glibc_floor("new", lib)


@needs_aarch64
def test_the_aarch64_binaries_run_the_closed_loop_under_qemu_as_x86_64_does(fmus3, tmp_path):
    harness, headers = C_DIR / "closed_loop.c", fmi_headers_dir()
    exes = {"x86_64-linux": tmp_path / "loop_x86_64", "aarch64-linux": tmp_path / "loop_aarch64"}
    for cc, exe in (("cc", exes["x86_64-linux"]), (aarch64_compiler(), exes["aarch64-linux"])):
        subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-DFMI_VERSION=3",
                        f"-I{headers}", str(harness), "-ldl", "-o", str(exe)], check=True)
    folders = {m: Path(extract(str(fmus3[m]), str(tmp_path / m))) for m in MODELS[:2]}
    mds = {m: read_model_description(str(folders[m])) for m in MODELS[:2]}
    vr = lambda m, n: str(next(v.valueReference for v in mds[m].modelVariables if v.name == n))
    vrs = ",".join([vr("vdsiflc_controller", n) for n in ("z_ref", "z", "u")] +
                   [vr("vdsiflc_plant", n) for n in ("u", "strong", "z", "q", "theta", "d")])
    runs = {}
    for platform, exe in exes.items():
        lib = lambda m, platform=platform: str(folders[m] / "binaries" / platform / f"{m}.so")
        args = [lib("vdsiflc_controller"), mds["vdsiflc_controller"].instantiationToken, lib("vdsiflc_plant"),
                mds["vdsiflc_plant"].instantiationToken, vrs, "120", "0.01", "default"]
        prefix = ["qemu-aarch64", "-L", str(AARCH64_SYSROOT)] if platform.startswith("aarch64") else []
        out = subprocess.run([*prefix, str(exe), *args], check=True, capture_output=True, text=True,
                             env={**os.environ, "QEMU_LD_PREFIX": str(AARCH64_SYSROOT)}).stdout
        runs[platform] = np.array([[int(x, 16) for x in line.split()] for line in out.splitlines()], dtype=np.uint64)
    assert runs["x86_64-linux"].shape == (12000, 6)
    np.testing.assert_array_equal(runs["aarch64-linux"], runs["x86_64-linux"])


@needs_aarch64
def test_the_loop_fmus_aarch64_binary_runs_the_loop_under_qemu_as_x86_64_does(loop_fmus, tmp_path):
    """The loop as one FMU (FMI 3.0) carries an aarch64-linux binary of its three linked models:
    loaded as an importer loads it (tests/c/one_fmu.c), it gives the x86_64 binary's run bit for bit."""
    headers = fmi_headers_dir()
    exes = {"x86_64-linux": tmp_path / "one_x86_64", "aarch64-linux": tmp_path / "one_aarch64"}
    for cc, exe in (("cc", exes["x86_64-linux"]), (aarch64_compiler(), exes["aarch64-linux"])):
        subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", f"-I{headers}",
                        str(C_DIR / "one_fmu.c"), "-ldl", "-o", str(exe)], check=True)
    folder = Path(extract(str(loop_fmus[3]), str(tmp_path / "loop")))
    md = read_model_description(str(folder))
    vrs = ",".join(str(next(v.valueReference for v in md.modelVariables if v.name == n))
                   for n in ("plant.z", "plant.q", "plant.theta", "controller.u", "mission.z_ref"))
    runs = {}
    for platform, exe in exes.items():
        prefix = ["qemu-aarch64", "-L", str(AARCH64_SYSROOT)] if platform.startswith("aarch64") else []
        out = subprocess.run([*prefix, str(exe), str(folder / "binaries" / platform / "uuv_depth_loop.so"),
                              md.instantiationToken, vrs, "30", "0.01"], check=True, capture_output=True, text=True,
                             env={**os.environ, "QEMU_LD_PREFIX": str(AARCH64_SYSROOT)}, timeout=300).stdout
        runs[platform] = np.array([[int(x, 16) for x in line.split()] for line in out.splitlines()], dtype=np.uint64)
    assert runs["x86_64-linux"].shape == (3000, 5)
    np.testing.assert_array_equal(runs["aarch64-linux"], runs["x86_64-linux"])
    z = runs["x86_64-linux"][:, 0].view(np.float64)
    assert np.ptp(z) > 1.0  # the loop dives
