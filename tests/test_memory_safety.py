"""The FMUs' C code under valgrind and AddressSanitizer/UBSan: 1,000 lifecycles and every
error path of tests/c/fmu_lifecycle.c, with no leak, no invalid access, no undefined
behaviour, and no allocation inside fmi2DoStep. Built from the sources/ inside each FMU."""

import os
import shutil
import subprocess

import pytest

from c_harness import compile_with_fmu, fmu_sources as extract_sources


@pytest.fixture(scope="module", params=["vdsiflc_controller", "vdsiflc_plant"])
def fmu_sources(request, fmus, tmp_path_factory):
    return extract_sources(fmus[request.param], tmp_path_factory.mktemp(request.param))


def compile_harness(sources, out, flags):
    return compile_with_fmu("fmu_lifecycle.c", sources, out, flags)


def run(cmd, env=None):
    result = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})}, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert ", 0 failed" in result.stdout and "0 blocks still live" in result.stdout, result.stdout
    return result


@pytest.mark.skipif(not shutil.which("valgrind"), reason="valgrind not installed (.ci/run installs it)")
def test_valgrind_finds_no_leak_and_no_invalid_access(fmu_sources, tmp_path):
    exe = compile_harness(fmu_sources, tmp_path / "lifecycle", ["-O1"])
    result = run(["valgrind", "--error-exitcode=99", "--leak-check=full", "--show-leak-kinds=all",
                  "--errors-for-leak-kinds=all", str(exe), "1000"])
    assert "All heap blocks were freed" in result.stderr, result.stderr[-2000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr


def test_address_and_undefined_behaviour_sanitizers_are_clean(fmu_sources, tmp_path):
    exe = compile_harness(fmu_sources, tmp_path / "lifecycle_asan",
                          ["-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                           "-fno-omit-frame-pointer"])
    run([str(exe), "300"], env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                                "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"})
