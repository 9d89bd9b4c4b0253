"""Build FMI 2.0 and FMI 3.0 co-simulation FMUs from a declaration and the C sources in fmu_src/.

For each declaration and FMI version the builder stages a flat sources/ folder (the model's
C files, the wrapper of that FMI version and what the wrappers share, plus
model_interface.h/.c generated from the declaration), writes modelDescription.xml (and, for
FMI 3.0, sources/buildDescription.xml) and documentation/index.html, compiles sources/ with
the system C compiler against the FMI headers that fmpy ships, and zips the lot
deterministically. FMI 2.0 FMUs land in <out>/<id>.fmu, FMI 3.0 FMUs in <out>/fmi3/<id>.fmu.
What is compiled is exactly what is shipped in sources/, so fmpy.build.build_platform_binary
rebuilds it. Where the mingw-w64 cross compiler is installed, the same sources are also
compiled to binaries/win64/<id>.dll (FMI 3.0: binaries/x86_64-windows/; statically linked, so
the DLL needs nothing beside Windows' own DLLs); where it is not, the FMU is Linux-only and
`vdsiflc build` says so. Where the aarch64 cross compiler is installed (Debian:
gcc-aarch64-linux-gnu), the FMI 3.0 FMUs also get binaries/aarch64-linux/ (FMI 2.0 names no
such platform). Every Linux binary is held to a glibc floor (GLIBC_FLOOR). The .fmu's zip
comment holds a hash of every input (sources, declaration, flags, compilers); a build whose
hash matches is skipped.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

from cosim.base.archives import zip_member
from cosim.base.output_file import OutputFile
from cosim.base.refusal import Refusal
from vdsiflc.fmu import c_interface
from vdsiflc.fmu.declaration import ModelDeclaration
from vdsiflc.fmu.documentation import index_html
from vdsiflc.fmu.elf import glibc_above
from vdsiflc.fmu.versions import WRAPPER_HEADERS, FmiVersion, version
from vdsiflc.paths import FMU_DIR, FMU_SRC

DEFAULT_OUT = FMU_DIR  # vdsiflc.paths: build/fmu of a checkout, the user's cache for an installed package
WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
# -ffp-contract=off: no a*b+c fused into one rounding (GCC does it on aarch64 in its GNU modes;
# -std=c99 implies off, said here explicitly): every platform's binary gives the same bits.
# -DFMU_GLIBC_FLOOR: the Linux binaries ask for no glibc newer than GLIBC_FLOOR (glibc_floor.h).
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden", "-DFMU_GLIBC_FLOOR",
          *WARNINGS)
AARCH64_CC = "aarch64-linux-gnu-gcc"
# Windows: only the functions marked FMI2_Export / FMI3_Export (__declspec(dllexport)) are exported;
# mingw's C99 printf (its own %zu), the runtime linked in statically; no time stamp in the PE
# header and a fixed image base (ld otherwise derives one from the output path), so that the
# same sources give the same bytes.
WIN64_CC = "x86_64-w64-mingw32-gcc"
WIN64_CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-shared", "-D__USE_MINGW_ANSI_STDIO=1", *WARNINGS,
                "-static", "-static-libgcc", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base")
GLIBC_FLOOR = (2, 17)  # the newest glibc a Linux binary may need (fmu_src/fmi/glibc_floor.h says why)
_KEY_PREFIX = b"vdsiflc-build-key:"
log = logging.getLogger("vdsiflc.build")  # the commands show it: a first run compiles, and says where


class BuildError(Refusal, RuntimeError):
    """The C compiler failed or the sources are incomplete; the message has the details."""


def fmi_headers_dir() -> Path:
    return Path(fmpy.__file__).parent / "c-code"


def _compiler() -> str:
    return os.environ.get("CC", "cc")


def win64_compiler() -> str | None:
    """The mingw-w64 cross compiler (VDSIFLC_WIN64_CC overrides; empty disables), or None."""
    cc = os.environ.get("VDSIFLC_WIN64_CC", WIN64_CC)
    return shutil.which(cc) if cc else None


def aarch64_compiler() -> str | None:
    """The aarch64 Linux cross compiler (VDSIFLC_AARCH64_CC overrides; empty disables), or None."""
    cc = os.environ.get("VDSIFLC_AARCH64_CC", AARCH64_CC)
    return shutil.which(cc) if cc else None


@functools.cache  # asked once per process, not once per FMU and build (a failure is not kept)
def _version_line(cc: str) -> str:
    out = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    return out.splitlines()[0] if out else cc


def _compiler_identity(cc: str, what: str) -> str:
    """cc's identity for the build key. Without a working cc, a BuildError naming what needed it:
    on a machine without a compiler (a platform wheel, which carries the product's FMUs built),
    this is where a build of anything else stops."""
    try:
        return _version_line(cc)
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"{what} is compiled from its C sources, which needs a C compiler: '{cc}' does not run "
                         f"({exc}); install one (Debian: apt-get install gcc) or set CC") from exc


def fmu_path(model_identifier: str, out_dir: Path = DEFAULT_OUT, fmi_version: int = 2) -> Path:
    """Where build_fmu puts an FMU: <out>/<id>.fmu (FMI 2.0), <out>/fmi3/<id>.fmu (FMI 3.0)."""
    return Path(out_dir) / version(fmi_version).subdir / f"{model_identifier}.fmu"


def _stage_sources(decl: ModelDeclaration, sources_dir: Path, v: FmiVersion) -> list[str]:
    """Copy the model's and the wrapper's files flat into sources_dir; return the .c file
    names to compile."""
    if not FMU_SRC.is_dir():
        raise BuildError(f"{FMU_SRC} not found: the package was installed without its FMU sources")
    sources_dir.mkdir(parents=True)
    units = (*decl.sources, *v.sources)  # compiled; the headers (a .c file among them too) are only included
    for rel in (*units, *decl.headers, *WRAPPER_HEADERS, *v.headers):
        src = FMU_SRC / rel
        if not src.is_file():
            raise BuildError(f"{decl.model_identifier}: source {src} is missing")
        if (sources_dir / src.name).exists():
            raise BuildError(f"{decl.model_identifier}: two sources are named {src.name}")
        shutil.copyfile(src, sources_dir / src.name)
    generated = {"model_interface.h": c_interface.header(decl, v), "model_interface.c": c_interface.source(decl, v),
                 **dict(decl.generated_sources), **dict(decl.generated_headers)}
    for name, text in generated.items():
        if (sources_dir / name).exists():
            raise BuildError(f"{decl.model_identifier}: two sources are named {name}")
        (sources_dir / name).write_text(text)
    return [Path(rel).name for rel in units] + ["model_interface.c"] + [name for name, _ in decl.generated_sources]


def _tree_digest(root: Path, extra: list[str]) -> str:
    h = hashlib.sha256()
    for item in extra:
        h.update(item.encode() + b"\0")
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def build_key(fmu: Path) -> str | None:
    """The hash of the inputs fmu was built from (None: not an FMU of this builder). The zip
    comment's first line: what is attached later (vdsiflc.fmu.ls_ref) follows on its own line."""
    try:
        with zipfile.ZipFile(fmu) as zf:
            comment = zf.comment.partition(b"\n")[0]
    except (OSError, zipfile.BadZipFile):
        return None
    return comment[len(_KEY_PREFIX):].decode() if comment.startswith(_KEY_PREFIX) else None


def fmu_output(target: Path) -> OutputFile:
    """Where an FMU is built, under the file rule (cosim.base.output_file): an FMU there is replaced
    only when this builder wrote it (its build key), a file of anyone else's never."""
    return OutputFile(target, "the FMU", "an FMU", lambda path: build_key(path) is not None,
                      writer="the vdsiflc builder")


def _zip(root: Path, target: Path, key: str) -> None:
    with fmu_output(target).write() as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:  # never half
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            zip_member(zf, path.relative_to(root).as_posix(), path.read_bytes())
        zf.comment = _KEY_PREFIX + key.encode()


def compile_binary(name: str, cc: str, flags: tuple[str, ...], sources: Path, c_files: list[str], binary: Path,
                   fmi_headers: Path | None = None) -> None:
    """Compile c_files of sources/ into binary with cc and flags, against fmi_headers (default:
    fmpy's). Raises BuildError with the compiler's output."""
    binary.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, *flags, f"-I{sources}", f"-I{fmi_headers or fmi_headers_dir()}", "-o", str(binary),
           *[str(sources / f) for f in c_files], "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f"compiling {name} failed:\n{' '.join(cmd)}\n{result.stderr}")


def check_glibc_floor(name: str, binary: Path) -> None:
    """BuildError if a Linux binary needs a glibc newer than GLIBC_FLOOR, naming the symbols:
    it would not load on the systems the FMUs promise to load on (docs/fmus.md)."""
    above = glibc_above(binary, GLIBC_FLOOR)
    if above:
        floor = ".".join(map(str, GLIBC_FLOOR))
        raise BuildError(f"{name}: {binary.name} needs a glibc newer than {floor}: "
                         + ", ".join(f"{sym} ({version})" for sym, version in sorted(above.items()))
                         + "; pin their symbol versions in fmu_src/fmi/glibc_floor.h")


def build_fmu(decl: ModelDeclaration, out_dir: Path = DEFAULT_OUT, force: bool = False,
              fmi_version: int = 2) -> Path:
    """Build decl as an FMI `fmi_version` FMU at fmu_path(...) unless an up-to-date one is there."""
    v = version(fmi_version)
    target = fmu_path(decl.model_identifier, out_dir, fmi_version)
    target.parent.mkdir(parents=True, exist_ok=True)
    fmu_output(target).check()  # before anything is compiled
    cc = _compiler()
    with tempfile.TemporaryDirectory(prefix=f"{decl.model_identifier}-") as tmp:
        root = Path(tmp) / "fmu"
        c_files = _stage_sources(decl, root / "sources", v)
        for name, data in v.describe(decl, c_files).items():  # modelDescription.xml (and the build description)
            (root / name).write_bytes(data)
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(index_html(decl, v))
        win_cc = win64_compiler()
        arm_cc = aarch64_compiler() if "aarch64" in v.platforms else None
        what = f"{decl.model_identifier} (FMI {v.name})"
        compilers = [*CFLAGS, _compiler_identity(cc, what)]
        if win_cc:
            compilers += [*WIN64_CFLAGS, _compiler_identity(win_cc, what)]
        if arm_cc:
            compilers += ["aarch64", _compiler_identity(arm_cc, what)]
        key = _tree_digest(root, [*compilers, fmpy.__version__])
        if not force and target.is_file() and build_key(target) == key:
            return target
        ident = decl.model_identifier
        log.info("compiling %s (FMI %s) into %s (once, until its sources change)", ident, v.name, target.parent)
        linux = root / "binaries" / v.platforms["linux"] / f"{ident}{fmpy.sharedLibraryExtension}"
        compile_binary(ident, cc, CFLAGS, root / "sources", c_files, linux)
        check_glibc_floor(ident, linux)
        if win_cc:
            compile_binary(ident, win_cc, WIN64_CFLAGS, root / "sources", c_files,
                           root / "binaries" / v.platforms["win64"] / f"{ident}.dll")
        if arm_cc:
            arm = root / "binaries" / v.platforms["aarch64"] / f"{ident}.so"
            compile_binary(ident, arm_cc, CFLAGS, root / "sources", c_files, arm)
            check_glibc_floor(ident, arm)
        _zip(root, target, key)
    return target


def fmu_platforms(fmu: Path) -> list[str]:
    """The platforms an .fmu has binaries for (linux64, win64, ...; x86_64-linux, ... in FMI 3.0)."""
    with zipfile.ZipFile(fmu) as zf:
        return sorted({n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/") and n.count("/") >= 2})
