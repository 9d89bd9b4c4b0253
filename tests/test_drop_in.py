"""What an importer other than ours relies on: the shipped sources compile with every FMI 2.0.x
header set, the metadata a tool shows, and the win64 binary: exports, imports, and the same
closed loop as the linux64 binary when run under Wine (tests/c/closed_loop.c)."""

import os
import re
import shutil
import struct
import subprocess
import zipfile

import numpy as np
import pytest
from c_harness import C_DIR, fmi2_0_0_headers
from fmpy import extract, read_model_description

from vdsiflc import __version__
from vdsiflc.declarations import ALL
from vdsiflc.fmu.builder import CFLAGS, WIN64_CC, compile_binary, fmi_headers_dir, win64_compiler
from vdsiflc.product_fmus import build_all

MODELS = ["vdsiflc_controller", "vdsiflc_plant"]
HAVE_WINE = shutil.which("wine") is not None


@pytest.mark.parametrize("ident", MODELS)
@pytest.mark.parametrize("headers", ["2.0.0", "fmpy"])
def test_shipped_sources_compile_with_every_fmi2_header_set(fmus, tmp_path, ident, headers):
    """FMI 2.0.0 (const callback members) and fmpy's 2.0.x headers, -Wall -Wextra -Wpedantic -Werror."""
    extract(str(fmus[ident]), str(tmp_path / "fmu"))
    include = fmi2_0_0_headers() if headers == "2.0.0" else fmi_headers_dir()
    if headers == "2.0.0":
        assert "const fmi2CallbackLogger" in (include / "fmi2FunctionTypes.h").read_text(encoding="latin-1")
    sources = tmp_path / "fmu" / "sources"
    # the builder's own compile step and flags; a BuildError carries the compiler's output
    compile_binary(ident, "cc", CFLAGS, sources, sorted(p.name for p in sources.glob("*.c")),
                   tmp_path / f"{ident}.so", fmi_headers=include)


def test_metadata_an_importer_shows(controller_md, plant_md):
    for md in (controller_md, plant_md):
        assert md.generationTool == f"vdsiflc builder {__version__}"
    var = {v.name: v for v in controller_md.modelVariables}
    assert var["u"].unit == "rad"
    pv = {v.name: v for v in plant_md.modelVariables}
    assert pv["u"].unit == "rad" and pv["theta"].unit == "rad" and pv["theta"].displayUnit == "deg"
    rad = next(u for u in plant_md.unitDefinitions if u.name == "rad")
    deg = next(d for d in rad.displayUnits if d.name == "deg")
    assert deg.factor == pytest.approx(180 / np.pi, rel=1e-15)


needs_mingw = pytest.mark.skipif(not win64_compiler(), reason=f"{WIN64_CC} not installed (.ci/run installs it)")
needs_wine = pytest.mark.skipif(not (win64_compiler() and HAVE_WINE), reason="mingw-w64 or wine not installed "
                                "(.ci/run installs both)")


def objdump(path):
    tool = shutil.which("x86_64-w64-mingw32-objdump")
    return subprocess.run([tool, "-p", str(path)], capture_output=True, text=True, check=True).stdout


def declared_functions(fmi_version):
    """The functions the FMI headers declare for export (the independent list of what to export)."""
    text = (fmi_headers_dir() / f"fmi{fmi_version}Functions.h").read_text()
    return sorted(re.findall(rf"^\s*FMI{fmi_version}_Export\s+\w+TYPE\s+(fmi{fmi_version}\w+);", text, re.MULTILINE))


@needs_mingw
@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("ident", MODELS)
def test_win64_binary_exports_the_fmi_functions_and_needs_only_windows(tmp_path, ident, fmi_version):
    fmu = build_all(fmi_version=fmi_version)[ident]
    win, linux = ("win64", "linux64") if fmi_version == 2 else ("x86_64-windows", "x86_64-linux")
    with zipfile.ZipFile(fmu) as zf:
        assert f"binaries/{win}/{ident}.dll" in zf.namelist()
    d = extract(str(fmu), str(tmp_path / "fmu"))
    dump = objdump(os.path.join(d, "binaries", win, f"{ident}.dll"))
    exports = dump.split("[Ordinal/Name Pointer] Table")[1]
    names = sorted(line.split("]")[1].strip() for line in exports.splitlines() if line.strip().startswith("["))
    linux = subprocess.run(["nm", "-D", "--defined-only", os.path.join(d, "binaries", linux, f"{ident}.so")],
                           capture_output=True, text=True, check=True).stdout
    linux_names = sorted(line.split()[-1] for line in linux.splitlines() if " T " in line)
    assert names == linux_names and all(n.startswith(f"fmi{fmi_version}") for n in names)
    if fmi_version == 3 or ALL[ident].model_exchange:  # every function the headers declare, nothing else
        assert names == declared_functions(fmi_version)
    else:  # FMI 2.0 co-simulation only: the common and the co-simulation functions, no Model Exchange ones
        assert len(names) == 34 and not set(names) & {"fmi2SetTime", "fmi2GetDerivatives", "fmi2NewDiscreteStates"}
    imported = sorted(line.split(":")[1].strip().lower() for line in dump.splitlines() if "DLL Name:" in line)
    assert imported == ["kernel32.dll", "msvcrt.dll"]  # no libgcc_s, no libwinpthread


