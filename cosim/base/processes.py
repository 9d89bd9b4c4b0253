"""Child processes that never outlive the process that started them.

A CI job that times out is killed with SIGKILL, which no handler sees: the parent cannot stop
its workers then, so each worker watches its parent instead. On Linux the kernel does it
(prctl(PR_SET_PDEATHSIG): SIGKILL as soon as the parent ends, however it ends); elsewhere a
thread of the worker looks every half second whether its parent is still the one it had.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
POLL = 0.5  # s between looks at the parent where the kernel does not watch it


def _kernel_watches() -> bool:
    """Ask Linux to SIGKILL this process when its parent ends; True if it will."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(POLL)
    os._exit(1)


def die_with_parent(parent: int) -> None:
    """In a child process started by the process `parent` (its pid, taken before the fork): end
    when that process ends. Linux's death signal goes with the parent's thread that forked the
    child, so workers are started from the thread that runs them (cosim.pool does)."""
    watched = _kernel_watches()
    if os.getppid() != parent:  # the parent ended before the request took effect
        os._exit(1)
    if not watched:
        threading.Thread(target=_watch, args=(parent,), daemon=True, name="parent-watch").start()
