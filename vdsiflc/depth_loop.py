"""The UUV depth loop (models/uuv_depth_loop.ssd) run through cosim on a scenario.

`DepthLoop` keeps one `cosim.Simulation` (instances made once) and runs it with per-run start
values: the controller's parameters and the scenario's plant values. The communication step
is the master's choice; the controller keeps its own sample period `h` (default 0.01 s) and
takes every sample due within a step (docs/fmus.md).
"""

from __future__ import annotations

from pathlib import Path

from cosim.master import GAUSS_SEIDEL, Simulation
from cosim.ssp import read_ssd, read_ssv
from cosim.system import System
from vdsiflc.builder import DEFAULT_OUT, build_all
from vdsiflc.scenario import MODELS, Scenario

SSD = MODELS / "uuv_depth_loop.ssd"
PARAMETERS = MODELS / "parameters"
RECORD = ["z_ref", "strong", "plant.z", "plant.w", "plant.q", "plant.theta", "plant.d",
          "controller.u", "controller.alpha", "controller.scale"]


def depth_loop_system(fmu_dir: Path = DEFAULT_OUT) -> System:
    build_all(fmu_dir)
    system = read_ssd(SSD, fmu_dir=fmu_dir)
    system.order = ["controller", "plant"]  # controller first: zero delay (README, Timing)
    return system


def parameter_values(files: list[str | Path] = (), sets: list[str] = ()) -> dict:
    """Start values from .ssv files and name=value strings, in order. A bare name is a
    controller parameter; 'plant.name' or 'controller.name' says which FMU."""
    values: dict = {}
    for f in files:
        values.update(read_ssv(f))
    for item in sets:
        name, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected name=value")
        text = text.strip()
        values[name.strip()] = (text.lower() == "true" if text.lower() in ("true", "false")
                                else int(text) if text.lstrip("+-").isdigit() else float(text))
    return values


def default_parameters() -> dict:
    """The controller's parameter set of record: Pareto solution 1 (models/parameters/)."""
    return parameter_values([PARAMETERS / "pareto1_vdsiflc.ssv"])


def qualified(values: dict) -> dict:
    """{'k': 1} -> {'controller.k': 1}; names with a component prefix stay as they are."""
    return {k if k.startswith(("controller.", "plant.")) else f"controller.{k}": v for k, v in values.items()}


class DepthLoop:
    def __init__(self, step: float = 0.01, record: list[str] = RECORD, record_every: int = 1,
                 method: str = GAUSS_SEIDEL, fmu_dir: Path = DEFAULT_OUT):
        self.step = step
        self.sim = Simulation(depth_loop_system(fmu_dir), step, method=method, record=record,
                              record_every=record_every)

    def run(self, scenario: Scenario, parameters: dict | None = None, plant: dict | None = None, progress=None):
        values = {"controller.z_initial": scenario.z_initial,
                  **{f"plant.{k}": v for k, v in scenario.plant_start_values().items()},
                  **{f"plant.{k}": v for k, v in (plant or {}).items()},
                  **qualified(parameters or {})}
        return self.sim.run(scenario.stop_time, inputs=scenario.inputs, start_values=values, progress=progress)

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> "DepthLoop":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
