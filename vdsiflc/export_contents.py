"""What the export holds, computed: the depth loop as an SSP system for a scenario and
a parameter set (FMI 2.0 FMUs, every start value bound). `vdsiflc export` writes it, beside the
cross-check experiment each FMU carries (vdsiflc.fmu_attachments)."""

from __future__ import annotations

from pathlib import Path

from cosim.system import Experiment, System
from vdsiflc.depth_loop import depth_loop_system, scenario_start_values
from vdsiflc.fmu_attachments import STEP  # the exported system's step: the controller's sample period
from vdsiflc.product_fmus import DEFAULT_OUT
from vdsiflc.scenario import Scenario

SSP_NAME = "uuv_depth_loop.ssp"  # SSP 1.0 with the FMI 2.0 FMUs: what libcosim reads
SSP2_NAME = "uuv_depth_loop_fmi3.ssp"  # SSP 2.0 with the FMI 3.0 FMUs
# SSP 2.0 with the FMI 3.0 FMUs in SSP 1.0's type names (Real, Integer), which the 2.0 schema keeps:
# the FMI 3.0 loop that OMSimulator runs (it reads no Float64 or Int32)
SSP2_COMPAT_NAME = "uuv_depth_loop_fmi3_compat.ssp"
LOOP_FMUS = {2: "uuv_depth_loop.fmu", 3: "uuv_depth_loop_fmi3.fmu"}  # the loop as one FMU (vdsiflc.loop_fmu)
FMPY_SCRIPT = "run_with_fmpy.py"  # models/export/ -> the export's root: the archive in fmpy, bit for bit
ACCEPTANCE_PLAN = "uuv_depth_acceptance.toml"  # models/ -> the export's root (cosim verify; docs/acceptance.md)
CAMPAIGN_PLAN = "uuv_depth_campaign.toml"  # models/ -> the export's root: the random-sea campaign (cosim verify)
FALSIFY_PLAN = "uuv_depth_falsify.toml"  # models/ -> the export's root: the depth envelope's search (cosim falsify)


def exported_system(scenario: Scenario, parameters: dict, fmu_dir: Path = DEFAULT_OUT, fmi_version: int = 2) -> System:
    """The depth loop of models/uuv_depth_loop.ssd (its FMUs in FMI `fmi_version`) with the
    scenario's and the parameter set's start values bound to its components."""
    system = depth_loop_system(fmu_dir, fmi_version)  # the .ssd binds no start values: all of them come below
    for key, value in scenario_start_values(scenario, parameters).items():
        comp, _, var = key.partition(".")
        system.components[comp].start_values[var] = value
    system.experiment = Experiment(0.0, scenario.stop_time, STEP)
    return system
