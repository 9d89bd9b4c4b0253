"""The step loop of a run, twice: the compiled kernel (cosim/_kernel.c, the default) and the
Python reference it must equal call for call, bit for bit and error for error (itself tuned:
locals bound once, ctypes arrays over the frame, so that a test over a mission stays short).

Both walk the same StepSpecs (cosim.plan) over the same frame, in stretches
(`stretches`) that start at every input event and are planned to last about STRETCH_SECONDS:
Ctrl-C is seen and progress reported at least that often however slow a step is, and the
results do not depend on where stretches end.
"""

from __future__ import annotations

import ctypes
import time

import numpy as np

from cosim import kernel as native
from cosim.errors import CosimError, Errc

STRETCH_SECONDS = 0.05
_MAX_STRETCH = 1_000_000


def stretches(n_steps: int, events: dict, progress):
    """(i, end): the run's steps in stretches that start at every input event; the input events
    of step i are written before its stretch runs, progress(end / n_steps) is called after it."""
    event_steps = iter(sorted(e for e in events if e > 0))
    next_event = next(event_steps, n_steps)
    i, length = 0, 1  # the first step alone: its time sizes the next stretch (a step may take seconds)
    while i < n_steps:
        while next_event <= i:
            next_event = next(event_steps, n_steps)
        end = min(n_steps, i + length, next_event)
        for buf, slot, value in events.get(i, ()):
            buf[slot] = value
        started = time.perf_counter()
        yield i, end
        per_step = (time.perf_counter() - started) / (end - i)
        length = max(1, min(_MAX_STRETCH, int(STRETCH_SECONDS / per_step) if per_step > 0 else 2 * length))
        if progress:
            progress(end / n_steps)
        i = end


def kernel_components(specs: list) -> tuple[ctypes.Array, list]:
    """The compiled kernel's view of the specs (a cosim.kernel.Component per component, in
    stepping order) and the arrays it points into, which must live as long as it. Nothing in it
    belongs to one run (the frame and the times are the Plan's): specs reused run after run
    (Simulation's runs without faults) reuse it too."""
    keep = []

    def array(ctype, values):
        a = (ctype * max(1, len(values)))(*values)
        keep.append(a)
        return a

    comps = (native.Component * len(specs))()
    for c, sp in zip(comps, specs, strict=True):
        sp.slave.kernel_entry(c)
        c.n_in, c.in_vr, c.in_buf = sp.n_in, ctypes.cast(sp.in_vr, native.P_U32), sp.buf
        c.n_feeds = len(sp.feeds)
        c.feed_slot = array(ctypes.c_int64, [f[0] for f in sp.feeds])
        c.feed_col = array(ctypes.c_int64, [f[1] for f in sp.feeds])
        c.feed_fresh = array(ctypes.c_int64, [int(f[2]) for f in sp.feeds])
        c.feed_check = array(ctypes.c_int64, [int(f[3]) for f in sp.feeds])
        c.n_out, c.out_vr, c.col0 = sp.n_out, ctypes.cast(sp.out_vr, native.P_U32), sp.col0
        c.n_faults = len(sp.faults)
        if sp.faults:
            c.faults = ctypes.cast(sp.fault_array, ctypes.POINTER(native.Fault))
    return comps, keep