@needs_mingw
def test_win64_build_is_reproducible(tmp_path):
    from vdsiflc.declarations import PLANT
    from vdsiflc.fmu.builder import build_fmu

    a = build_fmu(PLANT, tmp_path / "a")
    b = build_fmu(PLANT, tmp_path / "b", force=True)
    read = lambda p: zipfile.ZipFile(p).read("binaries/win64/vdsiflc_plant.dll")
    assert read(a) == read(b)


def loop_arguments(fmus, tmp_path, platform, ext, stop):
    """closed_loop.c's arguments for the binaries of one platform (Wine takes Windows paths)."""
    libs, mds = [], {}
    for ident in MODELS:
        d = extract(str(fmus[ident]), str(tmp_path / f"{ident}-{platform}"))
        mds[ident] = read_model_description(d)
        lib = os.path.join(d, "binaries", platform, ident + ext)
        libs += [lib if ext == ".so" else "Z:" + lib.replace("/", "\\"), mds[ident].guid]
    vr = lambda ident, n: str(next(v.valueReference for v in mds[ident].modelVariables if v.name == n))
    vrs = [vr("vdsiflc_controller", n) for n in ("z_ref", "z", "u")] + \
          [vr("vdsiflc_plant", n) for n in ("u", "strong", "z", "q", "theta", "d")]
    return [*libs, ",".join(vrs), str(stop), "0.01"]


def closed_loop(tmp_path, fmi_version):
    """closed_loop.c built for Linux and for Windows, against one FMI version's functions."""
    harness, define = C_DIR / "closed_loop.c", f"-DFMI_VERSION={fmi_version}"
    linux_exe, win_exe = tmp_path / f"closed_loop{fmi_version}", tmp_path / f"closed_loop{fmi_version}.exe"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", define, f"-I{fmi_headers_dir()}",
                    str(harness), "-ldl", "-o", str(linux_exe)], check=True)
    subprocess.run([win64_compiler(), "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-D__USE_MINGW_ANSI_STDIO=1",
                    "-static", define, f"-I{fmi_headers_dir()}", str(harness), "-o", str(win_exe)], check=True)
    return linux_exe, win_exe


def decode(stdout):
    rows = [[struct.unpack("<d", bytes.fromhex(x)[::-1])[0] for x in line.split()] for line in stdout.splitlines()]
    return np.array(rows)  # t, u, z, q, theta, d


@pytest.fixture(scope="module")
def wine_prefix(tmp_path_factory):
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    subprocess.run(["wineboot", "--init"], env=env, capture_output=True, timeout=300)
    return env


def _under_wine(exe, args: list[str], env: dict) -> subprocess.CompletedProcess:
    """The program under Wine. A run that fails and writes nothing at all is Wine failing to start
    it (seen once in CI: status 1, no output; the harness itself always says why it stops, with
    status 2), so it is run once more; a second failure stands."""
    run = lambda: subprocess.run(["wine", str(exe), *args], capture_output=True, text=True, env=env, timeout=600)
    done = run()
    if done.returncode != 0 and not done.stdout and not done.stderr:
        done = run()
    return done


@needs_wine
@pytest.mark.slow  # Wine: ~8 s each
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_win64_closed_loop_under_wine_matches_linux64(tmp_path, wine_prefix, capsys, fmi_version):
    """120 s of the depth loop (dive, second step, an internal-wave window, waves on), once
    through the Linux .so files and once through the Windows .dll files under Wine, with the
    x87 precision control at 53 bits (64-bit Windows' start-up value) and at 64 (mingw's); for
    FMI 3.0 also against the FMI 2.0 .so files, which must give the same bits."""
    fmus = build_all(fmi_version=fmi_version)
    linux_dir, win_dir = ("linux64", "win64") if fmi_version == 2 else ("x86_64-linux", "x86_64-windows")
    linux_exe, win_exe = closed_loop(tmp_path, fmi_version)
    stop = 120.0
    linux = subprocess.run([str(linux_exe), *loop_arguments(fmus, tmp_path, linux_dir, ".so", stop), "default"],
                           capture_output=True, text=True, check=True, timeout=300)
    ref = decode(linux.stdout)
    assert ref.shape == (12000, 6) and abs(ref[-1, 2] - 30.0) < 1.0  # the loop really tracked 30 m
    if fmi_version == 3:
        fmi2_exe, _ = closed_loop(tmp_path, 2)
        fmi2 = subprocess.run([str(fmi2_exe), *loop_arguments(build_all(), tmp_path, "linux64", ".so", stop),
                               "default"], capture_output=True, text=True, check=True, timeout=300)
        np.testing.assert_array_equal(ref, decode(fmi2.stdout))
    report, win_args = [], loop_arguments(fmus, tmp_path, win_dir, ".dll", stop)
    for precision in ("53", "64"):
        win = _under_wine(win_exe, [*win_args, precision], wine_prefix)
        assert win.returncode == 0, win.stderr[-2000:]
        got = decode(win.stdout)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-13)
        names = ("t", "u", "z", "q", "theta", "d")
        differ = {n: int(np.sum(got[:, k] != ref[:, k])) for k, n in enumerate(names)}
        rel = {n: float(np.max(np.abs(got[:, k] - ref[:, k]) / np.maximum(np.abs(ref[:, k]), 1e-300)))
               for k, n in enumerate(names)}
        first = {n: float(ref[np.argmax(got[:, k] != ref[:, k]), 0]) for k, n in enumerate(names) if differ[n]}
        report.append(f"FMI {fmi_version}.0, x87 {precision} bits ({win.stderr.strip()}): values that differ from "
                      f"Linux {differ}, first at t = {first}; max relative {rel}")
    with capsys.disabled():
        print("\n" + "\n".join(report))
