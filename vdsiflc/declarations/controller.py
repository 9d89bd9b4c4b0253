"""The controller FMU's interface: VD-SIFLC, with the SIFLC baseline as `mode = 1`.

Defaults are SPEC.md section 2; k, b, a1, a2, alpha3, T_PWM and D_PWM are Pareto solution 1
of the paper's Table 5. min/max give each parameter's valid domain, not the tuner's search
range (that is Table 4 and belongs to the tuner).
"""

from vdsiflc.fmu_declaration import WRAPPER_HEADERS, WRAPPER_SOURCES, ModelDeclaration, Variable, log_categories

NO_BOUND = None


def _param(name, start, description, unit=None, lo=0.0, hi=NO_BOUND, lo_open=True, hi_open=False, type="Real"):
    return Variable(name, type, "parameter", "fixed", description, start=start, min=lo, max=hi,
                    min_open=lo_open and lo is not None, max_open=hi_open and hi is not None, unit=unit)


def _order(name, start, description):
    return _param(name, start, description, lo=0.0, hi=2.0, lo_open=True, hi_open=True)


def _output(name, description, unit=None):
    return Variable(name, "Real", "output", "discrete", description, unit=unit)


VARIABLES = (
    # inputs
    Variable("z_ref", "Real", "input", "continuous", "depth reference (positive down)", start=0.0, unit="m"),
    Variable("z", "Real", "input", "continuous", "measured depth (positive down)", start=0.0, unit="m"),
    # outputs: the command and what a user plots or checks
    _output("u", "stern-plane command for [t, t + h], computed from the inputs at t"),
    _output("e", "depth error e = z_now - z at the last sample", unit="m"),
    _output("frac_derivative", "Grunwald-Letnikov fractional derivative D^alpha e at the last sample"),
    _output("d_fd", "fractional distance (D^alpha e + k e) / sqrt(1 + k^2)"),
    _output("alpha", "fractional order in force at the last sample"),
    _output("pwm", "PWM wave y_PWM of the order selector (0 or 1; 0 in SIFLC mode)"),
    _output("scale", "output scale factor in force: r_c (VD-SIFLC) or K_s (SIFLC)"),
    _output("y_flc", "normalised fuzzy controller output in [-1, 1]"),
    # structure
    _param("mode", 0, "0 = VD-SIFLC, 1 = SIFLC baseline (fixed order alpha_siflc, gain K_s)",
           type="Integer", lo=0, hi=1, lo_open=False),
    _param("h", 0.01, "sample period; must equal the communication step size", unit="s", hi=10.0),
    # fractional distance and fuzzy controller
    _param("k", 1.5124, "slope of the switching line of the fractional distance"),
    _param("d_range", 50.0, "range L of the fractional distance: xi = d_fd / L", unit="m"),
    _param("memory", 10.0, "Grunwald-Letnikov memory window; 0 = full memory up to the stop time",
           unit="s", lo_open=False),
    # order selector
    _order("alpha1", 1.0, "order in the variable-order window while y_PWM = 1"),
    _order("alpha2", 1.3, "order in the variable-order window while y_PWM = 0"),
    _order("alpha3", 1.0973, "order outside the variable-order window"),
    _param("tau", 1.0, "length of the variable-order window after t_c", unit="s"),
    _param("r_min", 0.1, "error-change ratio r whose rising crossing marks a large disturbance", lo_open=False),
    _param("T_PWM", 0.2, "PWM period", unit="s"),
    _param("D_PWM", 33.3214, "PWM duty cycle (high phase first)", unit="%", hi=100.0, hi_open=True),
    # scale-factor selector
    _param("b", 10.1324, "upper bound of the scale factor"),
    _param("a1", 4.0732, "lower bound of the scale factor in transients (x > x_p); a1 <= b"),
    _param("a2", 1.1467, "lower bound of the scale factor in the disturbance band; a2 <= b"),
    _param("k1", 10.0, "softsign slope for x > x_p"),
    _param("m1", 5.0, "softsign offset for x > x_p", lo=None),
    _param("k2", 100.0, "softsign slope for x_e < x <= x_p"),
    _param("m2", 0.3, "softsign offset for x_e < x <= x_p", lo=None),
    _param("x_p", 0.02, "relative error above which the transient branch applies; x_e < x_p"),
    _param("x_e", 0.003, "relative error at or below which the scale factor is b", lo_open=False),
    _param("scale_tau", 0.0, "time constant of a first-order lag on r_c; 0 = literal selector",
           unit="s", lo_open=False),
    # SIFLC baseline
    _param("K_s", 10.1324, "SIFLC output gain (default: SIFLC-B, K_s = b of solution 1)"),
    _order("alpha_siflc", 1.0, "SIFLC's fixed order"),
    # bookkeeping
    _param("z_initial", 0.0, "depth before the first reference, so the first reference is a step",
           unit="m", lo=None),
)

CONTROLLER = ModelDeclaration(
    model_identifier="vdsiflc_controller",
    model_name="VD-SIFLC depth controller",
    description=(
        "Variable-order fuzzy logic depth controller for a UUV (Zhu et al., Fractal Fract. 2022): "
        "Grunwald-Letnikov fractional distance, one-dimensional fuzzy rule table, PWM-driven order "
        "selector, softsign scale-factor selector; SIFLC baseline as mode 1."
    ),
    version="0.1.0",
    variables=VARIABLES,
    sources=(*WRAPPER_SOURCES, "controller/controller.c"),
    headers=WRAPPER_HEADERS,
    log_categories=log_categories("reference changes and detected large disturbances (new t_c)"),
    can_handle_variable_step=False,
    default_step=0.01,
    default_stop=120.0,
    documentation=(
        "Timing: the controller is sampled. fmi2DoStep(t, h) reads z_ref and z at t and sets u for "
        "[t, t + h]; after fmi2ExitInitializationMode u already holds the first command. A Gauss-Seidel "
        "master that steps the controller before the plant has zero delay, a Jacobi master one step. "
        "The parameter h must equal the communication step: the fractional derivative's weights and the "
        "first command depend on it, and another step size is refused.",
        "Memory: the Grunwald-Letnikov sum runs over the last memory / h samples (0: every sample up to "
        "the stop time, which then must be set in fmi2SetupExperiment). Its truncation error is at most "
        "M L^-alpha / |Gamma(1 - alpha)| for |e| <= M and a window of L seconds.",
        "Defaults: Pareto solution 1 of Zhu et al. (2022), Table 5, with the fixed parameters of its "
        "section 3.1.1; mode = 1 turns the order and scale-factor selectors off (SIFLC, gain K_s).",
    ),
)
