"""A non-editable install works from any folder: the wheel carries models/ and fmu_src/, builds
its FMUs in the user's cache, and `vdsiflc simulate` gives the source checkout's results."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_wheel_runs_simulate_from_another_folder(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                    str(wheels), str(ROOT)], check=True, capture_output=True, text=True)
    wheel = next(wheels.glob("vdsiflc-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "vdsiflc/_models/scenarios/tuning.toml" in names and "vdsiflc/_fmu_src/fmi/model.h" in names
    assert any(n.startswith("cosim/_kernel") for n in names)
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    # the wheel itself, unpacked as pip would; its dependencies from this environment (no network)
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    done = subprocess.run([str(python), "-m", "vdsiflc.cli", "simulate", "--scenario", "tuning", "--no-baseline",
                           "--out", "out"], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "cache" / "vdsiflc").is_dir()  # FMUs in the user's cache, not in site-packages
    cache = tmp_path / "cache" / "vdsiflc"
    assert f"vdsiflc: compiling vdsiflc_controller (FMI 2.0) into {cache}" in done.stderr  # the first run says so
    assert not (site / "build").exists()
    checkout = tmp_path / "checkout"
    subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--scenario", "tuning", "--no-baseline",
                    "--out", str(checkout)], check=True, capture_output=True)
    assert (elsewhere / "out" / "results.csv").read_bytes() == (checkout / "results.csv").read_bytes()


def test_every_package_is_in_the_wheel():
    """pyproject.toml lists its packages by name: a new package missing there is missing from a
    non-editable install (the slow test above would find out; this one says which, at once)."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for top in ("cosim", "vdsiflc")
             for p in (ROOT / top).rglob("__init__.py") if "__pycache__" not in p.parts}
    assert found <= listed, sorted(found - listed)
