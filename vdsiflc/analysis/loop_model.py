"""A Python model of the depth loop, for a reading of the paper that would otherwise add code to
the shipped controller FMU (the Oustaloup derivative, which its numbers refute: docs/paper.md). The
controller is controller.c's VD-SIFLC written again in Python with the fractional derivative
pluggable; the plant is the real plant FMU, stepped through fmpy; the mission's signals are
taken from the FMU loop's own run (the mission is a signal source, the same whatever the
controller). The loop is the master's: Gauss-Seidel at H = h, controller then plant.

tests/test_loop_model.py holds it, with the Grunwald-Letnikov derivative, to the FMU loop's
default run at 1e-12, so that what a reading changes is the reading's.
"""

from __future__ import annotations

import ctypes
import math
import tempfile

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from scipy.signal import cont2discrete

from cosim.base.refusal import Refusal
from vdsiflc.declarations import CONTROLLER, PLANT
from vdsiflc.depth_loop import scenario_start_values
from vdsiflc.fmu.builder import DEFAULT_OUT, fmu_path

SIGMOID_SLOPE = 27.6  # controller.c: mu = 0.01 at |xi| = 2/3, 0.99 at |xi| = 1
PLANT_OUT = ("z", "q", "theta")
FMI2_WARNING = 1  # fmi2Status: a status above it is an error
_C1, _C2, _C3, _C4, _C5 = ((i - 3) / 3.0 for i in range(1, 6))  # the triangles' centres


def gl_weights(alpha: float, n_mem: int) -> np.ndarray:
    """w_j(alpha), j = 0..n_mem, by controller.c's recurrence."""
    w = np.empty(n_mem + 1)
    w[0] = 1.0
    for j in range(1, n_mem + 1):
        w[j] = w[j - 1] * (1.0 - (alpha + 1.0) / j)
    return w


class GrunwaldLetnikov:
    """The FMU's derivative: h^-alpha sum_{j <= min(n, N)} w_j x_{n-j}, one weight array per order."""

    def __init__(self, orders, h: float, memory: float, stop_time: float):
        self.n_mem = math.ceil(stop_time / h - 1e-9) if memory == 0 else int(math.floor(memory / h + 0.5))
        self.rev = [gl_weights(a, self.n_mem)[::-1].copy() for a in orders]  # oldest weight first
        self.h_pow = [h ** -a for a in orders]
        self.x, self.n = np.zeros(math.ceil(stop_time / h - 1e-9) + 2), 0  # every sample of the run

    def sample(self, x: float, idx: int) -> float:
        self.x[self.n] = x
        self.n += 1
        m = min(self.n, self.n_mem + 1)
        return self.h_pow[idx] * float(np.dot(self.rev[idx][-m:], self.x[self.n - m:self.n]))


def oustaloup(nu: float, band: tuple[float, float], n: int):
    """Oustaloup's filter for s^nu, 0 < nu < 1, as FOMCON's oustafod builds it: K prod_{k=-n..n}
    (s + w'_k) / (s + w_k), w'_k = wb (wh/wb)^((k + n + (1 - nu)/2) / (2n + 1)), w_k the same with
    (1 + nu), K = wh^nu. Returns (A, B, C, D) of its cascade of sections (s + w')/(s + w)."""
    wb, wh = band
    k = np.arange(-n, n + 1)
    zeros = wb * (wh / wb) ** ((k + n + 0.5 * (1 - nu)) / (2 * n + 1))
    poles = wb * (wh / wb) ** ((k + n + 0.5 * (1 + nu)) / (2 * n + 1))
    m = len(poles)
    # section i: x_i' = -p_i x_i + v_i, out_i = (z_i - p_i) x_i + v_i, with v_0 = u, v_{i+1} = out_i
    a, b = np.zeros((m, m)), np.zeros((m, 1))
    c_row, d = np.zeros(m), 1.0
    for i in range(m):
        a[i, :] = c_row  # v_i = c_row x + d u
        a[i, i] = -poles[i]
        b[i, 0] = d
        c_row = c_row.copy()
        c_row[i] += zeros[i] - poles[i]
    gain = wh ** nu
    return a, b, gain * c_row[None, :], np.array([[gain * d]])


