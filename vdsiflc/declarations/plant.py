"""The plant-and-wave FMU's interface: the DSRV depth-plane vehicle with wave and
internal-wave disturbance (docs/models.md section 1).

Every entry of A and B and the initial state is a parameter, so another vehicle is a
parameter set. The internal-wave gate `strong` is an input: the mission timeline belongs to
the scenario that drives the master, not to the FMU.
"""

from vdsiflc._version import __version__
from vdsiflc.fmu.declaration import ModelDeclaration, Variable, log_categories

A_DSRV = ((-0.6529, -2.4522, 0.0855, 0.0),
          (3.2219, -3.1309, -44.6794, 0.0),
          (0.0, 1.0, 0.0, 0.0),
          (1.0, 0.0, -4.11, 0.0))
B_DSRV = (0.4147, -3.6757, 0.0, 0.0)
STATES = (("w", "heave velocity", "m/s"), ("q", "pitch rate", "rad/s"),
          ("theta", "pitch angle", "rad"), ("z", "depth (positive down)", "m"))


# The continuous states of Model Exchange, in plant.c's order of X (the wave filters, then the servo)
MODEL_STATES = ("w", "q", "theta", "z", "wave_x1", "wave_x2", "strong_x1", "strong_x2", "servo_delta")

NO_LIMIT = 1e60  # Modelica.Constants.inf: the finite number that means "no limit"


def _param(name, start, description, unit=None, lo=None, hi=None, type="Real"):
    return Variable(name, type, "parameter", "fixed", description, start=start, min=lo, max=hi, unit=unit)


def _output(name, description, unit=None, display_unit=None):
    return Variable(name, "Real", "output", "continuous", description, unit=unit, display_unit=display_unit)


_MATRIX = tuple(
    _param(f"A[{i + 1},{j + 1}]", A_DSRV[i][j], f"state matrix: d{STATES[i][0]}/dt per unit {STATES[j][0]}")
    for i in range(4) for j in range(4))
_INPUT = tuple(_param(f"B[{i + 1}]", B_DSRV[i], f"input matrix: d{STATES[i][0]}/dt per unit u") for i in range(4))
_INITIAL = tuple(_param(f"x0[{i + 1}]", 0.0, f"initial {STATES[i][1]}", unit=STATES[i][2]) for i in range(4))

VARIABLES = (
    Variable("u", "Real", "input", "continuous",
             "stern-plane command (held over each communication step); B is per rad of stern-plane angle",
             start=0.0, unit="rad"),
    Variable("strong", "Real", "input", "continuous",
             "internal-wave gate: 0 = off, 1 = on, values between scale the internal wave", start=0.0,
             min=0.0, max=1.0),
    _output("w", "heave velocity", "m/s"),
    _output("q", "pitch rate", "rad/s"),
    _output("theta", "pitch angle", "rad", display_unit="deg"),
    _output("theta_deg", "pitch angle", "deg"),
    _output("z", "depth (positive down)", "m"),
    _output("d", "disturbance on dz/dt: d_wave + strong * d_strong + current", "m/s"),
    _output("d_wave", "conventional-wave disturbance", "m/s"),
    _output("d_strong", "internal-wave disturbance before the gate", "m/s"),
    _output("u_applied", "command applied over the last step, after the limit u_max", "rad"),
    _output("delta", "stern-plane angle: the servo's output, or u_applied without a servo (servo_tau = 0)",
            "rad"),
    *_MATRIX,
    *_INPUT,
    *_INITIAL,
    _param("u_max", NO_LIMIT, "actuator limit: |u| is clipped to u_max (1e60, the default, = no limit)",
           unit="rad", lo=0.0, hi=NO_LIMIT),
    _param("servo_tau", 0.0, "time constant of a first-order stern-plane servo, delta' = (u - delta) / servo_tau, "
           "starting at delta = 0; 0 = none (the vehicle takes the command itself)", unit="s", lo=0.0, hi=100.0),
    _param("h_int", 0.005, "internal step; a communication step that is not a multiple is split", unit="s",
           lo=1e-6, hi=10.0),
    _param("waves", True, "disturbance on (conventional and internal waves)", type="Boolean"),
    _param("noise_psd", 0.01, "power spectral density S of the white noise driving both wave filters",
           lo=0.0),
    _param("zeta", 0.1, "relative damping of the wave filters", lo=0.0),
    _param("w0", 1.2, "peak frequency of the wave spectrum", unit="rad/s", lo=0.0),
    _param("sigma_w", 0.5, "conventional wave strength", lo=0.0),
    _param("sigma_w_strong", 5.0, "internal-wave strength", lo=0.0),
    _param("seed", 1, "seed of the instance's noise generator", type="Integer", lo=0, hi=2**31 - 1),
    _param("current", 0.0, "constant vertical current added to dz/dt (positive down; on whatever `waves` says)",
           unit="m/s", lo=-10.0, hi=10.0),
    # Model Exchange: the states beyond the vehicle's four outputs, then every state's derivative
    *(Variable(name, "Real", "local", "continuous", description) for name, description in (
        ("wave_x1", "conventional-wave filter state x1"), ("wave_x2", "conventional-wave filter state x2"),
        ("strong_x1", "internal-wave filter state x1"), ("strong_x2", "internal-wave filter state x2"))),
    Variable("servo_delta", "Real", "local", "continuous", "the servo's stern-plane angle (0 without a servo)",
             unit="rad"),
    *(Variable(f"der({name})", "Real", "local", "continuous",
               f"time derivative of {name} (Model Exchange; a co-simulation instance does not update it)")
      for name in MODEL_STATES),
)

