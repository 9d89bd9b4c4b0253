"""The one runner of every command (`cosim`, `cosim verify`, `vdsiflc ...`) and what they share.

- stdout and stderr are guarded (cosim.base.streams): a cut pipe is an interrupt, exit 141;
- SIGTERM and SIGHUP stop a command as Ctrl-C does (cosim.base.interrupts), and every temporary
  file of the command and its workers lives in one held root (cosim.base.scratch);
- a Refusal (cosim.base.refusal) or an OSError (a disk full, a permission denied) shows its
  message and exits 2, without a traceback;
- an interrupt says what it stopped and what was kept (the results put in place before it, say
  when a pipe is cut at the summary, or an Interrupted's own words) and exits 128 + the signal;
- anything else is a bug: its traceback is shown and the exit status is 70 (sysexits'
  EX_SOFTWARE), which CI cannot take for a refusal (2) or a failed verdict (1);
- `--debug` (every command has it) shows the traceback of a refusal or an interrupt too.
"""

from __future__ import annotations

import argparse
import logging
import sys
import traceback
from collections.abc import Callable

from cosim.base.interrupts import Interrupted, interrupt_signal, interrupt_text, terminate_as_interrupt
from cosim.base.refusal import Refusal
from cosim.base.scratch import PLACED, temporary_root
from cosim.base.streams import finish, guarded, say

BUG = 70  # sysexits.h EX_SOFTWARE: an internal software error
NOTHING_KEPT = "nothing of this run was kept"


def distribution_version() -> str:
    """The version of the installed distribution (vdsiflc, which carries cosim)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("vdsiflc")
    except PackageNotFoundError:
        return "not installed"


def debug_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--debug", action="store_true", help="show the traceback of a refusal or an interrupt")


class _Stderr(logging.StreamHandler):
    """A handler writing to whatever sys.stderr is when a message comes (not when it was made)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def show_messages(loggers: tuple[str, ...], prefix: str) -> None:
    """What the library modules log (a build, a penalised candidate, a capped --workers) shown on
    stderr, after `prefix: `, as a command line shows it; once per logger."""
    for name in loggers:
        logger = logging.getLogger(name)
        handler = next((h for h in logger.handlers if isinstance(h, _Stderr)), None)
        if handler is None:
            handler = _Stderr()
            logger.addHandler(handler)
            logger.setLevel(logging.INFO)
        handler.setFormatter(logging.Formatter(f"{prefix}: %(message)s"))


def error_text(exc: BaseException) -> str:
    """What went wrong, for a person: an OSError as 'path: reason' (not '[Errno 17] ...')."""
    if isinstance(exc, OSError) and exc.strerror:
        where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        return f"{where}: {exc.strerror}" if where else exc.strerror
    return str(exc)


def _kept(mark: int) -> str:
    """What an interrupt leaves: the results put in place whole since mark (a cut pipe at the
    summary), else nothing (a result folder or file is put in place only when complete)."""
    done = PLACED[mark:]
    return f"complete: {', '.join(map(str, done))}" if done else NOTHING_KEPT


def run(prog: str, parser: argparse.ArgumentParser, argv: list[str], command: Callable[[argparse.Namespace], int],
        writer: Callable[[argparse.Namespace], str], loggers: tuple[str, ...] = ("cosim",)) -> int:
    """Parse argv and run command(args) as described above; its exit status. writer(args) names the
    command for its temporary root ('cosim verify', 'vdsiflc tune')."""
    with guarded():
        args = parser.parse_args(argv)
        show_messages(loggers, prog)
        mark = len(PLACED)
        try:
            with terminate_as_interrupt(), temporary_root(writer(args)):
                code = command(args)
            finish()
            return code
        except KeyboardInterrupt as exc:
            if args.debug:
                raise
            say(f"{prog}: {exc.message if isinstance(exc, Interrupted) else interrupt_text(exc) + '; ' + _kept(mark)}")
            return 128 + interrupt_signal(exc)
        except (Refusal, OSError) as exc:
            if args.debug:
                raise
            say(f"{prog}: {error_text(exc)}")
            return 2
        except Exception:
            say(f"{prog}: an internal error, a bug of the program (please report it with this traceback):\n"
                + traceback.format_exc().rstrip())
            return BUG
