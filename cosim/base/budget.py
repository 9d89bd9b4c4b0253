"""What a run needs before it starts: memory for its result arrays, disk for what it writes.

A run that cannot fit is refused before anything is allocated, with the size it needs and
the size there is, rather than dying in numpy's MemoryError hours later or filling a disk.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from cosim.base.refusal import Refusal

HEADROOM = 0.9  # of the memory the system reports available: the rest is for everything else


class ResourceError(Refusal):
    """A run or a file would need more memory or disk than there is."""


def size_text(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.0f} bytes" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError("unreachable")


def available_memory() -> int:
    """Bytes the system can give this process without swapping (MemAvailable on Linux)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**62  # unknown: no limit is claimed


UNCHECKED = 64 * 2**20  # a need below this is not checked: numpy's MemoryError covers it, and a
# tuning evaluation (half a megabyte) would otherwise read /proc/meminfo every run (2 % of its time)


def require_memory(nbytes: int, what: str) -> None:
    if nbytes <= UNCHECKED:
        return
    available = int(available_memory() * HEADROOM)
    if nbytes > available:
        raise ResourceError(f"{what} needs {size_text(nbytes)} of memory; {size_text(available)} are available")


def require_disk(folder: str | Path, nbytes: int, what: str) -> None:
    """`folder` or its nearest existing parent has room for nbytes."""
    folder = Path(folder).absolute()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    free = shutil.disk_usage(folder).free
    if nbytes > free:
        raise ResourceError(f"{what} needs about {size_text(nbytes)} of disk; {folder} has {size_text(free)} free")
