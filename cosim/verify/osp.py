"""The faults an OSP scenario can express, written as an OSP scenario file per case, so that the
same fault case runs in libcosim (its scenario manager; docs/verify.md shows how) and gives the
results of `cosim verify` in Jacobi mode, bit for bit.

How libcosim (0.11) applies a scenario, measured on our .ssp (docs/verify.md): it looks at its
events before each step, from the time the scenario is loaded (load it before the first step);
an event at T acts from the first step that starts at or after T. A modifier of an output
changes what is read after that step, a modifier of an input what is set before it. So a
fault active at the communication points a <= n < b is, on an output, an event at t_(a-1) and
a reset at t_(b-1); on an input, at t_a and t_b. The scenario's `end` (which removes every
modifier at once) is the stop time, where it never acts.

What it cannot express, and then the case has no scenario: kinds other than override and
bias, a fault that acts at the start time (point 0), and two faults on one variable that
overlap (libcosim keeps one modifier per variable). Times are from the start of the run (libcosim
counts them from the scenario's loading)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cosim.timeline import time_tolerance
from cosim.verify.case_files import file_stem

ACTIONS = ("override", "bias")


def scenario(case, times: np.ndarray, inputs: set[str]) -> tuple[dict | None, str]:
    """(the OSP scenario of a case's faults, '') or (None, why there is none). times: the run's
    communication points; inputs: the connected inputs 'comp.var' (the rest are outputs)."""
    if not case.faults:
        return None, "no faults"
    other = sorted({f.kind for f in case.faults if f.kind not in ACTIONS})
    if other:
        return None, f"OSP scenarios have no {', '.join(other)} (only {' and '.join(ACTIONS)})"
    tol = time_tolerance(times)
    windows = []
    for f in case.faults:
        on = np.flatnonzero((times >= f.start - tol) & (times < f.end - tol))
        a, b = int(on[0]), int(on[-1]) + 1
        if a == 0:
            return None, f"the fault on {f.variable} acts at the start time (libcosim modifies from the first step on)"
        shift = 0 if f.variable in inputs else 1
        windows.append((f, a - shift, b - shift if b < len(times) else None))
    events, starts = [], {(f.variable, a) for f, a, _ in windows}
    for f, a, b in windows:
        for g, c, d in windows:
            if g is not f and g.variable == f.variable and a < (d or len(times)) and c < (b or len(times)):
                return None, f"two faults on {f.variable} overlap (libcosim keeps one modifier per variable)"
        model, variable = f.variable.split(".", 1)
        events.append({"time": _since_start(times, a), "model": model, "variable": variable, "action": f.kind,
                       "value": f.value})
        if b is not None and (f.variable, b) not in starts:  # where the next fault starts, it replaces this one
            events.append({"time": _since_start(times, b), "model": model, "variable": variable, "action": "reset"})
    events.sort(key=lambda e: e["time"])
    return {"description": f"cosim verify case {case.name!r}: its faults as libcosim modifiers", "events": events,
            "end": round(float(times[-1] - times[0]), 9)}, ""


def _since_start(times: np.ndarray, k: int) -> float:
    """Point k's time from the run's start (libcosim's origin: the scenario's loading), to the ns."""
    return round(float(times[k] - times[0]), 9)


def write_scenarios(plan, stage: Path) -> dict[str, str]:
    """osp/<the case's result name>.json for each case that has a scenario; {case: that file, or
    why there is none} for the cases with faults."""
    n = round((plan.stop_time - plan.start_time) / plan.step)
    times = plan.start_time + plan.step * np.arange(n + 1)
    written = {}
    for case in plan.cases:
        data, why = scenario(case, times, set(plan.sources))
        if data is not None:
            name = f"osp/{file_stem(case)}.json"
            (stage / "osp").mkdir(exist_ok=True)
            (stage / name).write_text(json.dumps(data, indent=2) + "\n")
            written[case.name] = name
        elif case.faults:
            written[case.name] = f"none: {why}"
    return written
