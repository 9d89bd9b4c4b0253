"""Files written whole or not at all, and reproducible zip archives (FMUs, .ssp)."""

from __future__ import annotations

import contextlib
import os
import zipfile
from pathlib import Path


@contextlib.contextmanager
def replaced(path: str | Path):
    """Yield a temporary path beside `path` (same suffix, so writers that go by it still do);
    when the body succeeds it replaces `path` in one rename, when it fails it is removed. A
    reader never sees a half-written file under the final name."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial" + path.suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


ZIP_TIME = (2022, 10, 10, 0, 0, 0)  # one fixed date for every member, so the same inputs give the same bytes


def zip_member(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    """A deflated member with the fixed date and plain permissions (a reproducible archive)."""
    info = zipfile.ZipInfo(name, ZIP_TIME)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)
