"""Shared fixtures: the FMUs are built once per session by the project's own builder."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from vdsiflc.fmus import build_all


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


def have(tool: str) -> bool:
    return shutil.which(tool) is not None
