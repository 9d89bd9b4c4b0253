"""The mission FMU's interface: a piecewise-constant signal source for the depth loop.

It drives the controller's depth reference `z_ref` and the plant's internal-wave gate
`strong` from breakpoints that are parameters, so that the whole mission lives inside the
system: a master needs only a stop time and a step (docs/fmus.md, "Mission source"). A
scenario (models/scenarios/) sets the breakpoints; the defaults are the paper mission.
"""

from vdsiflc._version import __version__
from vdsiflc.fmu.declaration import ModelDeclaration, Variable, log_categories
from vdsiflc.fmu.rules import Rule

CAPACITY = 16  # breakpoints per signal: ref_time/ref_depth and window_start/window_end
PAPER_REFERENCE = ((0.0, 20.0), (360.0, 40.0), (720.0, 20.0), (1080.0, 40.0))
PAPER_WINDOWS = ((200.0, 260.0), (560.0, 620.0), (920.0, 980.0), (1280.0, 1340.0))


def _param(name, start, description, unit=None, lo=None, hi=None, type="Real"):
    return Variable(name, type, "parameter", "fixed", description, start=start, min=lo, max=hi, unit=unit)


def _table(name, values, description, unit):
    padded = list(values) + [0.0] * (CAPACITY - len(values))
    return tuple(_param(f"{name}[{k + 1}]", padded[k], description, unit=unit) for k in range(CAPACITY))


VARIABLES = (
    Variable("z_ref", "Real", "output", "discrete", "depth reference (positive down) at the current time",
             unit="m"),
    Variable("strong", "Real", "output", "discrete",
             "internal-wave gate at the current time: 1 inside a window, else 0"),
    _param("n_ref", len(PAPER_REFERENCE), "number of reference breakpoints in use (ref_time[1..n_ref])",
           type="Integer", lo=1, hi=CAPACITY),
    *_table("ref_time", [t for t, _ in PAPER_REFERENCE],
            "time from which ref_depth[k] holds; increasing over 1..n_ref, entries beyond n_ref unused", "s"),
    *_table("ref_depth", [z for _, z in PAPER_REFERENCE],
            "depth reference from ref_time[k] on (before ref_time[1]: ref_depth[1])", "m"),
    _param("n_windows", len(PAPER_WINDOWS), "number of internal-wave windows in use", type="Integer",
           lo=0, hi=CAPACITY),
    *_table("window_start", [a for a, _ in PAPER_WINDOWS],
            "start of internal-wave window k; windows are ordered and do not overlap", "s"),
    *_table("window_end", [b for _, b in PAPER_WINDOWS], "end of internal-wave window k (exclusive)", "s"),
)


# The breakpoints in use increase and the windows do not overlap (the C checks are generated
# from these; mission.c checks before them that every value in use is finite).
RULES = (
    Rule("ref_time[k]", ">", "ref_time[k-1]", "breakpoint {k}: ref_time does not increase", over=(2, "n_ref")),
    Rule("window_start[k]", "<", "window_end[k]", "breakpoint {k}: window_start is not before window_end",
         over=(1, "n_windows")),
    Rule("window_end[k-1]", "<=", "window_start[k]", "breakpoint {k}: the window overlaps or precedes the one "
         "before it", over=(2, "n_windows")),
)


MISSION = ModelDeclaration(
    model_identifier="vdsiflc_mission",
    model_name="UUV depth mission",
    description=("Piecewise-constant signal source of the UUV depth loop: the depth reference z_ref and the "
                 "internal-wave gate strong, from breakpoints given as parameters."),
    version=__version__,
    variables=VARIABLES,
    sources=("mission/mission.c",),
    headers=(),
    log_categories=log_categories("breakpoints checked at initialisation"),
    can_handle_variable_step=True,
    default_step=0.01,
    default_stop=1440.0,
    rules=RULES,
    documentation=(
        "Timing: the outputs are the signals at the FMU's current time: after fmi2ExitInitializationMode at "
        "the start time, after fmi2DoStep(t, H) at t + H. z_ref(T) is ref_depth[k] for the last k <= n_ref "
        "with ref_time[k] <= T (ref_depth[1] before ref_time[1]); strong(T) is 1 if window_start[k] <= T < "
        "window_end[k] for some k <= n_windows, else 0. A breakpoint within 1e-9 of the time (relative, at "
        "least 1e-9 s) of a communication point counts as reached there, so a master that accumulates "
        "t += H sees each change at the communication point it falls on.",
        "In the depth loop a Jacobi master (libcosim, OMSimulator) gives the controller and the plant the "
        "signals at t for the step from t; a Gauss-Seidel master does the same if it steps this FMU after "
        "them (the order of models/uuv_depth_loop.ssd).",
        "Checked at initialisation: ref_time increasing over 1..n_ref; window_start[k] < window_end[k] and "
        "window_end[k] <= window_start[k + 1] over 1..n_windows; every breakpoint in use finite.",
    ),
)
