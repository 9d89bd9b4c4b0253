"""The product's FMUs: the controller, the plant and the mission, declared in
vdsiflc/declarations/ and built by the build chain (vdsiflc.fmu) into build/fmu of a source
checkout or the user's cache (vdsiflc.paths). Building is a step of its own: the commands build
(only what changed), and DepthLoop and the tuning evaluator take the FMUs as they are. A
platform wheel carries them built (vdsiflc.paths.PREBUILT_FMUS): those are used as they are."""

from __future__ import annotations

from pathlib import Path

from cosim.base.refusal import Refusal
from vdsiflc.declarations import ALL
from vdsiflc.fmu.builder import DEFAULT_OUT, build_fmu, fmu_path
from vdsiflc.fmu.versions import version
from vdsiflc.fmu_attachments import attach_all
from vdsiflc.paths import PREBUILT_FMUS

__all__ = ["DEFAULT_OUT", "build_all", "fmu_path"]


def build_all(out_dir: Path = DEFAULT_OUT, force: bool = False, fmi_version: int = 2) -> dict[str, Path]:
    """Build every declared FMU as FMI `fmi_version` (skipped when up to date) and attach the
    files each carries beside its model (vdsiflc.fmu_attachments: its smoke test, reference results,
    parameter sets); returns {model_identifier: path}. In a platform wheel's own folder: its FMUs."""
    if PREBUILT_FMUS is not None and Path(out_dir).resolve() == PREBUILT_FMUS:
        return _prebuilt(PREBUILT_FMUS, force, fmi_version)
    fmus = {ident: build_fmu(decl, out_dir, force, fmi_version) for ident, decl in ALL.items()}
    attach_all(out_dir, fmi_version, fmus)
    return fmus


def _prebuilt(folder: Path, force: bool, fmi_version: int) -> dict[str, Path]:
    """The FMUs the wheel carries, as they are: built, attachments included, from the sources this
    package holds when the wheel was made, so nothing is checked by compiling (their build key
    names the compiler, which this machine need not have) and nothing is written in
    site-packages (it may be read-only); vdsiflc build --out DIR builds them from source."""
    if force:
        raise Refusal(f"the FMUs in {folder} came built with the package and are not rebuilt there; "
                      "`vdsiflc build --out DIR --force` builds them from source elsewhere (a C compiler needed)")
    fmus = {ident: fmu_path(ident, folder, fmi_version) for ident in ALL}
    missing = sorted(path.name for path in fmus.values() if not path.is_file())
    if missing:
        raise Refusal(f"the package's prebuilt FMUs (FMI {version(fmi_version).name}) in {folder} lack "
                      f"{', '.join(missing)}: reinstall the wheel")
    return fmus
