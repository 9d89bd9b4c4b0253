"""Tuning configuration (models/tuning/*.toml): decision variables and ranges, fixed start
values, optional constraints, penalties and the hypervolume reference point."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from cosim.system import SystemDescriptionError, checked_value
from vdsiflc.declarations import CONTROLLER, PLANT
from vdsiflc.objectives import METRIC_KEYS, PENALTIES
from vdsiflc.paths import MODELS
from cosim.toml_input import check_keys, check_tables, read_toml

TUNING = MODELS / "tuning"
# NSGA-II's defaults (the paper's 100 x 100), for `vdsiflc tune` and `vdsiflc reproduce`
DEFAULT_CONFIG, DEFAULT_POP, DEFAULT_GENS, DEFAULT_SEED = "paper", 100, 100, 1


COMBINE = ("mean", "worst", "quantile")  # how a robust run folds each objective over its seas


@dataclass(frozen=True)
class Seas:
    """Robust tuning: every candidate runs over these seas (the plant's seed and, optionally, its
    conventional wave strength sigma_w per sea), the same seas for every candidate (common
    random numbers); each objective is the mean, the worst (largest) or a quantile over them."""

    seeds: tuple[int, ...]
    sigma_w: tuple[float, ...] | None = None  # None: the scenario's
    combine: str = "mean"
    quantile: float = 0.9  # with combine = "quantile"

    def problems(self) -> list[str]:
        out = []
        seed = PLANT.variable("seed")
        if not self.seeds:
            out.append("seas.seeds: at least one sea")
        for s in self.seeds:
            if not (isinstance(s, int) and not isinstance(s, bool) and seed.in_range(s)):
                out.append(f"seas.seeds: {s!r} is not a seed (an integer in {seed.domain_text()})")
        if len(set(self.seeds)) != len(self.seeds) and self.sigma_w is None:
            out.append("seas.seeds: a sea is listed twice")
        if self.sigma_w is not None:
            if len(self.sigma_w) != len(self.seeds):
                out.append(f"seas.sigma_w: {len(self.sigma_w)} strengths for {len(self.seeds)} seeds")
            out += [f"seas.sigma_w: {x!r} is not a strength >= 0" for x in self.sigma_w
                    if not (math.isfinite(x) and x >= 0)]
        if self.combine not in COMBINE:
            out.append(f"seas.combine = {self.combine!r}: one of {', '.join(COMBINE)}")
        if not (0.0 <= self.quantile <= 1.0):
            out.append(f"seas.quantile = {self.quantile!r}: a number in [0, 1]")
        return out

    @property
    def tag(self) -> str:
        """The combined value's suffix in pareto.csv: mean, worst, q90."""
        return f"q{self.quantile * 100:g}" if self.combine == "quantile" else self.combine

    def plant_values(self) -> list[dict]:
        """Each sea's plant start values."""
        return [{"seed": s, **({"sigma_w": self.sigma_w[i]} if self.sigma_w else {})} for i, s in enumerate(self.seeds)]

    def to_data(self) -> dict:
        return {"seeds": list(self.seeds), "sigma_w": None if self.sigma_w is None else list(self.sigma_w),
                "combine": self.combine, "quantile": self.quantile}

    @classmethod
    def from_data(cls, data) -> "Seas | None":
        if data is None:
            return None
        return cls(tuple(int(s) for s in data["seeds"]),
                   None if data.get("sigma_w") is None else tuple(float(x) for x in data["sigma_w"]),
                   str(data.get("combine", "mean")), float(data.get("quantile", 0.9)))