class Oustaloup:
    """The derivative as FOMCON's oustapp realises s^alpha for Simulink: the integer part n =
    floor(alpha) exact (here the backward difference, which is also Grunwald-Letnikov's order 1),
    the fractional part nu = alpha - n by Oustaloup's filter, discretised exactly for the held
    error (zero-order hold at h). One block per order, all fed every sample, the selector
    switching between their outputs (the parallel fixed-order blocks of a Simulink model)."""

    def __init__(self, orders, h: float, band: tuple[float, float] = (1e-3, 1e3), n: int = 5):
        self.h, self.blocks = h, []
        for alpha in orders:
            whole = int(math.floor(alpha))
            nu = alpha - whole
            sys = cont2discrete(oustaloup(nu, band, n), h, method="zoh")[:4] if nu > 0 else None
            # a block: its filter (Ad, Bd's column, Cd's row, Dd), the filter's state, and the last
            # input of each backward difference
            filt = (sys[0], sys[1][:, 0], sys[2][0], float(sys[3][0, 0])) if sys else None
            self.blocks.append([filt, np.zeros(sys[0].shape[0]) if sys else None, [0.0] * whole])

    def sample(self, x: float, idx: int) -> float:
        out, h = 0.0, self.h
        for i, blk in enumerate(self.blocks):
            filt, state, last = blk
            y = x
            if filt is not None:  # ndarray.dot: the BLAS calls of @, with less overhead per call
                ad, b, c, d = filt
                y = float(c.dot(state)) + d * x
                blk[1] = ad.dot(state) + b * x
            for j in range(len(last)):  # backward differences, the history before the start 0
                y, last[j] = (y - last[j]) / h, y
            if i == idx:
                out = y
        return out


def fuzzy_output(xi: float) -> float:
    """controller.c's seven sets and weighted-average defuzzification: sigmoids at the ends, five
    triangles centred at -2/3 .. 2/3 between them, each sum taken in the sets' order (written out:
    this runs every sample of the loop model)."""
    m0 = 1.0 / (1.0 + math.exp(SIGMOID_SLOPE * (xi + 5.0 / 6.0)))
    m1 = 1.0 - 3.0 * abs(xi - _C1)
    m2 = 1.0 - 3.0 * abs(xi - _C2)
    m3 = 1.0 - 3.0 * abs(xi - _C3)
    m4 = 1.0 - 3.0 * abs(xi - _C4)
    m5 = 1.0 - 3.0 * abs(xi - _C5)
    m1 = m1 if m1 > 0.0 else 0.0
    m2 = m2 if m2 > 0.0 else 0.0
    m3 = m3 if m3 > 0.0 else 0.0
    m4 = m4 if m4 > 0.0 else 0.0
    m5 = m5 if m5 > 0.0 else 0.0
    m6 = 1.0 / (1.0 + math.exp(-SIGMOID_SLOPE * (xi - 5.0 / 6.0)))
    num = (0.0 + m0 * -3 / 3.0 + m1 * -2 / 3.0 + m2 * -1 / 3.0 + m3 * 0 / 3.0 + m4 * 1 / 3.0 + m5 * 2 / 3.0
           + m6 * 3 / 3.0)
    den = 0.0 + m0 + m1 + m2 + m3 + m4 + m5 + m6
    return num / den if den > 0 else 0.0


def softsign(x: float) -> float:
    return x / (1.0 + abs(x))


class Controller:
    """controller.c's take_sample, both modes, with the derivative `derivative` (.sample(x, idx))."""

    def __init__(self, v: dict, derivative):
        self.v, self.d = v, derivative
        self.n_tau = int(math.floor(v["tau"] / v["h"] + 0.5))
        self.e = []
        self.ref_now = self.ref_before = v["z_initial"]
        self.have_event, self.n_c, self.r_above, self.rc_lag = False, 0, False, v["b"]
        self.k_norm = math.sqrt(1.0 + v["k"] * v["k"])

    def scale_factor(self, x: float) -> float:
        v = self.v
        if x > v["x_p"]:
            return 0.5 * (v["b"] - v["a1"]) * softsign(-v["k1"] * x + v["m1"]) + 0.5 * (v["b"] + v["a1"])
        if x > v["x_e"]:
            return 0.5 * (v["b"] - v["a2"]) * softsign(-v["k2"] * x + v["m2"]) + 0.5 * (v["b"] + v["a2"])
        return v["b"]

    def sample(self, z_ref: float, z: float) -> float:
        v, n = self.v, len(self.e)
        if z_ref != self.ref_now:
            self.ref_before, self.ref_now, self.have_event, self.n_c = self.ref_now, z_ref, True, n
        e = self.ref_now - z
        self.e.append(e)
        dz = abs(self.ref_now - self.ref_before)
        idx = 0
        if v["mode"] == 1:
            scale = v["K_s"]
        else:
            e_tau = self.e[n - self.n_tau] if n >= self.n_tau else 0.0
            r = abs(abs(e) - abs(e_tau)) / dz if dz > 0 else 0.0
            above = r > v["r_min"]
            if above and not self.r_above and (not self.have_event or n - self.n_c > self.n_tau):
                self.have_event, self.n_c = True, n
            self.r_above = above
            k = n - self.n_c
            pwm = math.fmod(k * v["h"], v["T_PWM"]) < v["D_PWM"] / 100.0 * v["T_PWM"]
            idx = (0 if pwm else 1) if self.have_event and k <= self.n_tau else 2
            scale = self.scale_factor(abs(e) / dz if dz > 0 else 0.0)
            if v["scale_tau"] > 0:
                self.rc_lag += (1.0 - math.exp(-v["h"] / v["scale_tau"])) * (scale - self.rc_lag)
                scale = self.rc_lag
        frac = self.d.sample(-z if v["fd_input"] == 1 else e, idx)
        return scale * fuzzy_output((frac + v["k"] * e) / self.k_norm / v["d_range"])


