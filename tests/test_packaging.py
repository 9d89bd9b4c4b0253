"""A non-editable install works from any folder. The release (.ci/build_wheel.py): the sdist, which
carries models/ and fmu_src/ and builds everything from source (the extensions at install, the FMUs
in the user's cache at first use), and the platform wheel, manylinux2014 x86_64, which carries the
extensions compiled and the FMUs built, and runs where no compiler is."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TAG = "manylinux2014_x86_64"


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> tuple[Path, Path]:
    """(sdist, platform wheel), as .ci/build_wheel.py makes them."""
    dist = tmp_path_factory.mktemp("dist")
    done = subprocess.run([sys.executable, str(ROOT / ".ci" / "build_wheel.py"), "--out", str(dist)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    (sdist,), (wheel,) = dist.glob("vdsiflc-*.tar.gz"), dist.glob("vdsiflc-*.whl")
    return sdist, wheel


def fresh_venv(env_dir: Path) -> tuple[Path, Path]:
    """A venv without this one's packages but for the dependencies: its python and its site-packages,
    where a .pth names this environment's (no network; vdsiflc itself is found first, in its own)."""
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python, site


def digests(folder: Path) -> dict[str, tuple[str, int]]:
    return {p.relative_to(folder).as_posix(): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_the_sdist_builds_everything_from_source_and_runs_from_another_folder(tmp_path, release):
    sdist, _ = release
    names = tarfile.open(sdist).getnames()
    top = names[0].split("/")[0]
    sources = {f"{top}/fmu_src/{p.relative_to(ROOT / 'fmu_src').as_posix()}"
               for p in (ROOT / "fmu_src").rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    assert sources <= set(names), sorted(sources - set(names))
    assert not any("/_fmus/" in n for n in names)  # the FMUs travel built in the platform wheel only
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(sdist)],
                   check=True, capture_output=True, text=True)
    wheel = next(wheels.glob("vdsiflc-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "vdsiflc/_models/scenarios/tuning.toml" in names and "vdsiflc/_fmu_src/fmi/model.h" in names
    assert any(n.startswith("cosim/_kernel") for n in names) and not any("/_fmus/" in n for n in names)
    python, site = fresh_venv(tmp_path / "venv")
    with zipfile.ZipFile(wheel) as zf:  # the wheel itself, unpacked as pip would
        zf.extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    done = subprocess.run([str(python), "-m", "vdsiflc.cli", "simulate", "--scenario", "tuning", "--no-baseline",
                           "--out", "out"], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    cache = tmp_path / "cache" / "vdsiflc"  # FMUs in the user's cache, not in site-packages
    assert f"vdsiflc: compiling vdsiflc_controller (FMI 2.0) into {cache}" in done.stderr  # the first run says so
    assert not (site / "build").exists()
    checkout = tmp_path / "checkout"
    subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--scenario", "tuning", "--no-baseline",
                    "--out", str(checkout)], check=True, capture_output=True)
    assert (elsewhere / "out" / "results.csv").read_bytes() == (checkout / "results.csv").read_bytes()


def _wheel_holds_the_fmus_built(wheel: Path, tmp_path: Path) -> None:
    """Every product FMU of both FMI versions, each with its build key and Linux binaries held to
    glibc 2.17, as the wheel's tag promises for its extensions (the FMUs' ELF files are inside
    their zips, which auditwheel does not open)."""
    from vdsiflc.declarations import ALL
    from vdsiflc.fmu.builder import GLIBC_FLOOR, build_key
    from vdsiflc.fmu.elf import glibc_above

    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(tmp_path / "wheel", [n for n in zf.namelist() if n.startswith("vdsiflc/_fmus/")])
    prebuilt = tmp_path / "wheel" / "vdsiflc" / "_fmus"
    assert sorted(p.relative_to(prebuilt).as_posix() for p in prebuilt.rglob("*.fmu")) == \
        sorted(f"{sub}{ident}.fmu" for sub in ("", "fmi3/") for ident in ALL)
    for fmu in prebuilt.rglob("*.fmu"):
        assert build_key(fmu) is not None, fmu
        with zipfile.ZipFile(fmu) as zf:
            for name in (n for n in zf.namelist() if n.endswith(".so")):
                (tmp_path / "so").write_bytes(zf.read(name))
                assert not glibc_above(tmp_path / "so", GLIBC_FLOOR), (fmu, name)


@pytest.mark.slow
def test_the_platform_wheel_runs_simulate_without_a_compiler(tmp_path, release):
    _, wheel = release
    python_tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    assert wheel.name.startswith("vdsiflc-") and f"-{python_tag}-{python_tag}-{TAG}." in wheel.name, wheel.name
    shown = subprocess.run([sys.executable, "-m", "auditwheel", "show", str(wheel)], capture_output=True, text=True,
                           check=True).stdout
    assert 'consistent with the following platform tag: "manylinux_2_17_x86_64"' in " ".join(shown.split()), shown
    _wheel_holds_the_fmus_built(wheel, tmp_path)
    # a machine without a compiler: PATH only the new venv's bin (python, vdsiflc, cosim), CC a missing program
    python, site = fresh_venv(tmp_path / "venv")
    bin_dir = python.parent
    env = {"PATH": str(bin_dir), "HOME": str(tmp_path), "XDG_CACHE_HOME": str(tmp_path / "cache"),
           "CC": str(tmp_path / "no-such-cc")}
    assert not any(shutil.which(tool, path=env["PATH"]) for tool in ("cc", "gcc", "ld", "x86_64-w64-mingw32-gcc"))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-index", "--no-deps",
                    str(wheel)], check=True, capture_output=True, text=True, env=env)
    prebuilt = site / "vdsiflc" / "_fmus"
    before = digests(prebuilt)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    runs = {}
    for fmi in ("2", "3"):
        done = subprocess.run([str(bin_dir / "vdsiflc"), "simulate", "--scenario", "tuning", "--no-baseline",
                               "--fmi", fmi, "--out", f"out{fmi}"], cwd=elsewhere, env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "compiling" not in done.stderr, done.stderr
        runs[fmi] = (elsewhere / f"out{fmi}" / "results.csv").read_bytes()
    assert runs["2"] == runs["3"] and runs["2"].count(b"\n") > 12000  # 120 s at 0.01 s, the same bits
    assert digests(prebuilt) == before and len(before) == 6  # used in place, not rebuilt, not rewritten
    assert not (tmp_path / "cache" / "vdsiflc").exists()  # and not copied into the cache either
    # what the wheel does not carry must be compiled: refused, naming what and the missing compiler
    done = subprocess.run([str(bin_dir / "vdsiflc"), "build", "--out", "fmus"], cwd=elsewhere, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert f"vdsiflc_controller (FMI 2.0) is compiled from its C sources, which needs a C compiler: " \
           f"'{env['CC']}' does not run" in done.stderr, done.stderr


def test_without_a_compiler_a_build_is_refused_naming_what_and_the_compiler(tmp_path, monkeypatch):
    """The quick half of the slow test above: what must be compiled, where no compiler is, is a
    Refusal (exit 2, no traceback) naming the FMU and the compiler."""
    from cosim.base.refusal import Refusal
    from vdsiflc.declarations import ALL
    from vdsiflc.fmu.builder import build_fmu

    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(Refusal, match=r"vdsiflc_controller \(FMI 3.0\) is compiled from its C sources, which needs a "
                                      r"C compiler: '.*no-such-cc' does not run"):
        build_fmu(ALL["vdsiflc_controller"], tmp_path, fmi_version=3)
    assert not list(tmp_path.rglob("*.fmu"))


def test_a_wheels_fmus_are_taken_as_they_are_never_rebuilt(tmp_path, monkeypatch):
    """build_all on the folder of a platform wheel's FMUs returns them without building (or asking for
    a compiler); --force there, or a wheel that lost one, is refused."""
    from cosim.base.refusal import Refusal
    from vdsiflc import product_fmus
    from vdsiflc.declarations import ALL

    for ident in ALL:
        (tmp_path / f"{ident}.fmu").write_bytes(b"as the wheel carries it")
    monkeypatch.setattr(product_fmus, "PREBUILT_FMUS", tmp_path.resolve())
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert product_fmus.build_all(tmp_path) == {ident: tmp_path / f"{ident}.fmu" for ident in ALL}
    with pytest.raises(Refusal, match="came built with the package and are not rebuilt there"):
        product_fmus.build_all(tmp_path, force=True)
    with pytest.raises(Refusal, match=r"prebuilt FMUs \(FMI 3.0\) in .* lack vdsiflc_controller.fmu, "):
        product_fmus.build_all(tmp_path, fmi_version=3)


def test_every_package_is_in_the_wheel():
    """pyproject.toml lists its packages by name: a new package missing there is missing from a
    non-editable install (the slow test above would find out; this one says which, at once)."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for top in ("cosim", "vdsiflc")
             for p in (ROOT / top).rglob("__init__.py") if "__pycache__" not in p.parts}
    assert found <= listed, sorted(found - listed)
