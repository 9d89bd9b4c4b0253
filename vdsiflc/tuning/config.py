"""Tuning configuration (models/tuning/*.toml): decision variables and ranges, fixed start
values, optional constraints, penalties and the hypervolume reference point.

Read strictly, as every TOML input of the project is: a number is a TOML integer or float
(never a bool, never a string) and finite, a string a string, a table a table; an unknown key is
refused; every problem is "file: key: why", and all of a file's problems are reported at once.
The dataclasses hold the same rules (`_problems`, `Seas.problems`), so that a configuration
read back from a checkpoint, or built in code, is held to them too."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from cosim.base.refusal import Refusal
from cosim.base.toml_input import check_keys, read_toml
from cosim.system import SystemDescriptionError, checked_value
from vdsiflc.declarations import CONTROLLER, PLANT
from vdsiflc.objectives import METRIC_KEYS, PENALTIES
from vdsiflc.paths import MODELS
from vdsiflc.scenario import load_scenario

TUNING = MODELS / "tuning"
# NSGA-II's defaults (the paper's 100 x 100), for `vdsiflc tune` and `vdsiflc reproduce`
DEFAULT_CONFIG, DEFAULT_POP, DEFAULT_GENS, DEFAULT_SEED = "paper", 100, 100, 1


COMBINE = ("mean", "worst", "quantile")  # how a robust run folds each objective over its seas
DEFAULT_REFERENCE = (120.0, 2.0e4, 3.0)
TOP = {"name", "scenario", "step", "variables", "fixed", "constraints", "penalty"}
TABLES = {"hypervolume": {"reference"}, "divergence": {"max_depth_error"},
          "seas": {"seeds", "sigma_w", "combine", "quantile"}}


def _shown(value) -> str:
    """A value as TOML writes it, for messages: true (not True), "0.5" (a string, quoted), [1, 2];
    cut to 80 characters (a file can hold a 300-digit integer)."""
    text = _toml(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(_toml, value)) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    if hasattr(value, "isoformat"):  # TOML's dates and times
        return value.isoformat()
    return repr(value)


def _is_number(value) -> bool:
    """A TOML integer or float, finite: not a bool (Python's bool is an int), not a string, not
    an integer beyond a double (TOML's integers are unbounded in tomllib)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _float(value):
    """A number as a float (TOML's and JSON's 5 is 5.0); anything else as it is, for the checks to refuse."""
    return float(value) if _is_number(value) else value


def _positive(value) -> bool:
    return _is_number(value) and value > 0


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
        """Why these seas cannot be used ("key: why"), for values of any type (what a file or a
        checkpoint gave): seeds None means that the table has none."""
        if self.seeds is None or not isinstance(self.seeds, (tuple, list)):
            given = "missing" if self.seeds is None else f"{_shown(self.seeds)} is not a list"
            out = [f"seas.seeds: {given}: [seas] needs seeds = [a list of the plant's seeds]"]
        else:
            out = self._seed_problems()
        if self.combine not in COMBINE:
            out.append(f"seas.combine: {_shown(self.combine)} is not one of {', '.join(COMBINE)}")
        if not (_is_number(self.quantile) and 0.0 <= self.quantile <= 1.0):
            out.append(f"seas.quantile: {_shown(self.quantile)} is not a number in [0, 1]")
        return out

    def _seed_problems(self) -> list[str]:
        seed, sigma = PLANT.variable("seed"), PLANT.variable("sigma_w")
        out = [] if self.seeds else ["seas.seeds: at least one sea"]
        for s in self.seeds:
            # compared as integers: a seed beyond a double is refused, not an OverflowError
            if isinstance(s, bool) or not isinstance(s, int) or not seed.lower <= s <= seed.upper:
                out.append(f"seas.seeds: {_shown(s)} is not a seed (an integer in {seed.domain_text()})")
        if self.sigma_w is None:
            if not out and len(set(self.seeds)) != len(self.seeds):
                out.append("seas.seeds: a sea is listed twice")
            return out
        if not isinstance(self.sigma_w, (tuple, list)):
            return out + [f"seas.sigma_w: {_shown(self.sigma_w)} is not a list of strengths, one per seed"]
        if len(self.sigma_w) != len(self.seeds):
            out.append(f"seas.sigma_w: {len(self.sigma_w)} strengths for {len(self.seeds)} seeds")
        bad = [x for x in self.sigma_w if not (_is_number(x) and sigma.in_range(x))]
        out += [f"seas.sigma_w: {_shown(x)} is not a wave strength (a number in {sigma.domain_text()})" for x in bad]
        if not out and len(set(zip(self.seeds, map(float, self.sigma_w), strict=True))) != len(self.seeds):
            out.append("seas: a sea (its seed and sigma_w) is listed twice")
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
    def from_data(cls, data) -> Seas | None:
        if data is None:
            return None
        return cls(tuple(data["seeds"]),  # as written: problems() refuses a seed that is not an integer
                   None if data.get("sigma_w") is None else tuple(map(_float, data["sigma_w"])),
                   data.get("combine", "mean"), _float(data.get("quantile", 0.9)))


@dataclass(frozen=True)
class TuningConfig:
    name: str
    scenario: str
    step: float
    variables: dict[str, tuple[float, float]]
    fixed: dict = field(default_factory=dict)
    constraints: dict[str, float] = field(default_factory=dict)
    penalty: dict[str, float] = field(default_factory=dict)
    hv_reference: tuple[float, float, float] = DEFAULT_REFERENCE
    max_depth_error: float = 100.0  # a bound: |z_ref - z| beyond it counts as diverged
    seas: Seas | None = None  # robust tuning; None: the scenario's one sea

    def __post_init__(self) -> None:
        problems = _problems(vars(self))
        if problems:  # built in code or read from a checkpoint: load_config names the file before this
            name = self.name if isinstance(self.name, str) else _shown(self.name)
            raise Refusal(f"tuning configuration {name}:\n  " + "\n  ".join(problems))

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
    def from_data(cls, data: dict, where: str) -> TuningConfig:
        """to_data's inverse, checked as a configuration file is (ValueError naming `where`)."""
        try:
            data = {"seas": None, **data}  # a checkpoint written before robust tuning has no seas
            if set(data) != set(cls.__dataclass_fields__):
                raise Refusal(f"keys {sorted(data)}")
            pair = lambda x: x if isinstance(x, list) and len(x) in (2, 3) and isinstance(x[0], str) else None
            variables = {v[0]: (_float(v[1]), _float(v[2])) for v in map(pair, data["variables"]) if len(v) == 3}
            constraints = {c[0]: _float(c[1]) for c in map(pair, data["constraints"]) if len(c) == 2}
            if len(variables) != len(data["variables"]) or len(constraints) != len(data["constraints"]):
                raise Refusal("a variable or constraint is not a list of a name and numbers")
            # numbers become floats, anything else stays as it is for __post_init__ to refuse with its key
            return cls(data["name"], data["scenario"], _float(data["step"]), variables, dict(data["fixed"]),
                       constraints, {k: _float(v) for k, v in dict(data["penalty"]).items()},
                       tuple(map(_float, data["hv_reference"])), _float(data["max_depth_error"]),
                       Seas.from_data(data["seas"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise Refusal(f"{where}: not a tuning configuration ({exc})") from None


def _problems(c: dict) -> list[str]:
    """Why a configuration's fields (TuningConfig's, of any type: what a file or a checkpoint
    gave) cannot be used, as "key: why" with the key as the file writes it."""
    out = [f"{key}: {_shown(c[key])} is not a non-empty string" for key in ("name", "scenario")
           if not (isinstance(c[key], str) and c[key].strip())]
    if not _positive(c["step"]):
        out.append(f"step: {_shown(c['step'])} is not a positive number (the communication step, in s)")
    out += _variable_problems(c["variables"])
    out += _fixed_problems(c["fixed"], c["variables"] if isinstance(c["variables"], dict) else {})
    out += _named_numbers(c["constraints"], METRIC_KEYS, "constraints", "constraint",
                          "an upper bound > 0 on the metric")
    out += _named_numbers(c["penalty"], PENALTIES, "penalty", "penalty", "a positive score")
    ref = c["hv_reference"]
    if not (isinstance(ref, (tuple, list)) and len(ref) == 3 and all(map(_positive, ref))):
        out.append(f"hypervolume.reference: {_shown(ref)} is not three positive numbers (t_s, ITAE, |q|_max)")
    if not _positive(c["max_depth_error"]):
        out.append(f"divergence.max_depth_error: {_shown(c['max_depth_error'])} is not a positive number (in m)")
    if c["seas"] is not None:
        out += c["seas"].problems()
    return out


def _parameter(name: str):
    """The controller's parameter `name`, or None."""
    try:
        v = CONTROLLER.variable(name)
    except KeyError:
        return None
    return v if v.causality == "parameter" else None


def _variable_problems(variables) -> list[str]:
    if not isinstance(variables, dict):
        return [f"variables: {_shown(variables)} is not a table [variables] of name = [lower, upper]"]
    if not variables:
        return ["[variables]: no decision variable (a table of name = [lower, upper], one per tuned parameter)"]
    out = []
    for name, bounds in variables.items():
        v = _parameter(name)
        if v is None:
            out.append(f"variable {name}: the controller FMU has no parameter {name!r}")
        elif v.type != "Real":
            out.append(f"variable {name}: only Real parameters can be tuned")
        elif not (isinstance(bounds, (tuple, list)) and len(bounds) == 2 and all(map(_is_number, bounds))):
            out.append(f"variable {name}: {_shown(bounds)} is not a range [lower, upper] of two finite numbers")
        elif not (bounds[0] < bounds[1] and v.in_range(bounds[0]) and v.in_range(bounds[1])):
            out.append(f"variable {name}: range [{_shown(bounds[0])}, {_shown(bounds[1])}] must be increasing "
                       f"and inside the parameter's domain {v.domain_text()}")
    return out


def _fixed_problems(fixed, variables: dict) -> list[str]:
    if not isinstance(fixed, dict):
        return [f"fixed: {_shown(fixed)} is not a table [fixed] of name = value"]
    out = []
    for name, value in fixed.items():
        v = _parameter(name)
        if v is None:
            out.append(f"fixed {name}: the controller FMU has no parameter {name!r}")
        elif name in variables:  # the candidate's value wins (evaluator), so this one would be ignored
            out.append(f"fixed {name}: {name} is a decision variable ([variables]); a fixed value would be ignored")
        else:
            try:
                checked_value(v.type, v.min, v.max, value, f"fixed {name}", shown=_shown(value))
            except SystemDescriptionError as exc:
                out += exc.problems
            except OverflowError:  # a TOML integer beyond a double, as a Real
                out.append(f"fixed {name} = {_shown(value)}: not a finite number")
    return out


def _named_numbers(table, known, key: str, word: str, what: str) -> list[str]:
    """[constraints] or [penalty]: each name one of `known`, each value `what`."""
    if not isinstance(table, dict):
        return [f"{key}: {_shown(table)} is not a table [{key}] of name = number"]
    out = []
    for name, value in table.items():
        if name not in known:
            out.append(f"{word} {name}: not one of {', '.join(known)}")
        elif not _positive(value):
            out.append(f"{word} {name}: {_shown(value)} is not {what}")
    return out


def load_config(name_or_path: str | Path = "paper") -> TuningConfig:
    """A tuning configuration by name (models/tuning/NAME.toml) or by path, read strictly:
    ValueError listing every problem of the file as "file: key: why", before anything runs."""
    path = Path(name_or_path)
    if not path.suffix:
        path = TUNING / f"{name_or_path}.toml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in TUNING.glob("*.toml")))
        raise Refusal(f"no tuning configuration {str(name_or_path)!r} (known: {known})")
    data = read_toml(path)
    problems, tables = _structure(data, str(path))
    fields = dict(
        name=data.get("name", path.stem), scenario=data.get("scenario", "tuning"), step=data.get("step", 0.01),
        variables=data.get("variables", {}), fixed=data.get("fixed", {}),
        constraints=data.get("constraints", {}), penalty=data.get("penalty", {}),
        hv_reference=tables["hypervolume"].get("reference", DEFAULT_REFERENCE),
        max_depth_error=tables["divergence"].get("max_depth_error", 100.0),
        seas=_raw_seas(tables["seas"]) if isinstance(data.get("seas"), dict) else None)
    problems += [f"{path}: {p}" for p in _problems(fields) + _file_problems(fields, tables["seas"])]
    if problems:
        raise Refusal(problems[0] if len(problems) == 1 else
                         f"the tuning configuration cannot be used ({len(problems)} problems):\n  " +
                         "\n  ".join(problems))
    return TuningConfig(**_typed(fields))


def _structure(data: dict, where: str) -> tuple[list[str], dict[str, dict]]:
    """The file's unknown keys, and its tables of single keys ({} for one it lacks or that is no table)."""
    problems, tables = [], {}

    def unknown(table: dict, known: set[str], what: str) -> None:
        try:
            check_keys(table, known, what)
        except ValueError as exc:  # collected, with the file's other problems
            problems.append(str(exc))

    unknown(data, TOP | set(TABLES), where)
    for t, known in TABLES.items():
        tables[t] = data.get(t, {})
        if not isinstance(tables[t], dict):
            problems.append(f"{where}: {t}: {_shown(tables[t])} is not a table [{t}]")
            tables[t] = {}
        unknown(tables[t], known, f"{where}: [{t}]")
    return problems, tables


def _raw_seas(table: dict) -> Seas:
    """[seas] as given (checked by Seas.problems, converted by _typed); seeds None: not given."""
    listed = lambda x: tuple(x) if isinstance(x, list) else x
    return Seas(listed(table.get("seeds")), listed(table.get("sigma_w")), table.get("combine", "mean"),
                table.get("quantile", 0.9))


def _file_problems(fields: dict, seas: dict) -> list[str]:
    """What only a file can get wrong: a scenario that does not load, a quantile for a combination
    that takes none (it would be ignored without a word)."""
    out = []
    scenario = fields["scenario"]
    if isinstance(scenario, str) and scenario.strip():
        try:
            load_scenario(scenario)
        except (FileNotFoundError, ValueError) as exc:
            out.append(f"scenario: {_shown(scenario)}: {exc}")
    combine = seas.get("combine", "mean")
    if "quantile" in seas and combine in ("mean", "worst"):
        default = "" if "combine" in seas else " (the default)"
        out.append(f"seas.quantile: {_shown(seas['quantile'])} is given, but combine = {_shown(combine)}{default} "
                   'takes no quantile (only combine = "quantile" does)')
    return out


def _typed(fields: dict) -> dict:
    """Checked fields as TuningConfig holds them: numbers as floats (a TOML 5 is 5.0), seeds as
    integers, [fixed] as written (the master converts each start value to its kind as it sets it)."""
    pairs = lambda table: {k: float(v) for k, v in table.items()}
    seas = fields["seas"]
    if seas is not None:
        seas = Seas(seas.seeds, None if seas.sigma_w is None else tuple(map(float, seas.sigma_w)), seas.combine,
                    float(seas.quantile))
    return dict(fields, step=float(fields["step"]), variables={k: (float(lo), float(hi)) for k, (lo, hi)
                                                               in fields["variables"].items()},
                fixed=dict(fields["fixed"]), constraints=pairs(fields["constraints"]), penalty=pairs(fields["penalty"]),
                hv_reference=tuple(map(float, fields["hv_reference"])),
                max_depth_error=float(fields["max_depth_error"]), seas=seas)
