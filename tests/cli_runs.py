"""Test support for the tests that run the commands (result folders, checkpoints, refusals,
interrupts, archives, run budgets): `vdsiflc` and `cosim` run in this process
(fmu_driver.run_main), the command line of a real `vdsiflc` process, a folder's contents by
path, a run's metrics.json, and a scenario short enough to run in a second."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from fmu_driver import run_main

VDSIFLC = [sys.executable, "-m", "vdsiflc.cli"]  # a real process: for signals and a piped stderr
SHORT = """stop_time = 10.0
seed = 3
[reference]
times = [0.0]
depths = [20.0]
"""


def vdsiflc(*args, cwd=None):
    from vdsiflc.cli import main

    return run_main(main, args, cwd)


def cosim(*args, cwd=None):
    from cosim.cli import main

    return run_main(main, args, cwd)


def tree(folder: Path) -> dict[str, bytes]:
    """Every path below folder and its bytes (a folder's: b"<dir>"): what a test compares before and after."""
    return {p.relative_to(folder).as_posix(): (b"<dir>" if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob("*"))}


def metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())