PLANT = ModelDeclaration(
    model_identifier="vdsiflc_plant",
    model_name="DSRV depth plane with waves",
    description=(
        "Depth-plane dynamics of the Deep Submergence Rescue Vehicle (Healey 1992) at 4.11 m/s, "
        "dx/dt = A x + B u + E d, with conventional and internal waves from Fossen's linear wave "
        "model driven by seeded white noise; integrated exactly (matrix exponential, zero-order hold)."
    ),
    version=__version__,
    variables=VARIABLES,
    sources=("plant/plant.c",),
    headers=(),
    log_categories=log_categories("transition matrices computed for a new internal step or gate value"),
    can_handle_variable_step=True,
    default_step=0.01,
    default_stop=120.0,
    states=tuple((name, f"der({name})") for name in MODEL_STATES),
    # in Model Exchange the command's limit, the gate and (without a servo) the plane act at once
    feedthrough=(("d", ("strong",)), ("u_applied", ("u",)), ("delta", ("u",))),
    documentation=(
        "Integration: exact for the linear dynamics. A communication step is cut at the boundaries of the "
        "noise cells (h_int long, from the start time) inside it; over each piece the input u and the two "
        "noise samples are held and the state advances by the matrix exponential of the augmented system "
        "(scaling and squaring, degree-18 Taylor core: truncation below 1e-22 relative; the rest is "
        "rounding, ~1e-15).",
        "Sea: two independent wave filters K s / (s^2 + 2 zeta w0 s + w0^2), K = 2 zeta w0 sigma, each driven "
        "by one N(0, noise_psd / h_int) sample per noise cell from the instance's seeded xoshiro256** "
        "generator. d = d_wave + strong * d_strong + current enters dz/dt. The samples are drawn in cell order "
        "whatever the gate, so the same seed gives the same sea for any mission and any communication step; "
        "the generator, the place in the cell and its samples are part of the FMU state.",
        "Outputs after fmi2DoStep(t, h) are the state at t + h; u_applied is the command held over that step.",
        "Servo: servo_tau > 0 adds the stern-plane angle delta as a ninth state of the exact discretisation; "
        "with servo_tau = 0 (the default) the vehicle takes u_applied and every result is the 8-state model's.",
        "FMI 3.0: A[i,j], B[i] and x0[i] are scalar variables, as in FMI 2.0, so that importers without "
        "FMI 3.0 array support (OMSimulator) read them.",
        "No limit on the command is u_max = 1e60 (Modelica.Constants.inf), the default: every variable is "
        "finite, so that every importer can read it.",
    ),
)
