"""Compile a C program of tests/c/ together with the sources/ inside a built FMU."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from fmpy import extract

from vdsiflc.builder import fmi_headers_dir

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
