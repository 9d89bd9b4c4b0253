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
`vdsiflc build` says so. The .fmu's zip comment holds a hash of every input (sources,
declaration, flags, compilers); a build whose hash matches is skipped.
"""

from __future__ import annotations

import functools
import hashlib
import html
import logging
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

from cosim.files import replaced, zip_member
from vdsiflc import c_interface, fmi2_description, fmi3_description
from vdsiflc.paths import FMU_DIR, FMU_SRC
from vdsiflc.declarations import ALL
from vdsiflc.fmi3_description import FMI3_TYPES
from vdsiflc.fmu_declaration import FMI_VERSIONS, WRAPPER_HEADERS, WRAPPER_SOURCES, ModelDeclaration

DEFAULT_OUT = FMU_DIR  # vdsiflc.paths: build/fmu of a checkout, the user's cache for an installed package
WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", *WARNINGS)
# Windows: only the functions marked FMI2_Export / FMI3_Export (__declspec(dllexport)) are exported;
# mingw's C99 printf (its own %zu), the runtime linked in statically; no time stamp in the PE
# header and a fixed image base (ld otherwise derives one from the output path), so that the
# same sources give the same bytes.
WIN64_CC = "x86_64-w64-mingw32-gcc"
WIN64_CFLAGS = ("-std=c99", "-O2", "-shared", "-D__USE_MINGW_ANSI_STDIO=1", *WARNINGS,
                "-static", "-static-libgcc", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base")
_KEY_PREFIX = b"vdsiflc-build-key:"
log = logging.getLogger("vdsiflc.build")  # the commands show it: a first run compiles, and says where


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


# Where each FMI version puts the binaries of a platform (FMI 3.0 names platforms by tuple).
PLATFORM_DIRS = {2: {"linux": fmpy.platform, "win64": "win64"},
                 3: {"linux": fmpy.platform_tuple, "win64": "x86_64-windows"}}


def fmu_path(model_identifier: str, out_dir: Path = DEFAULT_OUT, fmi_version: int = 2) -> Path:
    """Where build_fmu puts an FMU: <out>/<id>.fmu (FMI 2.0), <out>/fmi3/<id>.fmu (FMI 3.0)."""
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"FMI version {fmi_version!r} is not one of {FMI_VERSIONS}")
    out_dir = Path(out_dir)
    return (out_dir if fmi_version == 2 else out_dir / "fmi3") / f"{model_identifier}.fmu"


def _stage_sources(decl: ModelDeclaration, sources_dir: Path, fmi_version: int) -> list[str]:
    """Copy the model's and the wrapper's files flat into sources_dir; return the .c file
    names to compile."""
    if not FMU_SRC.is_dir():
        raise BuildError(f"{FMU_SRC} not found: the package was installed without its FMU sources")
    sources_dir.mkdir(parents=True)
    c_files: list[str] = []
    for rel in (*decl.sources, *WRAPPER_SOURCES[fmi_version], *decl.headers, *WRAPPER_HEADERS):
        src = FMU_SRC / rel
        if not src.is_file():
            raise BuildError(f"{decl.model_identifier}: source {src} is missing")
        if (sources_dir / src.name).exists():
            raise BuildError(f"{decl.model_identifier}: two sources are named {src.name}")
        shutil.copyfile(src, sources_dir / src.name)
        if src.suffix == ".c":
            c_files.append(src.name)
    (sources_dir / "model_interface.h").write_text(c_interface.header(decl, fmi_version))
    (sources_dir / "model_interface.c").write_text(c_interface.source(decl, fmi_version))
    return c_files + ["model_interface.c"]


# FMI 2.0's function names in the declaration's documentation, and FMI 3.0's for the same call.
_FMI3_NAMES = (("fmi2SetupExperiment", "fmi3EnterInitializationMode"), ("fmi2", "fmi3"))


def _for_version(text: str, fmi_version: int) -> str:
    if fmi_version == 3:
        for old, new in _FMI3_NAMES:
            text = text.replace(old, new)
    return text


def _documentation(decl: ModelDeclaration, fmi_version: int) -> str:
    fmi = "fmi2" if fmi_version == 2 else "fmi3"
    identity = (f"GUID <code>{decl.guid}</code>" if fmi_version == 2
                else f"instantiation token <code>{decl.instantiation_token}</code>")
    rows = []
    sizes = decl.fmi3_sizes() if fmi_version == 3 else [1] * len(decl.variables)
    arrays = decl.array_layout() if fmi_version == 3 else {}
    for vr, v in enumerate(decl.variables):
        if not sizes[vr]:
            continue
        name, start, description = v.name, "" if v.start is None else v.start, v.description
        type_ = v.type if fmi_version == 2 else FMI3_TYPES[v.type]
        if vr in arrays:  # one row for the array: its shape, and its elements' starts
            base, shape, description = arrays[vr]
            name = f"{base} [{' x '.join(map(str, shape))}]"
            start = " ".join(f"{m.start:g}" for m in decl.variables[vr:vr + sizes[vr]])
        domain = "" if v.causality == "output" or v.type == "Boolean" else v.domain_text()
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            name, vr, type_, v.causality, start, domain, v.unit or "", description)) + "</tr>")
    state_word = "state" if fmi_version == 2 else "State"
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(decl.model_name)}</title></head>
<body>
<h1>{html.escape(decl.model_name)}</h1>
<p>{html.escape(decl.description)}</p>
<p>FMI {fmi_version}.0 co-simulation, model identifier <code>{decl.model_identifier}</code>,
{identity}. The C sources are in <code>sources/</code>.</p>
{"".join(f"<p>{html.escape(_for_version(par, fmi_version))}</p>" for par in decl.documentation)}
<p>Errors and warnings are always passed to the logger; the categories
{", ".join(name for name, _ in decl.log_categories)} can be switched with {fmi}SetDebugLogging.
Any {fmi}Error moves the instance to the error state ({fmi}Reset or {fmi}SetFMU{state_word}
recover it).</p>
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
    with replaced(target) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:  # never half an FMU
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


def build_fmu(decl: ModelDeclaration, out_dir: Path = DEFAULT_OUT, force: bool = False,
              fmi_version: int = 2) -> Path:
    """Build decl as an FMI `fmi_version` FMU at fmu_path(...) unless an up-to-date one is there."""
    target = fmu_path(decl.model_identifier, out_dir, fmi_version)
    target.parent.mkdir(parents=True, exist_ok=True)
    cc = _compiler()
    with tempfile.TemporaryDirectory(prefix=f"{decl.model_identifier}-") as tmp:
        root = Path(tmp) / "fmu"
        sources = root / "sources"
        c_files = _stage_sources(decl, sources, fmi_version)
        if fmi_version == 2:
            description = fmi2_description.model_description_xml(decl, c_files)
        else:
            description = fmi3_description.model_description_xml(decl)
            (sources / "buildDescription.xml").write_bytes(fmi3_description.build_description_xml(decl, c_files))
        (root / "modelDescription.xml").write_bytes(description)
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(_documentation(decl, fmi_version))
        win_cc = win64_compiler()
        compilers = [*CFLAGS, _compiler_identity(cc)]
        if win_cc:
            compilers += [*WIN64_CFLAGS, _compiler_identity(win_cc)]
        key = _tree_digest(root, [*compilers, fmpy.__version__])
        if not force and target.is_file() and _existing_key(target) == key:
            return target
        ident, dirs = decl.model_identifier, PLATFORM_DIRS[fmi_version]
        log.info("compiling %s (FMI %d.0) into %s (once, until its sources change)", ident, fmi_version, target.parent)
        compile_binary(ident, cc, CFLAGS, sources, c_files,
                       root / "binaries" / dirs["linux"] / f"{ident}{fmpy.sharedLibraryExtension}")
        if win_cc:
            compile_binary(ident, win_cc, WIN64_CFLAGS, sources, c_files,
                           root / "binaries" / dirs["win64"] / f"{ident}.dll")
        _zip(root, target, key)
    return target


def fmu_platforms(fmu: Path) -> list[str]:
    """The platforms an .fmu has binaries for (linux64, win64, ...; x86_64-linux, ... in FMI 3.0)."""
    with zipfile.ZipFile(fmu) as zf:
        return sorted({n.split("/")[1] for n in zf.namelist() if n.startswith("binaries/") and n.count("/") >= 2})


def build_all(out_dir: Path = DEFAULT_OUT, force: bool = False, fmi_version: int = 2) -> dict[str, Path]:
    """Build every declared FMU as FMI `fmi_version`; returns {model_identifier: path}."""
    return {ident: build_fmu(decl, out_dir, force, fmi_version) for ident, decl in ALL.items()}
