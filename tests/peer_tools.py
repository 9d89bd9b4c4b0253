"""Peer tools built from their sources for a check (docs/handoff.md says how): found by an
environment variable or on PATH, else the test that needs one is skipped with how to provide it."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

PEERS = {  # name -> (environment variable, program names on PATH, what it is)
    "fmuCheck": ("VDSIFLC_FMUCHECK", ("fmuCheck.linux64", "fmuCheck"), "the FMU Compliance Checker"),
    "fmusim": ("VDSIFLC_FMUSIM", ("fmusim",), "fmusim of modelica/Reference-FMUs"),
    "OMSimulator": ("VDSIFLC_OMSIMULATOR", ("OMSimulator",), "OpenModelica's OMSimulator"),
}


def peer(name: str) -> Path:
    """The peer's program, or a skip that says where it was looked for."""
    variable, programs, what = PEERS[name]
    given = os.environ.get(variable)
    if given:
        if not Path(given).is_file():
            pytest.fail(f"{variable}={given}: no such file")
        return Path(given)
    for program in programs:
        found = shutil.which(program)
        if found:
            return Path(found)
    pytest.skip(f"{what} is not installed: set {variable} to its program, or put {programs[0]} on PATH "
                "(docs/handoff.md, 'Checking with other tools')")
