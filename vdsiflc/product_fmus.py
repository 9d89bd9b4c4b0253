"""The product's FMUs: the controller, the plant and the mission, declared in
vdsiflc/declarations/ and built by the build chain (vdsiflc.fmu) into build/fmu of a source
checkout or the user's cache (vdsiflc.paths). Building is a step of its own: the commands build
(only what changed), and DepthLoop and the tuning evaluator take the FMUs as they are."""

from __future__ import annotations

from pathlib import Path

from vdsiflc.declarations import ALL
from vdsiflc.fmu.builder import DEFAULT_OUT, build_fmu, fmu_path
from vdsiflc.fmu_attachments import attach_all

__all__ = ["DEFAULT_OUT", "build_all", "fmu_path"]


def build_all(out_dir: Path = DEFAULT_OUT, force: bool = False, fmi_version: int = 2) -> dict[str, Path]:
    """Build every declared FMU as FMI `fmi_version` (skipped when up to date) and attach the
    files each carries beside its model (vdsiflc.fmu_attachments: its smoke test, reference results,
    parameter sets); returns {model_identifier: path}."""
    fmus = {ident: build_fmu(decl, out_dir, force, fmi_version) for ident, decl in ALL.items()}
    attach_all(out_dir, fmi_version, fmus)
    return fmus
