"""What the supplier handoff holds, computed: the depth loop as an SSP system for a scenario and
a parameter set (FMI 2.0 FMUs, every start value bound), and one cross-check experiment per FMU
whose inputs come from a closed-loop run of the three. `vdsiflc export` writes them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.simulation import Simulation
from cosim.system import Experiment, System
from vdsiflc.declarations import ALL
from vdsiflc.depth_loop import depth_loop_system, scenario_start_values
from vdsiflc.fmu import cross_check
from vdsiflc.fmus import DEFAULT_OUT
from vdsiflc.scenario import Scenario

SSP_NAME = "uuv_depth_loop.ssp"
ACCEPTANCE_PLAN = "uuv_depth_acceptance.toml"  # models/ -> the export's root (cosim verify; docs/acceptance.md)
STEP = 0.01  # the communication step of the exported system: the controller's sample period
CHECK_STOP = 30.0  # cross-check runs of the controller and the plant (their _ref.csv stay under 1 MB)
MISSION_STEP = 0.1  # the mission source's cross-check step over the whole paper mission
GATE_WINDOW = (10.0, 20.0)  # internal-wave gate of the plant's cross-check inputs


def handoff_system(scenario: Scenario, parameters: dict, fmu_dir: Path = DEFAULT_OUT) -> System:
    """The depth loop of models/uuv_depth_loop.ssd (FMI 2.0 FMUs) with the scenario's and the
    parameter set's start values bound to its components."""
    system = depth_loop_system(fmu_dir, 2)  # the .ssd binds no start values: all of them come below
    for key, value in scenario_start_values(scenario, parameters).items():
        comp, _, var = key.partition(".")
        system.components[comp].start_values[var] = value
    system.experiment = Experiment(0.0, scenario.stop_time, STEP)
    return system


def cross_check_cases(fmu_dir: Path = DEFAULT_OUT) -> list[cross_check.Case]:
    """One experiment per FMU, with the FMUs' default start values. The controller's and the
    plant's inputs come from the closed loop of the three FMUs at their defaults (Pareto
    solution 1 on the paper mission, sea seed 1), first CHECK_STOP seconds, Gauss-Seidel."""
    system = depth_loop_system(fmu_dir, 2)  # the .ssd binds no start values: the FMUs' defaults
    record = ["mission.z_ref", "plant.z", "controller.u"]
    with Simulation(system, STEP, record=record) as sim:
        loop = sim.run(CHECK_STOP)
    t = loop["time"]
    controller_in = np.zeros(len(t), dtype=[("time", "f8"), ("z_ref", "f8"), ("z", "f8")])
    controller_in["time"], controller_in["z_ref"], controller_in["z"] = t, loop["mission.z_ref"], loop["plant.z"]
    # the plant steps after the controller: over [t_i, t_i + h] it holds the command of row i + 1
    u = np.append(loop["controller.u"][1:], loop["controller.u"][-1])
    a, b = GATE_WINDOW
    ia, ib = int(np.searchsorted(t, a)), int(np.searchsorted(t, b))
    # a step of the gate is two rows with one time (0 then 1 at a, 1 then 0 at b)
    times = np.concatenate([t[:ia + 1], t[ia:ib + 1], t[ib:]])
    plant_in = np.zeros(len(times), dtype=[("time", "f8"), ("u", "f8"), ("strong", "f8")])
    plant_in["time"] = times
    plant_in["u"] = np.concatenate([u[:ia + 1], u[ia:ib + 1], u[ib:]])
    plant_in["strong"] = np.concatenate([np.zeros(ia + 1), np.ones(ib - ia + 1), np.zeros(len(t) - ib)])
    mission = ALL["vdsiflc_mission"]
    return [
        cross_check.Case("vdsiflc_controller", CHECK_STOP, STEP, controller_in,
                         "The inputs are the depth reference and the depth of a closed-loop run of the three FMUs at "
                         "their defaults; the outputs are then those of that run."),
        cross_check.Case("vdsiflc_plant", CHECK_STOP, STEP, plant_in,
                         "u is the command of a closed-loop run of the three FMUs at their defaults, held over each "
                         f"step; the internal-wave gate strong is 1 from {a:g} s to {b:g} s (steps: two rows with one "
                         "time)."),
        cross_check.Case("vdsiflc_mission", mission.default_stop, MISSION_STEP, None,
                         "The paper mission: every reference step and internal-wave window of the defaults."),
    ]
