"""What a run keeps of what it computes: the recorder.

The frame of cosim.plan holds every output a run gets; the recorder decides which rows persist
(every `every`-th communication point, the others written into two scratch rows) and which
columns and system inputs make the result, a numpy structured array with a time column. What
each fault delivers is kept beside the FMUs' own values, as 'delivered:component.variable'."""

from __future__ import annotations

import numpy as np

from cosim.plan import Plan
from cosim.system import Port
from cosim.timeline import Timeline


class Recorder:
    def __init__(self, plan: Plan, record: list[Port], record_inputs: list[str], every: int = 1):
        self.plan, self.record, self.record_inputs, self.every = plan, record, record_inputs, every

    @property
    def names(self) -> list[str]:
        return [*self.record_inputs, *(f"{c}.{v}" for c, v in self.record),
                *(delivered_name(port) for port in self.plan.delivered)]

    def rows(self, n_steps: int) -> int:
        return n_steps // self.every + 1

    def frame(self, n_steps: int) -> tuple[np.ndarray, tuple[int, int]]:
        """The frame of a run of n_steps and its two scratch rows (the last two), not zeroed (a
        tuning run's took 10-17 us to clear): every cell a run reads or returns is written first,
        row 0 by the initialisation, each later row by the step that ends there (its gets, then its
        faults), and a result holds the complete rows only (result's points)."""
        n_rows = self.rows(n_steps)
        return np.empty((n_rows + 2, self.plan.ncols)), (n_rows, n_rows + 1)

    def memory_needed(self, n_steps: int) -> int:
        """Bytes a run of n_steps allocates: its frame, its time grid and the result it returns."""
        n_rows, n_names = self.rows(n_steps), len(self.record_inputs) + len(self.record) + len(self.plan.delivered)
        return 8 * ((n_rows + 2) * self.plan.ncols + (n_steps + 1) + n_rows * (1 + n_names))

    def result(self, frame: np.ndarray, times: np.ndarray, inputs: dict[str, Timeline],
               points: int | None = None) -> np.ndarray:
        """The result of a run; points: how many communication points are complete when the run
        stopped early (its rows up to there), None when it ran to the end."""
        n_rows = len(frame) - 2 if points is None else (points + self.every - 1) // self.every
        rows, times = frame[:n_rows], times[::self.every][:n_rows]
        # every column is written below: no need to zero them first
        result = np.empty(n_rows, dtype=[("time", "f8")] + [(n, "f8") for n in self.names])
        result["time"] = times
        for name in self.record_inputs:
            result[name] = inputs[name].sample(times)
        for port in self.record:
            result[".".join(port)] = rows[:, self.plan.column[port]]
        for port, col in self.plan.delivered.items():
            result[delivered_name(port)] = rows[:, col]
        return result

    def columns(self, frame: np.ndarray, times: np.ndarray, inputs: dict[str, Timeline]) -> dict[str, np.ndarray]:
        """The result of a complete run as {column name: array}, the recorded variables as views
        into the frame (no copy: what a caller that reads a few columns once, such as a tuning
        evaluation, would otherwise pay for the structured array, 3 % of its run). The same names
        and values as result()'s fields; the time column a copy (the times may be shared by runs,
        cosim.simulation.Simulation._times_of: each run's arrays are its own)."""
        rows, times = frame[:len(frame) - 2], times[::self.every][:len(frame) - 2].copy()
        out = {"time": times, **{name: inputs[name].sample(times) for name in self.record_inputs}}
        out.update({".".join(port): rows[:, self.plan.column[port]] for port in self.record})
        out.update({delivered_name(port): rows[:, col] for port, col in self.plan.delivered.items()})
        return out


def delivered_name(port: Port) -> str:
    """The result column of what a fault on port delivers."""
    return "delivered:" + ".".join(port)
