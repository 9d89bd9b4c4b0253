"""A figure per violated requirement of a case: the signal, what bounded it (bounds, the settle
band, the overshoot limit, the tube, the running integral against its maximum), the reference,
what the case's faults delivered beside the FMUs' own values, the fault windows shaded and the
first violation marked. matplotlib's object API (no pyplot): no backend, no global state."""

from __future__ import annotations

import math
from typing import BinaryIO

from matplotlib.figure import Figure

from cosim.verify.cases import Case
from cosim.verify.requirements import Bound, Error, Integral, Overshoot, Requirement, Settle, Stl, Tube, steps
from cosim.verify.verdicts import Run, Verdict, shown

LIMIT = "#c0392b"
FAULT = "#f5b041"


def draw(out: BinaryIO, requirement: Requirement, verdict: Verdict, run: Run, case: Case, sources: dict) -> None:
    """The figure of requirement's verdict on the case's run, as a PNG into out. sources: each
    connected input 'comp.var' -> the output 'comp.var' that feeds it (for what faults deliver)."""
    integral = isinstance(requirement, Integral)
    fig = Figure(figsize=(9, 5.6 if integral else 4.2), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True) if integral else [fig.subplots()]
    ax = axes[0]
    t = run.t
    signal = getattr(requirement, "signal", None)
    if signal:
        ax.plot(t, run.signal(signal), color="#1f4e79", lw=1.1, label=f"{signal} (the FMU's own value)")
    reference = getattr(requirement, "reference", None)
    if reference:
        ax.plot(t, run.signal(reference), color="#555555", lw=0.9, ls="--", label=reference)
    if isinstance(requirement, Stl):  # a formula: every signal it reads
        for name in requirement.signals():
            ax.plot(t, run.signal(name), lw=1.0, label=name)
    _limits(ax, requirement, run)
    for f in dict((f.variable, f) for f in case.faults).values():  # one line per faulted variable
        faulted = f.variable == signal or sources.get(f.variable) == signal or sources.get(signal) == f.variable
        if isinstance(requirement, Error):  # nothing else to show: the faulted variable, both ways
            ax.plot(t, run.signal(f.variable), color="#1f4e79", lw=1.1, label=f"{f.variable} (the FMU's own value)")
        if faulted or isinstance(requirement, Error):
            ax.plot(t, run.signal(f"delivered:{f.variable}"), color="#7d3c98", lw=0.9, alpha=0.8,
                    label=f"delivered:{f.variable} (what the fault made of it)")
    if integral:
        times, j = requirement.running(run)
        axes[1].plot(times, j, color="#1f4e79", lw=1.1, label=f"running {requirement.of}")
        axes[1].axhline(requirement.max, color=LIMIT, lw=1, label=f"max {shown(requirement.max)}")
        axes[1].set_ylabel(requirement.of)
    v = verdict.first_violation
    for a in axes:
        for f in case.faults:
            end = run.stop_time if math.isinf(f.end) else f.end
            a.axvspan(f.start, end, color=FAULT, alpha=0.18, lw=0, label="fault active" if a is ax else None)
        if v is not None:
            a.axvline(v.time, color=LIMIT, lw=0.8, ls=":")
    if v is not None and v.value is not None and not integral:
        ax.plot([v.time], [v.value], "x", color=LIMIT, ms=9, mew=2, label=f"first violation, t = {shown(v.time)} s")
    ax.set_xlim(*requirement.limits(run))
    axes[-1].set_xlabel("time [s]")
    ax.set_title(f"{requirement.id} on {case.name}: {verdict.verdict}", fontsize=10)
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best")
    fig.savefig(out, dpi=110, format="png")


def _limits(ax, requirement: Requirement, run: Run) -> None:
    """What bounded the signal, in the requirement's own terms."""
    if isinstance(requirement, Bound):
        for value, name in ((requirement.min, "min"), (requirement.max, "max")):
            if value is not None:
                ax.axhline(value, color=LIMIT, lw=1, label=f"{name} {shown(value)}")
    elif isinstance(requirement, (Settle, Overshoot)):
        t0, t1 = requirement.limits(run)
        s, r = run.signal(requirement.signal), run.signal(requirement.reference)
        for n, (k, before, after, end) in enumerate(steps(run, s, r, t0, t1)):
            start = float(run.t[k])
            if isinstance(requirement, Settle):
                a = start + requirement.within
                b = min(end, a + requirement.hold) if requirement.hold is not None else end
                w = requirement.width(before, after)
                if a >= b:
                    continue  # the next step came first: nothing was tested
                ax.fill_between([a, b], after - w, after + w, color=LIMIT, alpha=0.15, lw=0,
                                label="settle band" if n == 0 else None)
            else:
                limit = after + requirement.max_rel * (after - before)
                ax.hlines(limit, start, end, color=LIMIT, lw=1, label="overshoot limit" if n == 0 else None)
    elif isinstance(requirement, Tube):
        tr = requirement.reference_data[0]
        rows = run.span(float(tr[0]), float(tr[-1]))
        lower, upper = requirement.envelope(run.t[rows])
        ax.fill_between(run.t[rows], lower, upper, color=LIMIT, alpha=0.2, lw=0,
                        label=f"tube of {requirement.file}:{requirement.column}")
    elif isinstance(requirement, Error) and run.error is not None and run.error.time is not None:
        ax.axvline(run.error.time, color=LIMIT, lw=1, label=f"error: {run.error.component}")


def has_figure(requirement: Requirement, case: Case) -> bool:
    """An error requirement has something to show only where the case has faults."""
    return not isinstance(requirement, Error) or bool(case.faults)

