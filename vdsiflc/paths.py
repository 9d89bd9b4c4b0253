"""Where vdsiflc finds its model files and FMU sources, and where it writes.

From a source checkout (an editable install, or running in the repository): the checkout's
models/ and fmu_src/, FMUs in build/fmu and results in build/ of the checkout. From an
installed package (`pip install .` or a wheel, which carry models/ and fmu_src/ as the
packages vdsiflc._models and vdsiflc._fmu_src): those, FMUs built once per package version
in the user's cache ($XDG_CACHE_HOME or ~/.cache, then vdsiflc/<version>/fmu), and results in
build/ of the folder the command runs in.
"""

from __future__ import annotations

import os
from pathlib import Path

from vdsiflc._version import __version__

_ROOT = Path(__file__).resolve().parent.parent
SOURCE_CHECKOUT = (_ROOT / "pyproject.toml").is_file() and (_ROOT / "models").is_dir() and \
    (_ROOT / "fmu_src").is_dir()


_PACKAGE = Path(__file__).resolve().parent  # an installed package holds _models/ and _fmu_src/
MODELS = _ROOT / "models" if SOURCE_CHECKOUT else _PACKAGE / "_models"
FMU_SRC = _ROOT / "fmu_src" if SOURCE_CHECKOUT else _PACKAGE / "_fmu_src"
OUTPUT_ROOT = _ROOT / "build" if SOURCE_CHECKOUT else Path.cwd() / "build"
FMU_DIR = (_ROOT / "build" / "fmu" if SOURCE_CHECKOUT else
           Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vdsiflc" / __version__ / "fmu")
