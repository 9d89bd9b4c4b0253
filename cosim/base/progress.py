"""A run's progress for a person, on stderr: Simulation.run(progress=Progress(...)).

A run that ends within QUIET seconds says only that it started and how long it took. A
longer one says, as soon as it can tell, how long it is expected to take, then keeps saying
how far it is: on a terminal one line updated in place, elsewhere (a log, CI) a line every
EVERY seconds. The estimate is the run's own speed so far, which is all a general master can
know: the cost of a step is the FMUs' business.
"""

from __future__ import annotations

import sys
import time

from cosim.base.streams import check_open

QUIET = 3.0  # s: a run expected to end sooner is not reported while it runs
EVERY = 10.0  # s between progress lines when stderr is not a terminal
SETTLE = 0.5  # s of running before the first estimate is trusted
CHECK = 0.5  # s between looks at whether stdout and stderr are still read (cosim.base.streams)


def duration_text(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.0f} s" if seconds >= 10 else f"{seconds:.1f} s"
    minutes, s = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {s:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Progress:
    def __init__(self, label: str, stream=None, quiet: float = QUIET, every: float = EVERY, first: str = ""):
        """first: said once, after the label in the first line (an estimate known before the run)."""
        self.label, self.stream = label, stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.quiet, self.every = quiet, every
        self.t0 = time.perf_counter()
        self.announced = False
        self.last = self.checked = self.t0
        check_open()  # a pipe cut before the run starts ends it before it starts
        self._print(f"{label}{first} ...", end="" if self.tty else "\n")

    def _print(self, text: str, end: str = "\n") -> None:
        print(text, end=end, file=self.stream, flush=True)

    def __call__(self, fraction: float) -> None:
        now = time.perf_counter()
        if now - self.checked >= CHECK:
            self.checked = now
            check_open()  # a cut output pipe ends the run now, not at the next line it prints
        elapsed = now - self.t0
        if not 0 < fraction < 1 or elapsed < SETTLE:
            return
        total = elapsed / fraction
        if not self.announced:
            if total < self.quiet:
                return
            self.announced = True
            self._print(("\r" if self.tty else "") + f"{self.label}: expected to take about {duration_text(total)}")
            self.last = now
        left = duration_text(total - elapsed)
        if self.tty:
            if now - self.last >= 0.2:
                self._print(f"\r{self.label} ... {100 * fraction:3.0f} % (about {left} left)  ", end="")
                self.last = now
        elif now - self.last >= self.every:
            self._print(f"{self.label}: {100 * fraction:.0f} % after {duration_text(elapsed)}, about {left} left")
            self.last = now

    def done(self, extra: str = "") -> float:
        elapsed = time.perf_counter() - self.t0
        pad = " " * 20 if self.tty else ""  # over what the last percentage line left
        self._print(f"{chr(13) if self.tty else ''}{self.label}: {elapsed:.2f} s{extra}{pad}")
        return elapsed
