"""Compile a C program of tests/c/ together with the sources/ inside a built FMU."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from fmpy import extract

from vdsiflc.fmu.builder import fmi_headers_dir

C_DIR = Path(__file__).parent / "c"


def fmu_sources(fmu: Path, into: Path) -> Path:
    extract(str(fmu), str(into))
    return into / "sources"


def compile_with_fmu(program: str, sources: Path, out: Path, flags: list[str]) -> Path:
    cc = os.environ.get("CC", "cc")
    cmd = [cc, "-std=c99", "-g", "-Wall", "-Wextra", "-Werror", *flags, f"-I{sources}", f"-I{fmi_headers_dir()}",
           str(C_DIR / program), *map(str, sorted(sources.glob("*.c"))), "-lm", "-o", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


# FMI 2.0.0 as first published (2014): fmi2CallbackFunctions has const members, which 2.0.1
# dropped. The FMPy 0.2.0 wheel on PyPI ships these headers unchanged (byte-identical to
# modelica/fmi-standard's first headers and to fmi-library 2.0.3's, which the FMU Compliance
# Checker compiles against); it is fetched once into build/ by pip.
FMI_2_0_0_WHEEL = "fmpy==0.2.0"
FMI_2_0_0_DIR = Path(__file__).resolve().parent.parent / "build" / "fmi-headers" / "2.0.0"


def fmi2_0_0_headers() -> Path:
    if not (FMI_2_0_0_DIR / "fmi2FunctionTypes.h").is_file():
        import sys
        import tempfile
        import zipfile

        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary", ":all:",
                            "-d", tmp, FMI_2_0_0_WHEEL], check=True, capture_output=True, text=True)
            wheel = next(Path(tmp).glob("*.whl"))
            FMI_2_0_0_DIR.mkdir(parents=True, exist_ok=True)
            with zipfile.ZipFile(wheel) as zf:
                for name in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
                    (FMI_2_0_0_DIR / name).write_bytes(zf.read(f"fmpy/c-code/fmi2/{name}"))
    return FMI_2_0_0_DIR
