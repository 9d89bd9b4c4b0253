"""Build the release files: the sdist, and from it a platform wheel (manylinux2014 x86_64) that
carries cosim's compiled extensions and the product's FMUs built, so that installing it needs no
compiler. Run with the checkout's environment (its builder makes the FMUs):

    .venv/bin/python .ci/build_wheel.py [--out DIR]      # default build/dist

1. `python -m build --sdist`: the source distribution (fmu_src/, models/, the C extensions'
   sources); installing it builds everything from source, as before.
2. `vdsiflc build` into the checkout's build/fmu (only what changed: each FMU's build key covers
   every input, sources, declaration, flags and compilers, so an FMU kept is the one a fresh build
   gives), and the product's FMUs, FMI 2.0 and 3.0, are copied into vdsiflc/_fmus/ of a copy of
   the unpacked sdist (the checkout itself never holds them; vdsiflc/paths.py).
3. `python -m build --wheel` of that copy: cosim._kernel and cosim._csv compiled, the FMUs as
   package data.
4. `auditwheel repair --plat manylinux2014_x86_64`: refuses a wheel whose extensions need a glibc
   newer than 2.17 or a library outside the manylinux policy, and tags it. `--patcher none`: the
   extensions link libc only, so nothing is grafted and no patchelf is needed (Debian 12's, 0.14.3,
   is older than the 0.14.5 auditwheel asks for); a wheel that needed patching would be refused.
   The FMUs' own Linux binaries are inside their zips, out of auditwheel's sight: the builder holds
   them to glibc 2.17 itself (builder.check_glibc_floor).

Both builds run in build's isolated environment (setuptools as pyproject.toml's build-system asks).
Prints the two files' paths, last the wheel's.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PLATFORM = "manylinux2014_x86_64"


def run(*cmd: str | Path) -> None:
    print("+", " ".join(map(str, cmd)), flush=True)
    subprocess.run([str(c) for c in cmd], check=True)


def product_fmus(fmu_dir: Path) -> list[Path]:
    """Build the product's FMUs of both FMI versions in fmu_dir (only what changed); their paths."""
    from vdsiflc import paths
    from vdsiflc.declarations import ALL
    from vdsiflc.fmu.builder import fmu_path
    from vdsiflc.fmu.versions import FMI_VERSIONS

    if not paths.SOURCE_CHECKOUT or Path(paths.__file__).resolve().parents[1] != ROOT:
        sys.exit(f"build_wheel: run it with the environment of this checkout ({ROOT}/.venv/bin/python), "
                 f"not one where vdsiflc is {paths.__file__}")
    run(sys.executable, "-m", "vdsiflc.cli", "build", "--out", fmu_dir)
    return [fmu_path(ident, fmu_dir, v) for v in FMI_VERSIONS for ident in ALL]


def build_wheel(out: Path) -> tuple[Path, Path]:
    """The sdist and the repaired platform wheel, written in out; returns their paths."""
    fmus = product_fmus(ROOT / "build" / "fmu")
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="vdsiflc-wheel-") as tmp:
        work = Path(tmp)
        run(sys.executable, "-m", "build", "--sdist", "--outdir", work / "sdist", ROOT)
        (sdist,) = (work / "sdist").glob("vdsiflc-*.tar.gz")
        with tarfile.open(sdist) as tar:
            tar.extractall(work / "src", filter="data")
        (src,) = (work / "src").iterdir()
        prebuilt = src / "vdsiflc" / "_fmus"  # the builder's layout: <id>.fmu, fmi3/<id>.fmu
        for fmu in fmus:
            target = prebuilt / fmu.relative_to(ROOT / "build" / "fmu")
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(fmu, target)
        run(sys.executable, "-m", "build", "--wheel", "--outdir", work / "wheel", src)
        (wheel,) = (work / "wheel").glob("vdsiflc-*.whl")
        run(sys.executable, "-m", "auditwheel", "repair", "--plat", PLATFORM, "--patcher", "none",
            "-w", work / "repaired", wheel)
        (repaired,) = (work / "repaired").glob(f"vdsiflc-*{PLATFORM}*.whl")
        for made in (sdist, repaired):  # only these two names are written in out
            shutil.copyfile(made, out / made.name)
    return out / sdist.name, out / repaired.name


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.partition("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "dist", help="folder (default: build/dist)")
    sdist, wheel = build_wheel(parser.parse_args().out)
    print(sdist)
    print(wheel)


if __name__ == "__main__":
    main()
