"""SIGTERM (and SIGHUP) handled as Ctrl-C is: an exception where the program is, so that every `finally`
runs (temporary folders removed, half-written results discarded, workers stopped) instead of
the process vanishing mid-write."""

from __future__ import annotations

import contextlib
import signal
import threading


def _raise(signum, frame):
    raise KeyboardInterrupt(signum)


# SIGTERM: `kill`, a CI job cancelled; SIGHUP: its terminal or session closed (Python's default for
# both ends the process at once, without a single `finally`)
ENDING = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


@contextlib.contextmanager
def terminate_as_interrupt():
    """Within the body, SIGTERM and SIGHUP raise KeyboardInterrupt(signal number) (only in the
    main thread, where Python delivers signals); the previous handlers are restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _raise) for sig in ENDING}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def interrupt_signal(exc: KeyboardInterrupt) -> signal.Signals:
    """The signal behind a KeyboardInterrupt: SIGTERM if terminate_as_interrupt raised it, else SIGINT."""
    return signal.Signals(exc.args[0]) if exc.args and isinstance(exc.args[0], int) else signal.SIGINT


def interrupt_text(exc: KeyboardInterrupt) -> str:
    """'interrupted (SIGINT)', '... (SIGTERM)', or for a closed output (cosim.base.streams) '... (SIGPIPE:
    stdout or stderr was closed)'."""
    sig = interrupt_signal(exc)
    why = ": stdout or stderr was closed" if sig == signal.SIGPIPE else ""
    return f"interrupted ({sig.name}{why})"


class Interrupted(KeyboardInterrupt):
    """An interrupt that a command has dealt with and described: `message` says what it stopped
    and what was kept (a tuning run's checkpoint and how to resume); args[0] is the signal."""

    def __init__(self, message: str, signum: int):
        super().__init__(int(signum))
        self.message = message