def orders(v: dict) -> tuple[float, ...]:
    return (v["alpha_siflc"],) if v["mode"] == 1 else (v["alpha1"], v["alpha2"], v["alpha3"])


class PlantFMU:
    """The plant FMU (FMI 2.0) through fmpy, its inputs set and outputs read by value reference."""

    def __init__(self, fmu_dir=DEFAULT_OUT):
        path = fmu_path(PLANT.model_identifier, fmu_dir, 2)
        self._tmp = tempfile.TemporaryDirectory(prefix="vdsiflc-loop-model-")
        unzipped = extract(str(path), self._tmp.name)
        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="plant")
        self.fmu.instantiate()

    def start(self, values: dict, t0: float) -> None:
        self.fmu.reset()
        set_value = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean}
        for name, value in values.items():
            var = self.vars[name]
            set_value[var.type]([var.valueReference], [value])
        self.fmu.setupExperiment(startTime=t0)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()
        self._tmp.cleanup()


def run_loop(plant: PlantFMU, scenario, mission: dict, params: dict, derivative=None,
             h: float = 0.01) -> dict:
    """The loop on `scenario` with the controller parameters `params` (controller names bare,
    plant ones 'plant.name'), the mission's signals `mission` ({'time', 'mission.z_ref',
    'mission.strong'} of an FMU run at step h) and derivative(orders, h) -> the derivative
    (default: the FMU's Grunwald-Letnikov). Returns arrays as DepthLoop.run names them."""
    starts = scenario_start_values(scenario, params)
    v = {var.name: var.start for var in CONTROLLER.variables if var.causality == "parameter"}
    v.update({k.partition(".")[2]: x for k, x in starts.items() if k.startswith("controller.")})
    v["h"] = h
    make = derivative or (lambda o, step: GrunwaldLetnikov(o, step, v["memory"], scenario.stop_time))
    ctrl = Controller(v, make(orders(v), h))
    plant.start({k.partition(".")[2]: x for k, x in starts.items() if k.startswith("plant.")}, 0.0)
    f = plant.fmu
    vr_in = (ctypes.c_uint * 2)(plant.vars["u"].valueReference, plant.vars["strong"].valueReference)
    vr_out = (ctypes.c_uint * 3)(*(plant.vars[o].valueReference for o in PLANT_OUT))
    vals_out = (ctypes.c_double * 3)()
    # Python floats, not numpy scalars, for the controller's arithmetic: the same doubles, faster
    z_ref, strong = mission["mission.z_ref"].tolist(), mission["mission.strong"].tolist()
    f.enterInitializationMode()
    # initialisation: the controller's preview of sample 0 (at the start depth) reaches the plant
    preview = Controller(v, make(orders(v), h)).sample(z_ref[0], scenario.z_initial)
    f.setReal([vr_in[0], vr_in[1]], [preview, strong[0]])
    f.exitInitializationMode()
    f.fmi2GetReal(f.component, vr_out, 3, vals_out)
    out = dict(zip(("plant.z", "plant.q", "plant.theta", "controller.u"),
                   map(np.array, _closed_loop(f, ctrl, (vr_in, vr_out, vals_out), z_ref, strong, h, preview)),
                   strict=True))
    return {"time": mission["time"], **{k: mission[k] for k in ("mission.z_ref", "mission.strong")}, **out}


def _closed_loop(f: FMU2Slave, ctrl: Controller, refs: tuple, z_ref: list, strong: list, h: float,
                 preview: float) -> tuple[list, list, list, list]:
    """The loop's steps after initialisation, the controller then the plant: z, q, theta and u at
    every communication point. The plant's FMI functions are called as fmpy loaded them, without
    its wrapper per call (the same C calls; a status above fmi2Warning stops the loop)."""
    vr_in, vr_out, vals_out = refs
    vals_in = (ctypes.c_double * 2)()
    set_real, do_step, get_real = f.dll.fmi2SetReal, f.dll.fmi2DoStep, f.dll.fmi2GetReal
    c = f.component
    z, q, theta = vals_out
    zs, qs, thetas, us = [z], [q], [theta], [preview]
    for i in range(len(z_ref) - 1):
        u = ctrl.sample(z_ref[i], z)
        vals_in[0], vals_in[1] = u, strong[i]
        if (set_real(c, vr_in, 2, vals_in) > FMI2_WARNING or do_step(c, i * h, h, 1) > FMI2_WARNING
                or get_real(c, vr_out, 3, vals_out) > FMI2_WARNING):
            raise Refusal(f"the plant FMU failed in the step from t = {i * h:g} s")
        z, q, theta = vals_out
        zs.append(z)
        qs.append(q)
        thetas.append(theta)
        us.append(u)
    return zs, qs, thetas, us