@dataclass(frozen=True)
class TuningConfig:
    name: str
    scenario: str
    step: float
    variables: dict[str, tuple[float, float]]
    fixed: dict = field(default_factory=dict)
    constraints: dict[str, float] = field(default_factory=dict)
    penalty: dict[str, float] = field(default_factory=dict)
    hv_reference: tuple[float, float, float] = (120.0, 2.0e4, 3.0)
    max_depth_error: float = 100.0  # a bound: |z_ref - z| beyond it counts as diverged
    seas: Seas | None = None  # robust tuning; None: the scenario's one sea

    def __post_init__(self) -> None:
        problems = []
        for name, (lo, hi) in self.variables.items():
            try:
                v = CONTROLLER.variable(name)
            except KeyError:
                problems.append(f"variable {name}: the controller FMU has no parameter {name!r}")
                continue
            if v.causality != "parameter" or v.type != "Real":
                problems.append(f"variable {name}: only Real parameters can be tuned")
            elif not (lo < hi and v.in_range(lo) and v.in_range(hi)):
                problems.append(f"variable {name}: range [{lo}, {hi}] must be increasing and inside "
                                f"the parameter's domain {v.domain_text()}")
        for name, value in self.fixed.items():
            try:
                v = CONTROLLER.variable(name)
                if v.causality != "parameter":
                    raise KeyError(name)
                checked_value(v.type, v.min, v.max, value, f"fixed {name}")
            except KeyError:
                problems.append(f"fixed {name}: the controller FMU has no parameter {name!r}")
            except SystemDescriptionError as exc:
                problems.extend(exc.problems)
        for name in self.constraints:
            if name not in METRIC_KEYS:
                problems.append(f"constraint {name}: not one of {', '.join(METRIC_KEYS)}")
        for name in self.penalty:
            if name not in PENALTIES:
                problems.append(f"penalty {name}: not one of {', '.join(PENALTIES)}")
        if self.seas is not None:
            problems += self.seas.problems()
        if not (math.isfinite(self.max_depth_error) and self.max_depth_error > 0):
            problems.append(f"divergence.max_depth_error = {self.max_depth_error}: must be a positive number")
        if problems:
            raise ValueError("tuning configuration " + self.name + ":\n  " + "\n  ".join(problems))

    @property
    def names(self) -> list[str]:
        return list(self.variables)

    @property
    def bounds(self) -> tuple[list[float], list[float]]:
        return [lo for lo, _ in self.variables.values()], [hi for _, hi in self.variables.values()]

    def penalty_for(self, key: str) -> float:
        return float(self.penalty.get(key, PENALTIES[key]))

    def to_data(self) -> dict:
        """The configuration as plain data (a checkpoint holds it); from_data reads it back."""
        return {"name": self.name, "scenario": self.scenario, "step": self.step,
                "variables": [[k, lo, hi] for k, (lo, hi) in self.variables.items()], "fixed": dict(self.fixed),
                "constraints": [[k, v] for k, v in self.constraints.items()], "penalty": dict(self.penalty),
                "hv_reference": list(self.hv_reference), "max_depth_error": self.max_depth_error,
                "seas": None if self.seas is None else self.seas.to_data()}

    @classmethod
    def from_data(cls, data: dict, where: str) -> "TuningConfig":
        """to_data's inverse, checked as a configuration file is (ValueError naming `where`)."""
        try:
            data = {"seas": None, **data}  # a checkpoint written before robust tuning has no seas
            if set(data) != set(cls.__dataclass_fields__):
                raise ValueError(f"keys {sorted(data)}")
            pair = lambda x: x if isinstance(x, list) and len(x) in (2, 3) and isinstance(x[0], str) else None
            variables = {v[0]: (float(v[1]), float(v[2])) for v in map(pair, data["variables"]) if len(v) == 3}
            constraints = {c[0]: float(c[1]) for c in map(pair, data["constraints"]) if len(c) == 2}
            if len(variables) != len(data["variables"]) or len(constraints) != len(data["constraints"]):
                raise ValueError("a variable or constraint is not a list of a name and numbers")
            ref = tuple(float(x) for x in data["hv_reference"])
            if len(ref) != 3:
                raise ValueError("hv_reference is not three numbers")
            return cls(str(data["name"]), str(data["scenario"]), float(data["step"]), variables,
                       dict(data["fixed"]), constraints, {str(k): float(v) for k, v in dict(data["penalty"]).items()},
                       ref, float(data["max_depth_error"]), Seas.from_data(data["seas"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}: not a tuning configuration ({exc})") from None


def load_config(name_or_path: str | Path = "paper") -> TuningConfig:
    path = Path(name_or_path)
    if not path.suffix:
        path = TUNING / f"{name_or_path}.toml"
    if not path.is_file():
        raise FileNotFoundError(f"no tuning configuration {name_or_path!r}")
    data = read_toml(path)
    tables = {"hypervolume": {"reference"}, "divergence": {"max_depth_error"},
              "seas": {"seeds", "sigma_w", "combine", "quantile"}}
    check_keys(data, {"name", "scenario", "step", "variables", "fixed", "constraints", "penalty", *tables}, str(path))
    check_tables(data, tables, str(path))
    if "variables" not in data:
        raise ValueError(f"{path}: missing [variables]")
    ref = tuple(float(x) for x in data.get("hypervolume", {}).get("reference", (120.0, 2.0e4, 3.0)))
    if len(ref) != 3 or not all(math.isfinite(x) and x > 0 for x in ref):
        raise ValueError(f"{path}: hypervolume.reference must be three positive numbers")
    return TuningConfig(
        name=data.get("name", path.stem), scenario=data.get("scenario", "tuning"), step=float(data.get("step", 0.01)),
        variables={k: (float(v[0]), float(v[1])) for k, v in data["variables"].items()},
        fixed=dict(data.get("fixed", {})), constraints={k: float(v) for k, v in data.get("constraints", {}).items()},
        penalty={k: float(v) for k, v in data.get("penalty", {}).items()}, hv_reference=ref,
        max_depth_error=float(data.get("divergence", {}).get("max_depth_error", 100.0)),
        seas=_seas(data.get("seas"), path))


def _seas(table: dict | None, path: Path) -> Seas | None:
    if table is None:
        return None
    if "seeds" not in table or not isinstance(table["seeds"], list):
        raise ValueError(f"{path}: [seas] needs seeds = [a list of the plant's seeds]")
    sigma = table.get("sigma_w")
    if sigma is not None and not (isinstance(sigma, list) and all(isinstance(x, (int, float)) for x in sigma)):
        raise ValueError(f"{path}: seas.sigma_w must be a list of numbers, one per seed")
    return Seas(tuple(table["seeds"]), None if sigma is None else tuple(float(x) for x in sigma),
                str(table.get("combine", "mean")), float(table.get("quantile", 0.9)))
