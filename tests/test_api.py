"""The public API: what README's "Python API" promises, run as written there."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_example_runs(capsys):
    section = README.read_text().split("## Python API", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md (Python API)", "exec"), {})
    out = capsys.readouterr().out
    settling = float(re.search(r"settling time: ([0-9.]+) s", out).group(1))
    depth = float(re.search(r"depth after 10 s: ([-0-9.e]+) m", out).group(1))
    assert 5 < settling < 120  # a dive that settles inside the scenario
    # open loop: u = +0.1 rad dives (docs/models.md 1: u = +1 gives dz/dt = +0.78 m/s in steady state)
    assert 0 < depth < 0.78 * 9 * 0.1 * 1.5


def test_the_names_the_readme_lists_are_there():
    import cosim
    import vdsiflc

    for name in ("System", "Simulation", "simulate", "read_system", "read_ssd", "read_ssp", "read_ssv", "write_ssp",
                 "Timeline", "CosimError"):
        assert hasattr(cosim, name), name
    for name in ("DepthLoop", "load_scenario", "mission_metrics", "build_all", "default_parameters", "__version__"):
        assert hasattr(vdsiflc, name), name


def test_version_options():
    import vdsiflc

    for cmd in (["-m", "vdsiflc.cli", "--version"], ["-m", "cosim", "--version"]):
        done = subprocess.run([sys.executable, *cmd], capture_output=True, text=True)
        assert done.returncode == 0 and vdsiflc.__version__ in done.stdout, done
