"""Test support: `python tests/kill_worker_once.py MARKER ARGS...` is `vdsiflc ARGS...` with the
tuning workers' task wrapped, so that the first worker to find the file MARKER missing creates
it and dies (os._exit(17)), as a crashed worker would. The hook lives here, not in the product:
the pool's workers are forked, so they run this module's wrapper."""

from __future__ import annotations

import os
import sys

import vdsiflc.tuning.backends as backends

_real = backends._evaluate_batch
MARKER = sys.argv[1]


def _dying_once(*args):
    try:
        fd = os.open(MARKER, os.O_CREAT | os.O_EXCL)
    except FileExistsError:
        return _real(*args)
    os.close(fd)
    os._exit(17)


if __name__ == "__main__":
    backends._evaluate_batch = _dying_once
    from vdsiflc.cli import main

    sys.exit(main(sys.argv[2:]))
