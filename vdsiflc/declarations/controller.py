"""The controller FMU's interface: VD-SIFLC, with the SIFLC baseline as `mode = 1`.

Defaults are docs/models.md section 2; k, b, a1, a2, alpha3, T_PWM and D_PWM are Pareto solution 1
of the paper's Table 5, read from models/paper/tables.toml (their one home), and K_s = b
(SIFLC-B). min/max give each parameter's valid domain, not the tuner's search range (that is
Table 4 and belongs to the tuner).
"""

from vdsiflc._version import __version__
from vdsiflc.fmu.declaration import ModelDeclaration, Variable, log_categories
from vdsiflc.fmu.rules import Rule
from vdsiflc.paper import pareto_solution

P1 = pareto_solution(1)

NO_BOUND = None
SHORTEST_TIME = 1e-4  # s: the smallest sample period, window and PWM period accepted


def _param(name, start, description, unit=None, lo=0.0, hi=NO_BOUND, type="Real", tunable=False):
    """A parameter whose declared [lo, hi] (inclusive; None = unbounded) the FMU accepts.
    Tunable ones may change between steps and act from the next sample on; the others
    size buffers or fix precomputed weights and stay as initialised (docs/fmus.md)."""
    return Variable(name, type, "parameter", "tunable" if tunable else "fixed", description, start=start,
                    min=lo, max=hi, unit=unit)


def _gain(name, start, description, unit=None, lo=0.0, hi=NO_BOUND):
    return _param(name, start, description, unit=unit, lo=lo, hi=hi, tunable=True)


def _order(name, start, description):
    return _param(name, start, description, lo=0.0, hi=2.0)


def _output(name, description, unit=None):
    return Variable(name, "Real", "output", "discrete", description, unit=unit)


VARIABLES = (
    # inputs
    Variable("z_ref", "Real", "input", "continuous", "depth reference (positive down)", start=0.0, unit="m"),
    Variable("z", "Real", "input", "continuous", "measured depth (positive down)", start=0.0, unit="m"),
    # outputs: the command and what a user plots or checks
    _output("u", "stern-plane command of the last sample, held until the next", unit="rad"),
    _output("e", "depth error e = ref_now - z at the last sample", unit="m"),
    _output("frac_derivative", "Grunwald-Letnikov fractional derivative D^alpha e at the last sample"),
    _output("d_fd", "fractional distance (D^alpha e + k e) / sqrt(1 + k^2)"),
    _output("alpha", "fractional order in force at the last sample"),
    _output("pwm", "PWM wave y_PWM of the order selector (0 or 1; 0 in SIFLC mode)"),
    _output("scale", "output scale factor in force: r_c (VD-SIFLC) or K_s (SIFLC)", unit="rad"),
    _output("y_flc", "normalised fuzzy controller output in [-1, 1]"),
    # structure
    _param("mode", 0, "0 = VD-SIFLC, 1 = SIFLC baseline (fixed order alpha_siflc, gain K_s)",
           type="Integer", lo=0, hi=1),
    _param("h", 0.01, "sample period: samples at start + n h, whatever the communication step", unit="s",
           lo=SHORTEST_TIME, hi=1.0),
    # fractional distance and fuzzy controller
    _gain("k", P1["k"], "slope of the switching line of the fractional distance"),
    _gain("d_range", 50.0, "range L of the fractional distance: xi = d_fd / L", unit="m", lo=1e-3),
    _param("memory", 10.0, "Grunwald-Letnikov memory window; 0 = full memory up to the stop time",
           unit="s"),
    _param("fd_input", 0, "what the fractional derivative takes: 0 = the error e (the paper's d_FD), "
           "1 = -z, the measured depth negated (no set-point kick)", type="Integer", lo=0, hi=1),
    # order selector
    _order("alpha1", 1.0, "order in the variable-order window while y_PWM = 1"),
    _order("alpha2", 1.3, "order in the variable-order window while y_PWM = 0"),
    _order("alpha3", P1["alpha3"], "order outside the variable-order window"),
    _param("tau", 1.0, "length of the variable-order window after t_c; tau >= h", unit="s", lo=SHORTEST_TIME),
    _gain("r_min", 0.1, "error-change ratio r whose rising crossing marks a large disturbance"),
    _gain("T_PWM", P1["T_PWM"], "PWM period", unit="s", lo=SHORTEST_TIME),
    _gain("D_PWM", P1["D_PWM"], "PWM duty cycle (high phase first)", unit="%", hi=100.0),
    # scale-factor selector
    _gain("b", P1["b"], "upper bound of the scale factor", unit="rad"),
    _gain("a1", P1["a1"], "lower bound of the scale factor in transients (x > x_p); a1 <= b", unit="rad"),
    _gain("a2", P1["a2"], "lower bound of the scale factor in the disturbance band; a2 <= b", unit="rad"),
    _gain("k1", 10.0, "softsign slope for x > x_p"),
    _gain("m1", 5.0, "softsign offset for x > x_p", lo=None),
    _gain("k2", 100.0, "softsign slope for x_e < x <= x_p"),
    _gain("m2", 0.3, "softsign offset for x_e < x <= x_p", lo=None),
    _gain("x_p", 0.02, "relative error above which the transient branch applies; x_e < x_p"),
    _gain("x_e", 0.003, "relative error at or below which the scale factor is b; x_e < x_p"),
    _param("scale_tau", 0.0, "time constant of a first-order lag on r_c; 0 = literal selector",
           unit="s"),
    # SIFLC baseline
    _gain("K_s", P1["b"], "SIFLC output gain (default: SIFLC-B, K_s = b of solution 1)", unit="rad"),
    _order("alpha_siflc", 1.0, "SIFLC's fixed order"),
    # bookkeeping
    _param("z_initial", 0.0, "depth before the first reference, so the first reference is a step",
           unit="m", lo=None),
)


