"""The one rule for every option that names a FILE to write (`cosim --output-file`, `cosim verify
--junit`, `vdsiflc pick --out`; docs/running.md lists them all):

- a path that exists is replaced only when it is a file this program wrote, recognised by its
  content (each kind of file says how: a JUnit file by its generator comment, an .ssv by its
  generationTool, a result CSV by its header, an FMU by its build key);
- never when it is an input of the same run: the same file by its resolved path or its inode,
  so that a symbolic or a hard link to the input is caught;
- never a folder, a device or anything else that is not a regular file, and never through a
  link to nothing;
- written whole: a held temporary file beside it, renamed over it (cosim.base.scratch).

A refusal is FileRefused, naming the option, the path and why, raised by check() before
anything runs and by write() again at the end (the file may have changed meanwhile).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from cosim.base.refusal import Refusal
from cosim.base.scratch import PLACED, partial_file


class FileRefused(Refusal):
    """A file that an option names and that the program must not write; the message says why."""


@dataclass(frozen=True)
class OutputFile:
    """What may be written at `path`: `kind` names it for a person ("a JUnit file"), `ours(path)`
    recognises a file of that kind that this program wrote, `inputs` are the files the run reads."""

    path: Path
    option: str
    kind: str
    ours: Callable[[Path], bool]
    inputs: tuple[Path, ...] = ()
    writer: str = "this program"

    def refuse(self, why: str):
        raise FileRefused(f"{self.option} {self.path}: {why} (nothing was written)")

    def target(self) -> Path:
        """The file to replace: path, or the file a link at path leads to."""
        return Path(os.path.realpath(self.path))

    def check(self) -> Path:
        """The file to write (a link followed), or FileRefused."""
        path, target = self.path, self.target()
        if path.is_symlink() and not path.exists():
            self.refuse("a link to nothing")
        if target.is_dir():
            self.refuse("this is a folder; give a file name")
        if not target.parent.is_dir():
            self.refuse(f"{target.parent} is not a folder" if target.parent.exists() else
                        f"the folder {target.parent} does not exist")
        for source in self.inputs:
            if _same(target, source):
                self.refuse(f"{_sameness(path, source)}, an input of this run; write {self.kind} elsewhere")
        if target.exists():
            if not target.is_file():
                self.refuse("not a regular file (a device, a pipe or a socket); give a file name")
            if not self.ours(target):
                self.refuse(f"the file is there and is not {self.kind} that {self.writer} wrote; "
                            "choose another name, or remove it if it is not needed")
        return target

    @contextlib.contextmanager
    def write(self):
        """Yield a temporary path for the whole file; on success it replaces the target (checked
        again first), on failure it is removed and the target is as it was."""
        target = self.check()
        with partial_file(target, sweep_stale=True) as tmp:
            yield tmp
            self.check()
        PLACED.append(self.path)


def _same(a: Path, b: Path) -> bool:
    """The same file: one resolved path, or one inode on one device (a hard link)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _sameness(given: Path, source: Path) -> str:
    """How the file given is the input: itself, through a symbolic link, or by a hard link."""
    if os.path.realpath(given) != os.path.realpath(source):
        return f"this is the same file as {source} (a hard link)"
    if os.path.abspath(given) != os.path.abspath(source):
        return f"this leads to {source}"
    return f"this is {source}"


def head(path: Path, size: int = 4096) -> bytes:
    """The first bytes of a file (what a recogniser reads; never the whole of a large file)."""
    try:
        with open(path, "rb") as f:
            return f.read(size)
    except OSError:
        return b""


def inputs_of(paths: Iterable[str | Path | None]) -> tuple[Path, ...]:
    """The input paths given (None: an option not used)."""
    return tuple(Path(p) for p in paths if p is not None)
