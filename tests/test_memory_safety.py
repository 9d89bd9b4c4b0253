"""The FMUs' C code under valgrind and AddressSanitizer/UBSan: 1,000 lifecycles and every
error path of tests/c/fmu_lifecycle.c, with no leak, no invalid access, no undefined behaviour,
and no allocation inside fmi2DoStep or fmi3DoStep. Built from the sources/ inside each FMU; the
one harness makes the FMI 2.0 or the FMI 3.0 calls as the FMU's model_interface.h says."""

import os
import shutil
import subprocess

import pytest
from c_harness import compile_with_fmu
from c_harness import fmu_sources as extract_sources

from vdsiflc.product_fmus import build_all

pytestmark = pytest.mark.slow  # the whole module: reproduce --quick / valgrind and sanitizers

# FMI 3.0 passes no memory callbacks: the harness counts the FMU's own allocator calls.
WRAP_ALLOCATOR = ["-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free"]
LINK = {2: [], 3: WRAP_ALLOCATOR}


@pytest.fixture(scope="module", params=[(m, v) for v in (2, 3) for m in ("vdsiflc_controller", "vdsiflc_plant",
                                                                         "uuv_depth_loop")],
                ids=lambda p: f"{p[0]}-fmi{p[1]}")
def fmu_sources(request, tmp_path_factory):
    model, version = request.param
    fmu = request.getfixturevalue("loop_fmus")[version] if model == "uuv_depth_loop" else \
        build_all(fmi_version=version)[model]
    sources = extract_sources(fmu, tmp_path_factory.mktemp(f"{model}{version}"))
    return sources, version


def compile_harness(fmu_sources, out, flags):
    sources, version = fmu_sources
    return compile_with_fmu("fmu_lifecycle.c", sources, out, flags + LINK[version])


def run(cmd, version, env=None):
    result = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})}, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert ", 0 failed" in result.stdout and "0 blocks still live" in result.stdout, result.stdout
    # the harness made the calls of the FMU's version (its summary says "(FMI 3.0)" for 3.0 only)
    assert ("(FMI 3.0)" in result.stdout) == (version == 3), result.stdout
    return result


@pytest.mark.skipif(not shutil.which("valgrind"), reason="valgrind not installed (.ci/run installs it)")
def test_valgrind_finds_no_leak_and_no_invalid_access(fmu_sources, tmp_path):
    exe = compile_harness(fmu_sources, tmp_path / "lifecycle", ["-O1"])
    result = run(["valgrind", "--error-exitcode=99", "--leak-check=full", "--show-leak-kinds=all",
                  "--errors-for-leak-kinds=all", str(exe), "1000"], fmu_sources[1])
    assert "All heap blocks were freed" in result.stderr, result.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr


def test_address_and_undefined_behaviour_sanitizers_are_clean(fmu_sources, tmp_path):
    exe = compile_harness(fmu_sources, tmp_path / "lifecycle_asan",
                          ["-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                           "-fno-omit-frame-pointer"])
    run([str(exe), "300"], fmu_sources[1], env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                                                "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"})
