"""An SSP archive is its own world: it is unpacked only as far as its system uses it, within
limits of size, ratio and members; every path it names stays inside it (no '..', no absolute
path, drive, URI scheme or backslash), and an .ssd names only files in its own folder (no
absolute path, no symbolic link out). /etc/passwd is never read."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from cli_runs import cosim
from fmu_driver import cli_refused


def with_members(ssp: Path, target: Path, extra: dict[str, bytes], replace_ssd=None) -> Path:
    """A copy of the archive ssp with the extra members, its SystemStructure.ssd passed through
    replace_ssd (text to text) if given."""
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if replace_ssd and info.filename == "SystemStructure.ssd":
                data = replace_ssd(data.decode()).encode()
            dst.writestr(info.filename, data)
        for name, data in extra.items():
            dst.writestr(name, data)
    return target


def test_an_ssp_unpacks_only_what_the_system_uses_within_limits(tmp_path, loop_ssp, monkeypatch):
    from cosim.ssp import read_ssp

    bomb = with_members(loop_ssp, tmp_path / "bomb.ssp", {"junk.bin": bytes(2**28)})  # 256 MiB of zeros, unused
    assert bomb.stat().st_size < loop_ssp.stat().st_size + 2**20
    system = read_ssp(bomb)
    unpacked = {p.relative_to(system.resources.name).as_posix() for p in Path(system.resources.name).rglob("*")
                if p.is_file()}
    assert "junk.bin" not in unpacked and "SystemStructure.ssd" in unpacked
    assert cosim(bomb, "--stop-time", "1", "--output-file", tmp_path / "out.csv").returncode == 0
    # the same zeros as the plant's parameter set: used, so held to the ratio limit
    used = with_members(loop_ssp, tmp_path / "used.ssp", {"resources/zeros.ssv": bytes(2**28)},
                        lambda ssd: ssd.replace("resources/plant.ssv", "resources/zeros.ssv"))
    cli_refused(cosim(used, cwd=tmp_path), "resources/zeros.ssv", "times larger")
    import cosim.base.archives as archives

    monkeypatch.setattr(archives, "MAX_MEMBERS", 3)
    cli_refused(cosim(loop_ssp, cwd=tmp_path), "members, more than the 3")


@pytest.mark.parametrize("old,new,words", [
    ("resources/vdsiflc_plant.fmu", "../../../../../../tmp/vdsiflc_plant.fmu", ["its '..' leads outside"]),
    ("resources/vdsiflc_plant.fmu", "/tmp/vdsiflc_plant.fmu", ["it is an absolute path"]),
    ("resources/plant.ssv", "/etc/passwd", ["/etc/passwd", "it is an absolute path"]),
    ("resources/plant.ssv", "../../../../../../../etc/passwd", ["its '..' leads outside"]),
    ("resources/plant.ssv", "resources\\plant.ssv", ["backslash"]),
    ("resources/plant.ssv", "C:/resources/plant.ssv", ["drive or a URI scheme"]),
    ("resources/plant.ssv", "file:///etc/passwd", ["drive or a URI scheme"]),
])
def test_every_path_an_ssp_names_stays_inside_it(tmp_path, loop_ssp, old, new, words):
    hostile = with_members(loop_ssp, tmp_path / "hostile.ssp", {}, lambda ssd: ssd.replace(old, new))
    done = cosim(hostile, cwd=tmp_path)
    cli_refused(done, repr(new), *words)
    assert "root:" not in done.stderr  # /etc/passwd was never read


def test_a_member_with_a_backslash_name_refuses_the_archive(tmp_path, loop_ssp):
    hostile = with_members(loop_ssp, tmp_path / "evil.ssp", {"..\\..\\winevil.txt": b"x"})
    cli_refused(cosim(hostile, cwd=tmp_path), "..\\\\..\\\\winevil.txt", "backslash")
    assert not list(tmp_path.rglob("*winevil*"))


def test_an_ssd_names_only_files_in_its_folder(tmp_path, fmus):
    from cosim.ssp import read_ssd
    from cosim.system import SystemDescriptionError

    folder = tmp_path / "sys"
    folder.mkdir()
    ssd = folder / "s.ssd"
    text = (Path(__file__).parent.parent / "models" / "uuv_depth_loop.ssd").read_text()
    ssd.write_text(text.replace("resources/vdsiflc_plant.fmu", str(fmus["vdsiflc_plant"])))
    with pytest.raises(SystemDescriptionError, match="it is an absolute path"):
        read_ssd(ssd)
    (folder / "link").symlink_to(Path(fmus["vdsiflc_plant"]).parent)
    ssd.write_text(text.replace("resources/vdsiflc_plant.fmu", "link/vdsiflc_plant.fmu"))
    with pytest.raises(SystemDescriptionError, match="through a symbolic link"):
        read_ssd(ssd)