class Loop:
    """One run's stepping: the specs in stepping order, the frame and its scratch rows, the
    communication points `times`, the step h, the recording interval, the finite check; `inputs`
    names each component's input slots (cosim.plan.Plan.inputs) for the errors."""

    def __init__(self, specs: list, frame: np.ndarray, scratch: tuple[int, int], times: np.ndarray, h: float,
                 every: int, check_finite: bool, inputs: dict, components: tuple | None = None):
        self.specs, self.frame, self.scratch, self.times, self.h = specs, frame, scratch, times, h
        self.every, self.check_finite, self.inputs = every, check_finite, inputs
        self.components = components  # kernel_components(specs), made once for specs that runs reuse

    def nonfinite(self, slave, slot: int, value: float, t: float):
        port = ".".join(self.inputs[slave.name][slot])
        return slave.nonfinite(port, value, t)

    @staticmethod
    def nonfinite_output(slave, fault, value: float, t: float) -> CosimError:
        """The output of `slave` that a fault follows is not finite: what would have crossed the
        connection without the fault, refused as a connection refuses it."""
        return CosimError(f"{slave.name}: non-finite value {value} reaches the fault on {fault.fault.variable} at "
                          f"t = {t:.17g}", slave.name, None, t, slave.log_lines(), Errc.NONFINITE,
                          fault.fault.variable)

    def python(self, n_steps: int, events: dict, progress) -> None:
        """The reference loop: the FMI functions through ctypes, one call at a time."""
        frame = self.frame
        frame_ct = (ctypes.c_double * frame.size).from_buffer(frame)
        base, ncols, h, every, scratch = frame.ctypes.data, frame.shape[1], self.h, self.every, self.scratch
        t_c, h_c = ctypes.c_double(self.times[0]), ctypes.c_double(h)
        plan = []
        for sp in self.specs:
            s, dll = sp.slave, sp.slave.fmu.dll
            out_ptr = ctypes.c_void_p()
            set_args, step_args, get_args, terminate = s.python_calls(sp, t_c, h_c, out_ptr)
            plan.append((s, dll[s.fn("set")] if sp.n_in else None, set_args, sp.buf, dll[s.fn("step")], step_args,
                         terminate, dll[s.fn("get")] if sp.n_out else None, get_args, out_ptr, 8 * sp.col0, sp.feeds,
                         sp.faults))
        check = self.check_finite
        prev_row = 0
        time_list = self.times.tolist()  # Python floats: no numpy scalar per step
        row_bytes = 8 * ncols
        try:
            for i, end in stretches(n_steps, events, progress):
                while i < end:
                    t = time_list[i]
                    t_c.value = t
                    i += 1
                    row = i // every if i % every == 0 else (scratch[0] if prev_row != scratch[0] else scratch[1])
                    new_off, prev_off = row * ncols, prev_row * ncols
                    row_addr = base + row * row_bytes
                    for (s, fset, set_args, buf, fstep, step_args, terminate, fget, get_args, out_ptr, col0,
                         feeds, faults) in plan:
                        for slot, col, fresh, feed_check in feeds:
                            v = frame_ct[(new_off if fresh else prev_off) + col]
                            if check and feed_check and v - v != 0.0:  # NaN and inf, not 0: the cheapest test
                                raise self.nonfinite(s, slot, v, t)
                            buf[slot] = v
                        if fset and (st := fset(*set_args)) > 1:
                            raise s.failure(s.fn("set"), t, st)
                        if (st := fstep(*step_args)) > 1:
                            raise s.failure(s.fn("step"), t, st)
                        if terminate is not None and terminate.value:
                            raise s.terminated(t)
                        if fget:
                            out_ptr.value = row_addr + col0
                            if (st := fget(*get_args)) > 1:
                                raise s.failure(s.fn("get"), t + h, st)
                        for fault in faults:
                            clean = frame_ct[new_off + fault.c.source_col]
                            if check and fault.check and clean - clean != 0.0:
                                raise self.nonfinite_output(s, fault, clean, t + h)
                            frame_ct[new_off + fault.c.col] = fault.deliver(i, clean)
                    prev_row = row
        except CosimError as exc:
            exc.points = i  # the communication points 0 .. i - 1 are complete
            raise
        finally:
            del frame_ct  # release the export of frame's buffer

    def native(self, n_steps: int, events: dict, progress) -> None:
        """The same loop in the compiled kernel, called once per stretch; its failures raised as
        the Python loop raises them."""
        run = native.load()
        comps, keep = self.components or kernel_components(self.specs)  # keep: alive for the run
        # the frame and the times are alive for the run (self's): the plan holds their addresses
        plan = native.Plan(len(self.specs), comps, self.frame.ctypes.data, self.frame.shape[1], self.scratch[0],
                           self.scratch[1], self.times.ctypes.data, self.h, self.every, int(self.check_finite))
        state = native.State(0, 0)
        for i, end in stretches(n_steps, events, progress):
            state.i = i
            if run(ctypes.byref(plan), ctypes.byref(state), end) != native.OK:
                error = self._kernel_failure(self.specs[state.component], state)
                error.points = state.i + 1  # the communication points 0 .. state.i are complete
                raise error

    def _kernel_failure(self, spec, state):
        slave, t = spec.slave, state.time
        if state.what == native.FAULT:
            return self.nonfinite_output(slave, spec.faults[state.slot], state.value, t + self.h)
        if state.what == native.CONNECTION:
            return self.nonfinite(slave, state.slot, state.value, t)
        if state.what == native.TERMINATE:
            return slave.terminated(t)
        role = native.ROLES[state.what]
        return slave.failure(slave.fn(role), t + self.h if role == "get" else t, state.status)