# The rules between parameters, in the FMU's words (the C checks are generated from these):
# the first three among tunables, checked before every step too; tau and memory size the history.
RULES = (
    Rule("x_e", "<", "x_p", "x_e = {x_e} must be smaller than x_p = {x_p}"),
    Rule("a1", "<=", "b", "a1 = {a1} must not exceed b = {b} (a1 is the lower bound)"),
    Rule("a2", "<=", "b", "a2 = {a2} must not exceed b = {b} (a2 is the lower bound)"),
    Rule("tau", ">=", "h", "tau = {tau} must be at least one sample period h = {h}"),
    Rule("memory", ">=", "h", "memory = {memory} s is shorter than one sample period h = {h} s",
         unless=("memory", "==", "0")),
)

CONTROLLER = ModelDeclaration(
    model_identifier="vdsiflc_controller",
    model_name="VD-SIFLC depth controller",
    description=(
        "Variable-order fuzzy logic depth controller for a UUV (Zhu et al., Fractal Fract. 2022): "
        "Grunwald-Letnikov fractional distance, one-dimensional fuzzy rule table, PWM-driven order "
        "selector, softsign scale-factor selector; SIFLC baseline as mode 1."
    ),
    version=__version__,
    variables=VARIABLES,
    sources=("controller/controller.c",),
    headers=("controller/gl_sum.h", "controller/gl_tail.h"),
    log_categories=log_categories("reference changes and detected large disturbances (new t_c)"),
    can_handle_variable_step=True,
    default_step=0.01,
    default_stop=120.0,
    rules=RULES,
    documentation=(
        "Timing: the controller samples every h seconds, at t0 + n h (t0 = the start time), whatever the "
        "communication step H. fmi2DoStep(t, H), for any H > 0, takes every sample whose instant lies in "
        "[t, t + H), all with the inputs set before the call (held over the step); afterwards the outputs hold "
        "the command of the last sample taken (the last n with t0 + n h < t + H), unchanged if the step held "
        "no sample instant. After fmi2ExitInitializationMode u holds a preview of sample 0. A step end within "
        "1e-9 of the time (at most 1e-3 h) of a sample instant counts as that instant, so a master that "
        "accumulates t += H or shortens its last step loses or repeats no sample. At H = h a Gauss-Seidel "
        "master that steps the controller before the plant has zero delay, a Jacobi master one step. With "
        "H > h the controller sees the plant only every H and the plant gets only the last sample's command "
        "of each step: the loop is closed every H, with a weaker derivative action.",
        "Tunable between steps (from the next sample on): k, d_range, r_min, T_PWM, D_PWM, b, a1, a2, k1, m1, "
        "k2, m2, x_p, x_e, K_s; the rules x_e < x_p, a1 <= b, a2 <= b are checked before every step. Fixed: "
        "mode, h, memory, fd_input, tau, the orders and scale_tau (they size the history or fix precomputed weights) "
        "and z_initial. Every value inside a declared [min, max] is accepted.",
        "Memory: the Grunwald-Letnikov sum runs over the last memory / h samples (0: every sample up to "
        "the stop time, which then must be set in fmi2SetupExperiment). Its truncation error is at most "
        "M L^-alpha / |Gamma(1 - alpha)| for |e| <= M and a window of L seconds. For a window of 256 samples or "
        "more and a non-integer order, the terms past the 32nd come from a sum of exponentials whose weights "
        "are each within 1e-16 of the exact ones (checked at initialisation), a few dozen states a sample.",
        "Defaults: Pareto solution 1 of Zhu et al. (2022), Table 5, with the fixed parameters of its "
        "section 3.1.1; mode = 1 turns the order and scale-factor selectors off (SIFLC, gain K_s).",
    ),
)


def baseline_of(params: dict) -> dict:
    """SIFLC-B of the paper (its one definition): the same controller parameters, SIFLC mode
    with K_s = b, the b of this parameter set or, if it sets none, the FMU's, and the fixed order
    alpha_siflc of this parameter set (1, the FMU's default, unless it sets one: the reproduce
    report tests SIFLCs below order 1)."""
    b = params.get("b", CONTROLLER.variable("b").start)
    return {**params, "mode": 1, "K_s": b, "alpha_siflc": params.get("alpha_siflc", 1.0)}
