"""Files and folders written whole or not at all, that never take what the program did not
write; and reproducible zip archives (FMUs, .ssp).

A result folder (a run, an export, a report) carries a marker, MARKER, naming the program
that wrote it and every file it wrote. Such a folder is replaced only by the same program and
only if it holds nothing else; replacing or removing it touches only the files its marker
lists. Anything else at that path (a folder of the user's, a file, a folder that merely holds
a file of the same name as one of ours) is refused, named, and left as it is.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from pathlib import Path

from cosim.base.archives import confined
from cosim.base.refusal import Refusal
from cosim.base.scratch import MARKER, PLACED, partial_file, release, remove_folder, sweep, temporary_folder


class FolderRefused(Refusal):
    """A folder that the program must not write into or replace; the message says why."""


def replaced(path: str | Path):
    """A temporary path beside `path` (same suffix, so writers that go by it still do); when the
    body succeeds it replaces `path` in one rename, when it fails it is removed. A reader never
    sees a half-written file under the final name (cosim.base.scratch.partial_file)."""
    return partial_file(path)


# ------------------------------------------------------------------ result folders


def _marker(folder: Path) -> dict | None:
    """The folder's marker if it has a readable one, else None."""
    try:
        data = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    ok = isinstance(data, dict) and isinstance(data.get("written_by"), str) and isinstance(data.get("files"), list)
    # every name a plain path inside the folder: a marker never makes us touch anything outside it
    plain = ok and all(isinstance(f, str) and (c := confined(f)) is not None and c.as_posix() == f
                       for f in data["files"])
    return data if plain else None


def _contents(folder: Path) -> tuple[set[str], set[str]]:
    """(files, folders) under folder, relative, '/'-separated; a symbolic link counts as a file
    (it is removed, never followed)."""
    files: set[str] = set()
    folders: set[str] = set()
    for root, dirs, names in os.walk(folder):
        rel = Path(root).relative_to(folder)
        for d in list(dirs):
            if (Path(root) / d).is_symlink():
                dirs.remove(d)
                names.append(d)
            else:
                folders.add((rel / d).as_posix())
        files.update((rel / n).as_posix() for n in names)
    return files, folders


def _listing(items, limit: int = 5) -> str:
    items = sorted(items)
    return ", ".join(items[:limit]) + (f" and {len(items) - limit} more" if len(items) > limit else "")


def check_replaceable(folder: str | Path, writer: str, option: str = "--out") -> bool:
    """True if `folder` holds a previous result of `writer` and nothing else, False if it does
    not exist or is empty; FolderRefused naming the option, the folder and what is in the way
    otherwise."""
    folder = Path(folder)
    if not folder.exists() and not folder.is_symlink():
        parent = folder.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise FolderRefused(f"{option} {folder}: {parent} is a file, not a folder")
        return False
    if not folder.is_dir():
        raise FolderRefused(f"{option} {folder}: this is a file, not a folder")
    files, folders = _contents(folder)
    if not files and not folders:
        return False
    marker = _marker(folder)
    if marker is None or marker["written_by"] != writer:
        by = f" ({marker['written_by']} wrote it)" if marker else ""
        raise FolderRefused(f"{option} {folder}: the folder holds files that {writer} did not write{by}: "
                            f"{_listing(files | folders)}; choose another folder (nothing was changed)")
    ours = set(marker["files"]) | {MARKER}
    parents = {p.as_posix() for f in ours for p in Path(f).parents if p != Path(".")}
    extra = (files - ours) | (folders - parents)
    if extra:
        raise FolderRefused(f"{option} {folder}: the folder holds an earlier result of {writer}, and also files "
                            f"{writer} did not write: {_listing(extra)}; move them or choose another folder "
                            "(nothing was changed)")
    return True


def remove_written(folder: str | Path, writer: str, option: str = "--out") -> None:
    """Remove a previous result of `writer` (check_replaceable first): only the files its marker
    lists, then the folders that are left empty, then the folder itself."""
    folder = Path(folder)
    if not check_replaceable(folder, writer, option):
        if folder.is_dir():
            folder.rmdir()  # empty
        return
    marker = _marker(folder) or {"files": []}  # (check_replaceable found a readable one)
    for name in [*marker["files"], MARKER]:
        (folder / name).unlink(missing_ok=True)
    _, folders = _contents(folder)
    for sub in sorted(folders, key=lambda f: f.count("/"), reverse=True):
        (folder / sub).rmdir()
    folder.rmdir()


