"""Mission scenarios (models/scenarios/*.toml; the format: docs/scenarios.md): the reference
profile, the internal-wave windows, the sea's seed, the start depth and plant start values.
A scenario is start values of the three FMUs: the mission FMU's breakpoints
(`mission_start_values`), the plant's seed, start depth x0[4] and [plant] table
(`plant_start_values`), and the controller's z_initial (the depth before the first
reference), which is the same start depth."""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path

from cosim.base.number_text import format_number
from cosim.base.refusal import Refusal
from cosim.base.toml_input import check_keys, check_tables, read_toml
from cosim.system import checked_value
from cosim.timeline import Timeline
from vdsiflc.declarations.mission import CAPACITY
from vdsiflc.declarations.plant import PLANT
from vdsiflc.paths import MODELS

SCENARIOS = MODELS / "scenarios"


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    stop_time: float
    seed: int
    times: tuple[float, ...]
    depths: tuple[float, ...]
    windows: tuple[tuple[float, float], ...]
    plant: dict = field(default_factory=dict)
    z_initial: float = 0.0

    def __post_init__(self) -> None:
        if len(self.times) != len(self.depths) or not self.times:
            raise Refusal(f"scenario {self.name}: reference times and depths must pair up")
        if not self.stop_time > 0:
            raise Refusal(f"scenario {self.name}: stop_time = {format_number(self.stop_time)} must be positive")
        if self.times[0] < 0:
            raise Refusal(f"scenario {self.name}: [reference] times[0] = {format_number(self.times[0])}: the "
                             "mission starts at 0 s, so a reference time is at least 0")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)) or self.times[-1] >= self.stop_time:
            raise Refusal(f"scenario {self.name}: reference times must increase and end before stop_time")
        for a, b in self.windows:
            window = f"internal-wave window [{format_number(a)}, {format_number(b)}]"
            if not b > a:
                raise Refusal(f"scenario {self.name}: {window}: its end must be after its start")
            if not (0 <= a and b <= self.stop_time):
                raise Refusal(f"scenario {self.name}: {window} is outside the mission [0, "
                                 f"{format_number(self.stop_time)}] s")
        if any(before[1] > after[0] for before, after in zip(self.windows, self.windows[1:], strict=False)):
            raise Refusal(f"scenario {self.name}: internal-wave windows must be in order and must not overlap")
        for what, n in (("reference breakpoints", len(self.times)), ("internal-wave windows", len(self.windows))):
            if n > CAPACITY:
                raise Refusal(f"scenario {self.name}: {n} {what}; the mission FMU holds at most {CAPACITY}")

    @property
    def reference(self) -> Timeline:
        """z_ref as a master's signal (what the mission FMU outputs; for tests and benchmarks
        that drive the FMUs without it)."""
        return Timeline(self.times, self.depths)

    @property
    def strong(self) -> Timeline:
        times, values = [0.0], [0.0]
        for a, b in self.windows:
            times += [a, b]
            values += [1.0, 0.0]
        return Timeline(tuple(times), tuple(values))

    def mission_start_values(self) -> dict:
        """The mission FMU's parameters for this scenario (entries beyond the counts are unused)."""
        values: dict = {"n_ref": len(self.times), "n_windows": len(self.windows)}
        for k, (t, z) in enumerate(zip(self.times, self.depths, strict=True), start=1):
            values[f"ref_time[{k}]"], values[f"ref_depth[{k}]"] = t, z
        for k, (a, b) in enumerate(self.windows, start=1):
            values[f"window_start[{k}]"], values[f"window_end[{k}]"] = a, b
        return values

    def plant_start_values(self) -> dict:
        """The sea's seed, the vehicle's start depth (z_initial) and the [plant] table."""
        return {"seed": self.seed, START_DEPTH: self.z_initial, **self.plant}


