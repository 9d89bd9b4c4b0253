"""Mission scenarios (models/scenarios/*.toml): the reference profile, the internal-wave
windows, the sea's seed and plant start values. A scenario is start values: the mission
FMU's breakpoints (`mission_start_values`), the plant's and the controller's z_initial."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from cosim.signals import Timeline
from vdsiflc.declarations.mission import CAPACITY
from vdsiflc.paths import MODELS

SCENARIOS = MODELS / "scenarios"


@dataclass(frozen=True)
class Block:
    """One reference step: from t_start (the step) to t_end, ref_before -> z_ref."""

    index: int
    t_start: float
    t_end: float
    ref_before: float
    z_ref: float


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
            raise ValueError(f"scenario {self.name}: reference times and depths must pair up")
        if any(b <= a for a, b in zip(self.times, self.times[1:])) or self.times[-1] >= self.stop_time:
            raise ValueError(f"scenario {self.name}: reference times must increase and end before stop_time")
        for a, b in self.windows:
            if not 0 <= a < b <= self.stop_time:
                raise ValueError(f"scenario {self.name}: internal-wave window [{a}, {b}] is outside the mission")
        if any(before[1] > after[0] for before, after in zip(self.windows, self.windows[1:])):
            raise ValueError(f"scenario {self.name}: internal-wave windows must be in order and must not overlap")
        for what, n in (("reference breakpoints", len(self.times)), ("internal-wave windows", len(self.windows))):
            if n > CAPACITY:
                raise ValueError(f"scenario {self.name}: {n} {what}; the mission FMU holds at most {CAPACITY}")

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
        for k, (t, z) in enumerate(zip(self.times, self.depths), start=1):
            values[f"ref_time[{k}]"], values[f"ref_depth[{k}]"] = t, z
        for k, (a, b) in enumerate(self.windows, start=1):
            values[f"window_start[{k}]"], values[f"window_end[{k}]"] = a, b
        return values

    @property
    def blocks(self) -> list[Block]:
        ends = list(self.times[1:]) + [self.stop_time]
        befores = [self.z_initial] + list(self.depths[:-1])
        return [Block(i, t, e, zb, z) for i, (t, e, zb, z) in enumerate(zip(self.times, ends, befores, self.depths))]

    def plant_start_values(self) -> dict:
        return {"seed": self.seed, **self.plant}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario by name (models/scenarios/NAME.toml) or by path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = SCENARIOS / f"{name_or_path}.toml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in SCENARIOS.glob("*.toml")))
        raise FileNotFoundError(f"no scenario {name_or_path!r} (known: {known})")
    with open(path, "rb") as f:
        data = tomllib.load(f)
    try:
        return Scenario(
            name=data.get("name", path.stem), description=data.get("description", ""),
            stop_time=float(data["stop_time"]), seed=int(data.get("seed", 1)),
            times=tuple(map(float, data["reference"]["times"])),
            depths=tuple(map(float, data["reference"]["depths"])),
            windows=tuple(sorted(tuple(map(float, w)) for w in data.get("internal_waves", {}).get("windows", []))),
            plant=dict(data.get("plant", {})), z_initial=float(data.get("z_initial", 0.0)))
    except KeyError as exc:
        raise ValueError(f"{path}: missing {exc}") from exc