def write_marker(folder: Path, writer: str, files: list[str] | None = None) -> None:
    """The marker of `folder`: `writer` and `files` (default: every file now in it)."""
    if files is None:
        files = sorted(_contents(folder)[0] - {MARKER})
    text = json.dumps({"written_by": writer, "files": sorted(set(files)),
                       "note": "the files this program wrote here; it replaces or removes only these"}, indent=1)
    with replaced(folder / MARKER) as tmp:
        tmp.write_text(text + "\n")


def listed(folder: str | Path) -> set[str]:
    """The files the marker of folder lists (empty if it has none)."""
    marker = _marker(Path(folder))
    return set(marker["files"]) if marker else set()


def register(folder: str | Path, *files: str) -> None:
    """Add files to the marker of a folder written in place (a tuning run): called before they
    are written, so that the marker always lists at least what is there."""
    folder = Path(folder)
    marker = _marker(folder)
    if marker is None:
        raise FolderRefused(f"{folder} is not a folder this program wrote (no {MARKER})")
    new = set(files) - set(marker["files"])
    if new:
        write_marker(folder, marker["written_by"], [*marker["files"], *new])


def _made_parents(folder: Path) -> list[Path]:
    """Create folder's missing parents; return them, deepest first (to remove them again)."""
    made = []
    parent = folder.parent
    while not parent.exists():
        made.append(parent)
        parent = parent.parent
    folder.parent.mkdir(parents=True, exist_ok=True)
    return made


@contextlib.contextmanager
def written_whole(folder: str | Path, writer: str, option: str = "--out"):
    """Yield a fresh staging folder beside `folder` for a whole result of `writer`. When the
    body succeeds, the stage gets its marker and takes folder's place in two renames; a previous
    result of writer there is then removed (only its files). When the body fails or is
    interrupted, the stage is removed and folder is as it was. A folder that is not empty and
    not a previous result of writer alone is refused before the body runs. The stages and
    set-aside results that killed runs left beside folder are swept first (cosim.base.scratch): a
    result set aside for a swap that never finished goes back into its place."""
    folder = Path(folder).resolve()  # a link to a folder: the folder it leads to
    if folder.parent.is_dir():
        sweep(folder.parent, (f".{folder.name}.partial-", f".{folder.name}.old-"),
              restore=lambda stale: stale.name.startswith(f".{folder.name}.old-") and _restore(stale, folder))
    check_replaceable(folder, writer, option)
    made = _made_parents(folder)
    # the permissions mkdir would give (mkdtemp's are 0700): an export is read by others
    stage = temporary_folder(f".{folder.name}.partial-", folder.parent, writer, mode=0o777)
    done = False
    try:
        yield stage
        write_marker(stage, writer)
        _put_in_place(stage, folder, writer, option)
        PLACED.append(folder)
        done = True
    finally:
        if not done:
            shutil.rmtree(stage, ignore_errors=True)  # ours (made above)
            for parent in made:
                with contextlib.suppress(OSError):
                    parent.rmdir()
        release(stage)


def _restore(aside: Path, folder: Path) -> bool:
    """A set-aside earlier result (aside/run) whose swap a killed run did not finish: back into
    its place if that is empty, else removed (only its files). False: aside holds no such one."""
    previous, by = aside / "run", (_marker(aside) or {}).get("written_by")
    if not previous.is_dir() or by is None:
        return False
    try:
        whole = check_replaceable(previous, by)
    except FolderRefused:
        return True  # something else is in it: left as it is
    if whole and not folder.exists() and not folder.is_symlink():
        os.rename(previous, folder)
    elif whole:
        remove_written(previous, by)
    remove_folder(aside)
    return True


def _put_in_place(stage: Path, folder: Path, writer: str, option: str) -> None:
    previous = check_replaceable(folder, writer, option)  # again: the body may have run for minutes
    if not previous:
        if folder.is_dir():
            folder.rmdir()
        os.rename(stage, folder)
        return
    aside = temporary_folder(f".{folder.name}.old-", folder.parent, writer)
    os.rename(folder, aside / "run")
    try:
        os.rename(stage, folder)
    except BaseException:
        os.rename(aside / "run", folder)
        remove_folder(aside)
        raise
    remove_written(aside / "run", writer, option)
    remove_folder(aside)
