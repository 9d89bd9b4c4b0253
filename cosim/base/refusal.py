"""The one class every refusal derives from.

A Refusal is the program saying it will not or cannot do what it was asked, for a reason it
states: an option, a file, a key or a parameter that cannot be used, an FMU that stopped a run,
a folder that is not its own, a budget a run would exceed. The command line's runner
(cosim.base.command_line) shows its message and exits 2, without a traceback. Anything else
that escapes a command is a bug, and shows its traceback. A Refusal is a ValueError too, so that
callers of the Python API that catch ValueError keep catching it."""

from __future__ import annotations


class Refusal(ValueError):
    """What the program will not or cannot do, and why (its message, for a person)."""
