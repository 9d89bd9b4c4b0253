"""Zip archives (.ssp, .fmu) opened as untrusted input: member names and the paths a system
file names are confined to the archive or the file's folder, and unpacking is bounded.

- A member name or a path in a system file is relative, uses '/' only, names no drive, URI
  scheme or parent above its root (`confined`); an archive with one such member, with two
  members of one name, or with more than MAX_MEMBERS members is refused as a whole.
- Only the members asked for are unpacked (`Unpacker`), each checked before a byte is
  written: at most MAX_RATIO times smaller packed than unpacked (beyond RATIO_FLOOR), and
  all of them together at most MAX_TOTAL bytes and within the free space of the folder.
"""

from __future__ import annotations

import shutil
import unicodedata
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from cosim.base.refusal import Refusal

MAX_MEMBERS = 10_000
MAX_TOTAL = 4 * 2**30  # bytes unpacked from one archive
MAX_RATIO = 200  # unpacked / packed; deflate gives at most ~1030 for a run of zeros, XML gives 5-30
RATIO_FLOOR = 2**24  # members below 16 MiB unpacked are not held to MAX_RATIO


class ArchiveError(Refusal):
    """An archive or a path that cannot be used safely; the message names it and the rule."""


def confined(reference: str) -> PurePosixPath | None:
    """The relative path `reference` names (with '.' and 'a/..' resolved), or None if it is not
    confined: empty, absolute, with a backslash, a drive letter or URI scheme (':'), a control
    character, or a '..' that climbs above its root."""
    if not reference or "\\" in reference or ":" in reference or reference.startswith("/"):
        return None
    if any(unicodedata.category(c) == "Cc" for c in reference):
        return None
    parts: list[str] = []
    for part in reference.split("/"):
        if part in ("", "."):
            continue
        if part == "..":
            if not parts:
                return None
            parts.pop()
        else:
            parts.append(part)
    return PurePosixPath(*parts) if parts else None


def why_not_confined(reference: str) -> str:
    if "\\" in reference:
        return "it contains a backslash"
    if ":" in reference:
        return "it names a drive or a URI scheme (':')"
    if reference.startswith("/"):
        return "it is an absolute path"
    if not reference.strip("/."):
        return "it names no file"
    if any(unicodedata.category(c) == "Cc" for c in reference):
        return "it contains a control character"
    return "its '..' leads outside"


def inside(root: Path, reference: str, what: str) -> Path:
    """root / reference for a confined reference that stays inside root also after symbolic
    links are followed; ArchiveError naming `what` otherwise."""
    rel = confined(reference)
    if rel is None:
        raise ArchiveError(f"{what} {reference!r} is not a path inside {root}: {why_not_confined(reference)}")
    path = root / rel
    if not path.resolve().is_relative_to(root.resolve()):
        raise ArchiveError(f"{what} {reference!r} leads outside {root} (through a symbolic link)")
    return path


def checked_members(zf: zipfile.ZipFile, archive: str) -> dict[str, zipfile.ZipInfo]:
    """{name: info} of every file member; ArchiveError for a hostile or duplicated name or
    too many members (the archive is refused as a whole: no member of it is trusted)."""
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        raise ArchiveError(f"{archive}: {len(infos)} members, more than the {MAX_MEMBERS} an archive may hold")
    members: dict[str, zipfile.ZipInfo] = {}
    for info in infos:
        name = info.filename
        folder = name.endswith("/")
        bare = name[:-1] if folder else name
        plain = confined(bare)
        if plain is None or plain.as_posix() != bare:
            raise ArchiveError(f"{archive}: member {name!r} cannot be unpacked inside the archive's folder: "
                               f"{why_not_confined(bare) if confined(bare) is None else 'it is not a plain path'}")
        if bare in members:
            raise ArchiveError(f"{archive}: two members are named {bare!r}")
        if not folder:
            members[bare] = info
    return members


@dataclass
class Unpacker:
    """Unpacks members of one archive into `folder` on demand, within the limits above."""

    zf: zipfile.ZipFile
    archive: str
    folder: Path
    members: dict[str, zipfile.ZipInfo] = field(init=False)
    unpacked: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self.members = checked_members(self.zf, self.archive)

    def path(self, reference: str, what: str) -> Path:
        """The member `reference` names, unpacked (once) under folder; ArchiveError if it is not
        confined, not in the archive, or over a limit."""
        rel = confined(reference)
        if rel is None:
            raise ArchiveError(f"{what} {reference!r} is not a path inside the archive {self.archive}: "
                               f"{why_not_confined(reference)}")
        name = rel.as_posix()
        target = self.folder / rel
        if target.is_file():
            return target
        info = self.members.get(name)
        if info is None:
            raise ArchiveError(f"{what} {reference!r}: the archive {self.archive} has no member {name!r}")
        self._check(info)
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            with self.zf.open(info) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst, 2**20)  # zipfile stops at the declared size and checks the CRC
        except (OSError, zipfile.BadZipFile, EOFError) as exc:
            target.unlink(missing_ok=True)
            raise ArchiveError(f"{self.archive}: member {name!r} cannot be unpacked ({exc})") from exc
        self.unpacked += info.file_size
        return target

    def all(self) -> None:
        """Every member (an FMU: its binaries, resources and description all belong to it)."""
        for name in self.members:
            self.path(name, "member")

    def _check(self, info: zipfile.ZipInfo) -> None:
        size, packed = info.file_size, max(1, info.compress_size)
        if size > RATIO_FLOOR and size / packed > MAX_RATIO:
            raise ArchiveError(f"{self.archive}: member {info.filename!r} unpacks {size / packed:.0f} times larger "
                               f"({size} bytes from {info.compress_size}), more than the {MAX_RATIO} times allowed")
        if self.unpacked + size > MAX_TOTAL:
            raise ArchiveError(f"{self.archive}: unpacking {info.filename!r} would bring what is unpacked to "
                               f"{self.unpacked + size} bytes, more than the {MAX_TOTAL} allowed")
        free = shutil.disk_usage(self.folder).free
        if size > free:
            raise ArchiveError(f"{self.archive}: member {info.filename!r} needs {size} bytes; {self.folder} has "
                               f"{free} free")


def unpack_all(archive: Path, folder: Path, what: str = "archive") -> Path:
    """Every member of `archive` into `folder`, within the limits (an FMU before it is loaded)."""
    folder.mkdir(parents=True, exist_ok=True)
    try:
        with zipfile.ZipFile(archive) as zf:
            Unpacker(zf, str(archive), folder).all()
    except (OSError, zipfile.BadZipFile) as exc:
        raise ArchiveError(f"{archive}: not a readable {what} ({exc})") from exc
    return folder


# ------------------------------------------------------------------ writing: reproducible archives

ZIP_TIME = (2022, 10, 10, 0, 0, 0)  # one fixed date for every member, so the same inputs give the same bytes


def zip_member(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    """A deflated member with the fixed date and plain permissions (a reproducible archive)."""
    info = zipfile.ZipInfo(name, ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)
