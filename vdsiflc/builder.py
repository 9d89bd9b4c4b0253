"""Build FMI 2.0 co-simulation FMUs from a declaration and the C sources in fmu_src/.

For each declaration the builder stages a flat sources/ folder (the model's and the shared
wrapper's C files, plus model_interface.h/.c generated from the declaration), writes
modelDescription.xml and documentation/index.html, compiles sources/ with the system C
compiler against the FMI headers that fmpy ships, and zips the lot deterministically. What is
compiled is exactly what is shipped in sources/, so fmpy.build.build_platform_binary rebuilds
it. Where the mingw-w64 cross compiler is installed, the same sources are also compiled to
binaries/win64/<id>.dll (statically linked, so the DLL needs nothing beside Windows' own
DLLs); where it is not, the FMU is Linux-only and `vdsiflc build` says so. The .fmu's zip
comment holds a hash of every input (sources, declaration, flags, compilers); a build whose
hash matches is skipped.
"""

from __future__ import annotations

import functools
import hashlib
import html
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

from vdsiflc import c_interface
from vdsiflc.declarations import ALL
from vdsiflc.fmi2_description import model_description_xml
from vdsiflc.fmu_declaration import ModelDeclaration

PROJECT_ROOT = Path(__file__).resolve().parent.parent
FMU_SRC = PROJECT_ROOT / "fmu_src"
DEFAULT_OUT = PROJECT_ROOT / "build" / "fmu"
WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", *WARNINGS)
# Windows: only the functions marked FMI2_Export (__declspec(dllexport)) are exported;
# mingw's C99 printf (its own %zu), the runtime linked in statically; no time stamp in the PE
# header and a fixed image base (ld otherwise derives one from the output path), so that the
# same sources give the same bytes.
WIN64_CC = "x86_64-w64-mingw32-gcc"
WIN64_CFLAGS = ("-std=c99", "-O2", "-shared", "-D__USE_MINGW_ANSI_STDIO=1", *WARNINGS,
                "-static", "-static-libgcc", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base")
_ZIP_TIME = (2022, 10, 10, 0, 0, 0)  # fixed, so the same inputs give the same bytes
_KEY_PREFIX = b"vdsiflc-build-key:"


class BuildError(RuntimeError):
    """The C compiler failed or the sources are incomplete; the message has the details."""


def fmi_headers_dir() -> Path:
    return Path(fmpy.__file__).parent / "c-code"


def _compiler() -> str:
    return os.environ.get("CC", "cc")


def win64_compiler() -> str | None:
    """The mingw-w64 cross compiler (VDSIFLC_WIN64_CC overrides; empty disables), or None."""
    cc = os.environ.get("VDSIFLC_WIN64_CC", WIN64_CC)
    return shutil.which(cc) if cc else None


@functools.lru_cache(maxsize=None)  # asked once per process, not once per FMU and build
def _compiler_identity(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"no working C compiler '{cc}' ({exc}); install gcc or set CC") from exc
    return out.splitlines()[0] if out else cc


def _stage_sources(decl: ModelDeclaration, sources_dir: Path) -> list[str]:
    """Copy the model's files flat into sources_dir; return the .c file names to compile."""
    if not FMU_SRC.is_dir():
        raise BuildError(f"{FMU_SRC} not found: the builder needs the project's source tree "
                         "(install the project with 'pip install -e .')")
    sources_dir.mkdir(parents=True)
    c_files: list[str] = []
    for rel in decl.sources + decl.headers:
        src = FMU_SRC / rel
        if not src.is_file():
            raise BuildError(f"{decl.model_identifier}: source {src} is missing")
        if (sources_dir / src.name).exists():
            raise BuildError(f"{decl.model_identifier}: two sources are named {src.name}")
        shutil.copyfile(src, sources_dir / src.name)
        if src.suffix == ".c":
            c_files.append(src.name)
    (sources_dir / "model_interface.h").write_text(c_interface.header(decl))
    (sources_dir / "model_interface.c").write_text(c_interface.source(decl))
    return c_files + ["model_interface.c"]


def _documentation(decl: ModelDeclaration) -> str:
    rows = []
    for vr, v in enumerate(decl.variables):
        domain = "" if v.causality == "output" or v.type == "Boolean" else v.domain_text()
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            v.name, vr, v.type, v.causality, "" if v.start is None else v.start, domain,
            v.unit or "", v.description)) + "</tr>")
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(decl.model_name)}</title></head>
<body>
<h1>{html.escape(decl.model_name)}</h1>
<p>{html.escape(decl.description)}</p>
<p>FMI 2.0 co-simulation, model identifier <code>{decl.model_identifier}</code>,
GUID <code>{decl.guid}</code>. The C sources are in <code>sources/</code>.</p>
{"".join(f"<p>{html.escape(par)}</p>" for par in decl.documentation)}
<p>Errors and warnings are always passed to the logger; the categories
{", ".join(name for name, _ in decl.log_categories)} can be switched with fmi2SetDebugLogging.
Any fmi2Error moves the instance to the error state (fmi2Reset or fmi2SetFMUstate recover it).</p>
<table border="1" cellspacing="0" cellpadding="3">
<tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>start</th><th>domain</th><th>unit</th><th>description</th></tr>
{chr(10).join(rows)}
</table>
</body></html>
"""


def _tree_digest(root: Path, extra: list[str]) -> str:
    h = hashlib.sha256()
    for item in extra:
        h.update(item.encode() + b"\0")
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def _existing_key(fmu: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu) as zf:
            comment = zf.comment
    except (OSError, zipfile.BadZipFile):
        return None
    return comment[len(_KEY_PREFIX):].decode() if comment.startswith(_KEY_PREFIX) else None


def _zip(root: Path, target: Path, key: str) -> None:
    tmp = target.with_suffix(".fmu.partial")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(root).as_posix(), _ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())
        zf.comment = _KEY_PREFIX + key.encode()
    os.replace(tmp, target)  # a reader never sees a half-written FMU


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


def build_fmu(decl: ModelDeclaration, out_dir: Path = DEFAULT_OUT, force: bool = False) -> Path:
    """Build decl into out_dir/<model_identifier>.fmu unless an up-to-date one is there."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{decl.model_identifier}.fmu"
    cc = _compiler()
    with tempfile.TemporaryDirectory(prefix=f"{decl.model_identifier}-") as tmp:
        root = Path(tmp) / "fmu"
        sources = root / "sources"
        c_files = _stage_sources(decl, sources)
        (root / "modelDescription.xml").write_bytes(model_description_xml(decl, c_files))
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(_documentation(decl))
        win_cc = win64_compiler()
        compilers = [*CFLAGS, _compiler_identity(cc)]
        if win_cc:
            compilers += [*WIN64_CFLAGS, _compiler_identity(win_cc)]
        key = _tree_digest(root, [*compilers, fmpy.__version__])
        if not force and target.is_file() and _existing_key(target) == key:
            return target
        ident = decl.model_identifier
        compile_binary(ident, cc, CFLAGS, sources, c_files,
                       root / "binaries" / fmpy.platform / f"{ident}{fmpy.sharedLibraryExtension}")
        if win_cc:
            compile_binary(ident, win_cc, WIN64_CFLAGS, sources, c_files, root / "binaries" / "win64" / f"{ident}.dll")
        _zip(root, target, key)
    return target


def fmu_platforms(fmu: Path) -> list[str]:
    """The platforms an .fmu has binaries for (linux64, win64, ...)."""
    with zipfile.ZipFile(fmu) as zf:
        return sorted({n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/") and n.count("/") >= 2})


def build_all(out_dir: Path = DEFAULT_OUT, force: bool = False) -> dict[str, Path]:
    """Build every declared FMU; returns {model_identifier: path}."""
    return {ident: build_fmu(decl, out_dir, force) for ident, decl in ALL.items()}
