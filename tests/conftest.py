"""Shared fixtures: the FMUs are built once per session by the project's own builder."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from vdsiflc.product_fmus import build_all


@pytest.fixture(scope="session")
def fmus() -> dict[str, Path]:
    return build_all()


@pytest.fixture(scope="session")
def controller_fmu(fmus) -> Path:
    return fmus["vdsiflc_controller"]


@pytest.fixture(scope="session")
def controller_dir(controller_fmu, tmp_path_factory) -> Path:
    """The controller FMU extracted once, for fast instantiation."""
    target = tmp_path_factory.mktemp("controller")
    extract(str(controller_fmu), str(target))
    return target


@pytest.fixture(scope="session")
def controller_md(controller_dir):
    return read_model_description(str(controller_dir))


@pytest.fixture(scope="session")
def plant_dir(fmus, tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("plant")
    extract(str(fmus["vdsiflc_plant"]), str(target))
    return target


@pytest.fixture(scope="session")
def plant_md(plant_dir):
    return read_model_description(str(plant_dir))


@pytest.fixture(scope="session")
def loop_fmus(tmp_path_factory) -> dict[int, Path]:
    """The depth loop of the tuning scenario as one FMU (vdsiflc.loop_fmu), FMI 2.0 and 3.0."""
    from vdsiflc.depth_loop import default_parameters
    from vdsiflc.export_contents import exported_system
    from vdsiflc.loop_fmu import build_loop_fmu
    from vdsiflc.scenario import load_scenario

    system = exported_system(load_scenario("tuning"), default_parameters())
    out = tmp_path_factory.mktemp("loop")
    return {version: build_loop_fmu(system, out, version) for version in (2, 3)}


@pytest.fixture(scope="session")
def loop_dir(loop_fmus, tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("loop_dir")
    extract(str(loop_fmus[2]), str(target))
    return target


@pytest.fixture(scope="session")
def loop_md(loop_dir):
    return read_model_description(str(loop_dir))


def have(tool: str) -> bool:
    return shutil.which(tool) is not None


# ---------------------------------------------------------------- runs the command tests share (tests/cli_runs.py)


@pytest.fixture
def short_scenario(tmp_path) -> Path:
    """tmp_path/short.toml: a 10 s dive to 20 m (cli_runs.SHORT)."""
    from cli_runs import SHORT

    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


@pytest.fixture(scope="session")
def loop_ssp(tmp_path_factory) -> Path:
    """The depth loop as an .ssp of the tuning scenario (what `vdsiflc export` ships); tests that
    spoil it spoil a copy."""
    from cosim.ssp import write_ssp
    from vdsiflc.depth_loop import default_parameters
    from vdsiflc.export_contents import exported_system
    from vdsiflc.scenario import load_scenario

    path = tmp_path_factory.mktemp("ssp") / "loop.ssp"
    return write_ssp(exported_system(load_scenario("tuning"), default_parameters()), path)


@pytest.fixture(scope="session")
def tuning_run(tmp_path_factory) -> Path:
    """A small finished `vdsiflc tune` run folder; tests that change it change a copy."""
    from cli_runs import vdsiflc

    out = tmp_path_factory.mktemp("tune") / "run"
    done = vdsiflc("tune", "--pop", "4", "--gens", "2", "--seed", "3", "--workers", "1", "--out", out)
    assert done.returncode == 0, done.stderr
    return out
