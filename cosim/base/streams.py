"""A closed stdout or stderr ends a command the way an interrupt does.

CI systems pipe a command's output and cut it (`| head`, a log collector that goes away). Python
ignores SIGPIPE, so the next write raises BrokenPipeError wherever it happens: in a progress
line between two cases, in a log message, in the summary at the end. Within `guarded()`,
sys.stdout and sys.stderr raise OutputClosed instead, a KeyboardInterrupt, so that every path
an interrupt takes runs (workers stopped, staged folders removed, nothing half-written) and
the command exits 128 + SIGPIPE = 141, as a shell reports a process that SIGPIPE ended. The
closed stream then swallows what is still written to it, and its descriptor is pointed at
/dev/null so that the interpreter's last flush at exit finds nowhere to fail.
"""

from __future__ import annotations

import contextlib
import io
import os
import select
import signal
import stat
import sys
from typing import NoReturn


class OutputClosed(KeyboardInterrupt):
    """The reader of stdout or stderr went away; args[0] is SIGPIPE (cosim.base.interrupts)."""

    def __init__(self, stream: str):
        super().__init__(int(signal.SIGPIPE))
        self.stream = stream


class _Guarded:
    """A text stream whose closed pipe raises OutputClosed once, then swallows writes."""

    def __init__(self, stream, name: str):
        self._stream, self._name = stream, name
        self.closed_by_reader = False
        self._pipe = _pipe_fd(stream)

    def reader_gone(self) -> bool:
        """Whether the stream is a pipe or socket whose reader closed it (poll says so without
        writing: the write end of a pipe with no reader polls POLLERR)."""
        if self._pipe is None or self.closed_by_reader:
            return False
        poll = select.poll()
        poll.register(self._pipe, select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poll.poll(0))

    def _closed(self) -> NoReturn:
        self.closed_by_reader = True
        with contextlib.suppress(OSError, ValueError, AttributeError):
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())
            os.close(null)
        raise OutputClosed(self._name)

    def write(self, text: str) -> int:
        if self.closed_by_reader:
            return len(text)
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._closed()

    def flush(self) -> None:
        if self.closed_by_reader:
            return
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._closed()

    def __getattr__(self, name):  # isatty, fileno, encoding, buffer: the stream's own
        return getattr(self._stream, name)


@contextlib.contextmanager
def guarded():
    """Within the body, a closed stdout or stderr raises OutputClosed (see above). The body
    flushes stdout itself before it ends (finish()), so that a pipe closed before the last line
    is an OutputClosed there, not a traceback at exit."""
    saved = sys.stdout, sys.stderr
    if isinstance(sys.stdout, _Guarded):  # a command run by another (cosim verify by cosim): guarded already
        yield
        return
    sys.stdout, sys.stderr = _Guarded(sys.stdout, "stdout"), _Guarded(sys.stderr, "stderr")
    try:
        yield
    finally:
        with contextlib.suppress(OutputClosed):
            sys.stdout.flush()
        sys.stdout, sys.stderr = saved


def check_open() -> None:
    """OutputClosed if the reader of a guarded stdout or stderr went away, though nothing was
    written since: called while a long run waits (cosim.base.progress, cosim.pool), so that a cut pipe
    ends it within a second, not at its next line of output."""
    for stream in (sys.stdout, sys.stderr):
        if isinstance(stream, _Guarded) and stream.reader_gone():
            stream._closed()


def _pipe_fd(stream) -> int | None:
    """The descriptor of a stream that is a pipe or a socket (what a reader can close), else None."""
    try:
        fd = stream.fileno()
        mode = os.fstat(fd).st_mode
    except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
        return None
    return fd if (stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)) and hasattr(select, "poll") else None


def finish() -> None:
    """Flush stdout (OutputClosed if its reader went away before the last line)."""
    sys.stdout.flush()


def say(text: str) -> None:
    """A message on stderr that cannot fail: where stderr is closed too, there is no one to tell."""
    with contextlib.suppress(OutputClosed, OSError):
        print(text, file=sys.stderr, flush=True)
