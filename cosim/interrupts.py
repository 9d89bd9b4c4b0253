"""SIGTERM handled as Ctrl-C is: an exception where the program is, so that every `finally`
runs (temporary folders removed, half-written results discarded, workers stopped) instead of
the process vanishing mid-write."""

from __future__ import annotations

import contextlib
import signal
import threading


def _raise(signum, frame):
    raise KeyboardInterrupt(signum)


@contextlib.contextmanager
def terminate_as_interrupt():
    """Within the body, SIGTERM raises KeyboardInterrupt(signal.SIGTERM) (only in the main
    thread, where Python delivers signals); the previous handler is restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def interrupt_signal(exc: KeyboardInterrupt) -> signal.Signals:
    """The signal behind a KeyboardInterrupt: SIGTERM if terminate_as_interrupt raised it, else SIGINT."""
    return signal.Signals(exc.args[0]) if exc.args and isinstance(exc.args[0], int) else signal.SIGINT
