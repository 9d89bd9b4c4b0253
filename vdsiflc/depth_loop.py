"""The UUV depth loop (models/uuv_depth_loop.ssd) run through cosim on a scenario.

`DepthLoop` keeps one `cosim.Simulation` (instances made once) and runs it with per-run start
values: the controller's parameters and the scenario's mission breakpoints and plant values
(`scenario_start_values`). The communication step
is the master's choice; the controller keeps its own sample period `h` (default 0.01 s) and
takes every sample due within a step (docs/fmus.md). Each FMU can be run as FMI 2.0 (the
default) or FMI 3.0: the same model, the same numbers.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

from cosim.algorithm import GAUSS_SEIDEL
from cosim.base.refusal import Refusal
from cosim.simulation import NATIVE, Simulation
from cosim.ssp import read_ssd, read_ssv
from cosim.system import Component, System, SystemDescriptionError, checked_value, value_from_text
from vdsiflc.declarations import CONTROLLER, MISSION, PLANT
from vdsiflc.fmu.builder import DEFAULT_OUT, fmu_path
from vdsiflc.paper import pareto_solution
from vdsiflc.paths import MODELS
from vdsiflc.scenario import START_DEPTH, Scenario

SSD = MODELS / "uuv_depth_loop.ssd"
COMPONENTS = {"controller": CONTROLLER, "plant": PLANT, "mission": MISSION}  # the .ssd's components
RECORD = ["mission.z_ref", "mission.strong", "plant.z", "plant.w", "plant.q", "plant.theta", "plant.d",
          "controller.u", "controller.alpha", "controller.scale"]


FmiVersions = int | dict[str, int]  # one FMI version for every FMU, or {"controller": 3, "plant": 2, ...}


def depth_loop_system(fmu_dir: Path = DEFAULT_OUT, fmi_version: FmiVersions = 2) -> System:
    """The system of models/uuv_depth_loop.ssd with each component's FMU in the FMI version
    asked for, as built in fmu_dir (vdsiflc.product_fmus.build_all builds them; the commands do)."""
    system = read_ssd(SSD, fmu_dir=fmu_dir)
    versions = fmi_version if isinstance(fmi_version, dict) else dict.fromkeys(system.components, fmi_version)
    unknown = sorted(set(versions) - set(system.components))
    if unknown:
        raise Refusal(f"fmi_version names {unknown}, but the depth loop's components are "
                         f"{sorted(system.components)}")
    for name, comp in list(system.components.items()):
        version = versions.get(name, 2)
        fmu = fmu_path(Path(comp.fmu).stem, fmu_dir, version)
        if not fmu.is_file():
            raise Refusal(f"{fmu} is not built: vdsiflc build (or vdsiflc.build_all(fmi_version={version})) "
                                    "builds the FMUs")
        system.components[name] = Component(name, fmu, comp.start_values)
    system.order = ["controller", "plant", "mission"]  # the file's order (docs/fmus.md, Timing)
    return system


# the start depth is the scenario's z_initial, which sets both (vdsiflc.scenario)
_START_DEPTH = {"controller.z_initial", f"plant.{START_DEPTH}"}


def declared_parameter(key: str, where: str):
    """(qualified key, declared Variable) of 'name' (the controller's), 'controller.name',
    'plant.name' or 'mission.name'; ValueError naming `where` and why if that is not a
    parameter --set and parameter files may set (docs/scenarios.md)."""
    comp, sep, name = key.partition(".")
    if not sep or comp not in COMPONENTS:
        comp, name = "controller", key
    decl = COMPONENTS[comp]
    if f"{comp}.{name}" in _START_DEPTH:
        raise Refusal(f"{where}: {comp}.{name} is the start depth, which the scenario's z_initial sets for the "
                         "controller and the plant together (docs/scenarios.md)")
    params = [v.name for v in decl.variables if v.causality == "parameter"]
    if name not in params:
        other = next((v for v in decl.variables if v.name == name), None)
        if other is not None:
            article = "an" if other.causality[0] in "aeiou" else "a"
            raise Refusal(f"{where}: {comp}.{name} is {article} {other.causality} of the {comp} FMU, not a "
                             "parameter: only parameters take start values here")
        near = difflib.get_close_matches(name, params, n=3)
        raise Refusal(f"{where}: {comp} has no variable {name!r}" +
                         (f" (did you mean {', '.join(near)}?)" if near else f" (its parameters: {', '.join(params)})"))
    return (name if comp == "controller" else f"{comp}.{name}"), decl.variable(name)


def parameter_values(files: Sequence[str | Path] = (), sets: Sequence[str] = ()) -> dict:
    """Start values from .ssv files and name=value strings, in order (a later one wins), each
    checked against the FMUs' declarations (name, type, range) with its source named. A bare
    name is a controller parameter ('controller.name' is the same: the prefix is dropped);
    'plant.name' and 'mission.name' say which FMU. A name given twice in --set is refused, and
    numbers are read by cosim.base.number_text' grammar (no 1_5, no other scripts' digits)."""
    values: dict = {}
    for f in files:
        try:
            held = read_ssv(f)
        except SystemDescriptionError as exc:
            raise Refusal("--params " + "; ".join(exc.problems)) from None
        for k, value in held.items():
            key, v = declared_parameter(k, f"--params {f}: parameter {k}")
            values[key] = checked_value(v.type, v.min, v.max, value, f"--params {f}: parameter {k}")
    given: dict[str, str] = {}
    for item in sets:
        name, sep, text = item.partition("=")
        if not sep:
            raise Refusal(f"--set {item!r}: expected name=value")
        key, v = declared_parameter(name.strip(), f"--set {item}")
        if key in given:
            raise Refusal(f"--set {key} is given twice ({given[key]}, {item}): give each name once")
        given[key] = item
        values[key] = value_from_text(v.type, v.min, v.max, text, f"--set {name.strip()}")
    return values


def default_parameters() -> dict:
    """The controller's parameter set of record, Pareto solution 1 (models/paper/tables.toml),
    written out: the controller FMU's defaults, for files that state what they run. A run
    needs none of it (DepthLoop.run(scenario) runs the defaults)."""
    return pareto_solution(1)


def qualified(values: dict) -> dict:
    """{'k': 1} -> {'controller.k': 1}; names with a component prefix stay as they are."""
    return {k if k.startswith(("controller.", "plant.", "mission.")) else f"controller.{k}": v
            for k, v in values.items()}


class ParameterRuleError(Refusal):
    """Start values that break a declared rule between parameters (vdsiflc.fmu.rules.Rule)."""


@lru_cache(maxsize=256)
def _broken_rules(comp: str, values: tuple) -> tuple[str, ...]:
    """COMPONENTS[comp].broken_rules, remembered: a tuning run checks the same mission and plant
    values for every candidate (the mission's array rules alone took 0.07 ms a run)."""
    return tuple(COMPONENTS[comp].broken_rules(dict(values)))


def scenario_start_values(scenario: Scenario, parameters: dict | None = None, plant: dict | None = None) -> dict:
    """'component.name' -> value: the scenario's mission, plant and start depth, then the plant
    values and the controller parameters given; ParameterRuleError if the values, over the
    FMUs' declared starts, break a rule between parameters that an FMU would refuse."""
    values = {"controller.z_initial": scenario.z_initial,
              **{f"mission.{k}": v for k, v in scenario.mission_start_values().items()},
              **{f"plant.{k}": v for k, v in scenario.plant_start_values().items()},
              **{f"plant.{k}": v for k, v in (plant or {}).items()},
              **qualified(parameters or {})}
    mine: dict[str, list] = {comp: [] for comp in COMPONENTS}  # every key has a component's prefix (qualified)
    for key, value in values.items():
        comp, _, name = key.partition(".")
        mine[comp].append((name, value))
    broken = []
    for comp, pairs in mine.items():
        try:
            found = _broken_rules(comp, tuple(pairs))
        except TypeError:  # a value that cannot be a cache key (a list): checked afresh
            found = tuple(COMPONENTS[comp].broken_rules(dict(pairs)))
        broken += [f"{comp}: {why}" for why in found]
    if broken:
        raise ParameterRuleError("the parameters break a rule the FMUs enforce:\n  " + "\n  ".join(broken))
    return values


class DepthLoop:
    def __init__(self, step: float = 0.01, record: list[str] = RECORD, record_every: int = 1,
                 method: str = GAUSS_SEIDEL, fmu_dir: Path = DEFAULT_OUT, fmi_version: FmiVersions = 2,
                 kernel: str = NATIVE):
        self.step = step
        self.sim = Simulation(depth_loop_system(fmu_dir, fmi_version), step, method=method, record=record,
                              record_every=record_every, kernel=kernel)

    def run(self, scenario: Scenario, parameters: dict | None = None, plant: dict | None = None, progress=None,
            columns: bool = False):
        """The scenario's run: a structured array, or with columns {name: array} (Simulation.run)."""
        values = scenario_start_values(scenario, parameters, plant)
        if columns:
            return self.sim.run(scenario.stop_time, start_values=values, progress=progress, columns=True)
        return self.sim.run(scenario.stop_time, start_values=values, progress=progress)

    def close(self) -> None:
        self.sim.close()

    def __enter__(self) -> DepthLoop:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
