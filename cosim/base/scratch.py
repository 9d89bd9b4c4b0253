"""Temporary folders and files that a killed run does not leave behind for long.

A run killed with SIGKILL (a CI job past its time) runs no `finally`: its staging folders, its
temporary root and its half-written files stay. So each of them is *held* while its process
lives: a folder carries a marker (cosim.base.result_folders' MARKER, with "temporary": true) and an exclusive
flock on its descriptor, a file an flock on its own. The kernel drops a lock when the last
process holding it ends (worker processes forked from the holder keep it until they end too),
however it ends. The next run of the program sweeps what is its own (a folder by its marker, a
file by its name `.NAME.partial-XXXXXXXX.SUFFIX`) and no longer held; anything else is left.

Where there is no flock (Windows), nothing is swept: removing what might be in use is worse
than leaving it.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

fcntl: Any
try:
    import fcntl
except ImportError:  # Windows
    fcntl = None
MARKER = ".written-by.json"  # cosim.base.result_folders' marker: one file names who wrote a folder
PROGRAMS = ("cosim", "vdsiflc")  # the writers whose leftovers a run may sweep
_HELD: dict[str, int] = {}  # path -> the descriptor that holds its lock, in this process
# what this process put in place whole (result folders, the files options name), in order: what an
# interrupt that comes afterwards (a cut pipe at the summary) leaves complete
PLACED: list[Path] = []


def umask() -> int:
    """The process's umask, read without changing it (os.umask can only set it)."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _lock(fd: int) -> bool:
    """Take the exclusive lock on fd if no one holds it."""
    if fcntl is None:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:  # BlockingIOError: held by a live process
        return False


def hold(path: str | Path) -> None:
    """Lock a folder or file this process just made, for as long as it lives (or release())."""
    path = str(path)
    fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if os.path.isdir(path) else 0))
    _lock(fd)
    _HELD[path] = fd


def release(path: str | Path) -> None:
    fd = _HELD.pop(str(path), None)
    if fd is not None:
        os.close(fd)


def temporary_folder(prefix: str, parent: str | Path, writer: str, mode: int | None = None) -> Path:
    """A new folder `parent/prefixXXXXXXXX`, held and marked as writer's temporary; `mode`: its
    permissions (default mkdtemp's 0700; a result stage takes the umask's, as mkdir would)."""
    folder = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    hold(folder)
    if mode is not None:
        os.chmod(folder, mode & ~umask())
    text = json.dumps({"written_by": writer, "files": [], "temporary": True, "pid": os.getpid()})
    (folder / MARKER).write_text(text + "\n")
    return folder


def remove_folder(folder: str | Path) -> None:
    """Remove a temporary folder of ours, and let go of its lock."""
    shutil.rmtree(folder, ignore_errors=True)
    release(folder)


@contextlib.contextmanager
def temporary_root(writer: str):
    """Every temporary file of a command, its workers' too, in one held folder of the system's
    temporary folder (tempfile.tempdir points there within the body), removed however the body
    ends; the stale roots of earlier runs are swept first."""
    base = tempfile.gettempdir()
    sweep(base, tuple(f"{p}-" for p in PROGRAMS))
    root = temporary_folder(f"{writer.replace(' ', '-')}-", base, writer)
    saved, tempfile.tempdir = tempfile.tempdir, str(root)
    try:
        yield root
    finally:
        tempfile.tempdir = saved
        remove_folder(root)


def _ours(folder: Path) -> bool:
    """A temporary folder one of PROGRAMS marked (not a result: those have no "temporary")."""
    try:
        data = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return (isinstance(data, dict) and data.get("temporary") is True and isinstance(data.get("written_by"), str)
            and data["written_by"].split(" ")[0] in PROGRAMS)


def _stale(path: Path) -> int | None:
    """A descriptor holding path's lock if no live process held it, else None."""
    try:
        fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if path.is_dir() else 0))
    except OSError:
        return None
    if _lock(fd):
        return fd
    os.close(fd)
    return None


def sweep(parent: str | Path, prefixes: tuple[str, ...], restore=None) -> None:
    """Remove the leftovers of killed runs in `parent` whose names start with one of prefixes:
    folders marked temporary by one of PROGRAMS and files named as partial_file names them, each
    only if no live process holds it. restore(folder) is offered each stale folder first (a
    result moved aside that must go back); where it returns True the folder is left to it."""
    if fcntl is None:
        return
    try:
        entries = [Path(e.path) for e in os.scandir(parent) if e.name.startswith(prefixes)]
    except OSError:
        return
    for path in entries:
        if path.is_symlink():
            continue
        folder = path.is_dir()
        if (folder and not _ours(path)) or (not folder and not _PARTIAL.fullmatch(path.name)):
            continue
        fd = _stale(path)
        if fd is None:
            continue
        try:
            if folder and not (restore and restore(path)):
                shutil.rmtree(path, ignore_errors=True)
            elif not folder:
                path.unlink(missing_ok=True)
        finally:
            os.close(fd)


_PARTIAL = re.compile(r"\..+\.partial-[A-Za-z0-9_]{8}(\.[^.]*)?")


@contextlib.contextmanager
def partial_file(path: str | Path, sweep_stale: bool = False):
    """Yield a held temporary file beside `path` (.NAME.partial-XXXXXXXX.SUFFIX: the same suffix,
    so that writers that go by it still do), with the permissions a new file gets under the
    umask; when the body succeeds it replaces `path` in one rename, when it fails it is removed.
    A reader never sees a half-written file under the final name. sweep_stale: first remove the
    partial files that killed runs left for this path."""
    path = Path(path)
    if sweep_stale:
        sweep(path.parent, (f".{path.name}.partial-",))
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.partial-", suffix=path.suffix, dir=path.parent)
    tmp = Path(name)
    try:
        _lock(fd)
        os.fchmod(fd, 0o666 & ~umask())
        yield tmp
        os.replace(tmp, path)
    finally:
        os.close(fd)
        tmp.unlink(missing_ok=True)
