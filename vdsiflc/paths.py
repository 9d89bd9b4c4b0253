"""Where vdsiflc finds its model files and FMU sources, and where it writes.

From a source checkout (an editable install, or running in the repository): the checkout's
models/ and fmu_src/, FMUs in build/fmu and results in build/ of the checkout. From an
installed package (`pip install .` or a wheel, which carry models/ and fmu_src/ as the
packages vdsiflc._models and vdsiflc._fmu_src): those, and results in build/ of the folder the
command runs in. Its FMUs: those a platform wheel carries (vdsiflc/_fmus/, built from the
package's own sources by .ci/build_wheel.py), used where they are installed, never rebuilt (so
that no compiler is needed, and site-packages may be read-only: vdsiflc.product_fmus); a
package built from source (`pip install .`, the sdist) has none, and builds them once per
package version in the user's cache ($XDG_CACHE_HOME or ~/.cache, then vdsiflc/<version>/fmu).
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
# a platform wheel's FMUs in the builder's layout (<id>.fmu, fmi3/<id>.fmu), else None; a checkout
# has no vdsiflc/_fmus (the wheel is made from a copy of the sdist): its FMUs are always its own build
PREBUILT_FMUS = _PACKAGE / "_fmus" if not SOURCE_CHECKOUT and (_PACKAGE / "_fmus").is_dir() else None
# where FMUs are built when used, never in site-packages: build/fmu of a checkout, else the user's cache
FMU_CACHE = (_ROOT / "build" / "fmu" if SOURCE_CHECKOUT else
             Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "vdsiflc" / __version__ / "fmu")
FMU_DIR = PREBUILT_FMUS if PREBUILT_FMUS is not None else FMU_CACHE  # the product's FMUs