_TOP = {"name", "description", "stop_time", "seed", "z_initial", "reference", "internal_waves", "plant"}
START_DEPTH = "x0[4]"  # the plant's initial depth, x = (w, q, theta, z)
# plant parameters a scenario sets with its own keys, so that one value cannot be given twice
_SET_ELSEWHERE = {START_DEPTH: "the vehicle's start depth is the scenario's z_initial (which also sets the "
                               "controller's depth before the first reference)",
                  "seed": "the sea's seed is the scenario's top-level key seed"}
_TABLES = {"reference": {"times", "depths"}, "internal_waves": {"windows"}}


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise Refusal(f"{where} = {value!r}: not a finite number")
    return float(value)


def _numbers(value, where: str) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise Refusal(f"{where} = {value!r}: not a list of numbers")
    return tuple(_number(x, f"{where}[{i}]") for i, x in enumerate(value))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario by name (models/scenarios/NAME.toml) or by path, read strictly: an unknown key
    or table, a missing one, a value of the wrong type or a plant value outside the plant FMU's
    declaration is refused with the file and the key."""
    path = Path(name_or_path)
    if not path.suffix:
        path = SCENARIOS / f"{name_or_path}.toml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in SCENARIOS.glob("*.toml")))
        raise Refusal(f"no scenario {name_or_path!r} (known: {known})")
    data = read_toml(path)
    check_keys(data, _TOP, str(path))
    check_tables(data, _TABLES, str(path))
    for required in ("stop_time", "reference"):
        if required not in data:
            raise Refusal(f"{path}: missing {required!r}")
    ref = data["reference"]
    for required in ("times", "depths"):
        if required not in ref:
            raise Refusal(f"{path}: [reference] is missing {required!r}")
    windows = data.get("internal_waves", {}).get("windows", [])
    if not isinstance(windows, list) or any(not isinstance(w, list) or len(w) != 2 for w in windows):
        raise Refusal(f"{path}: [internal_waves] windows = {windows!r}: a list of [start, end] pairs")
    plant = data.get("plant", {})
    if not isinstance(plant, dict):
        raise Refusal(f"{path}: plant must be a table [plant]")
    plant_values = {}
    parameters = [x.name for x in PLANT.variables if x.causality == "parameter"]
    for key, value in plant.items():
        if key in _SET_ELSEWHERE:
            raise Refusal(f"{path}: [plant] {key}: {_SET_ELSEWHERE[key]}")
        if key not in parameters:
            causality = next((x.causality for x in PLANT.variables if x.name == key), None)
            if causality:
                hint = " (the start depth is z_initial)" if key == "z" else ""
                raise Refusal(f"{path}: [plant] {key!r} is a plant {causality}, not a parameter: a scenario "
                                 f"sets parameters{hint}")
            near = difflib.get_close_matches(key, parameters, n=3)
            raise Refusal(f"{path}: [plant] {key!r} is not a plant parameter" +
                             (f" (did you mean {', '.join(near)}?)" if near else f" (its parameters: "
                                                                                 f"{', '.join(parameters)})"))
        v = PLANT.variable(key)
        plant_values[key] = checked_value(v.type, v.min, v.max, value, f"{path}: [plant] {key}")
    seed_var = PLANT.variable("seed")
    for text_key in ("name", "description"):
        if text_key in data and not isinstance(data[text_key], str):
            raise Refusal(f"{path}: {text_key} = {data[text_key]!r}: not a string")
    fields = dict(
        name=data.get("name", path.stem), description=data.get("description", ""),
        stop_time=_number(data["stop_time"], f"{path}: stop_time"),
        seed=checked_value("Integer", seed_var.min, seed_var.max, data.get("seed", 1), f"{path}: seed"),
        times=_numbers(ref["times"], f"{path}: [reference] times"),
        depths=_numbers(ref["depths"], f"{path}: [reference] depths"),
        windows=tuple(sorted(_numbers(w, f"{path}: [internal_waves] windows[{i}]") for i, w in enumerate(windows))),
        plant=plant_values, z_initial=_number(data.get("z_initial", 0.0), f"{path}: z_initial"))
    try:
        return Scenario(**fields)
    except ValueError as exc:  # the rules between the values (Scenario.__post_init__)
        raise Refusal(f"{path}: {exc}") from None
