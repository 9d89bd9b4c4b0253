"""The [random] table of a test plan: `count` cases whose start values are drawn, reproducibly
from the plan alone, each named by its values.

    [random]
    count = 1000
    seed = 1
    "plant.seed" = "integers"                 # uniform over the variable's declared range
    "plant.sigma_w" = { uniform = [0.2, 1.5] }
    "plant.bias" = { normal = [0.0, 0.1] }    # mean, standard deviation; drawn again outside the range
    "plant.n" = { integers = [1, 6] }         # inclusive
    "plant.mode" = [0, 1, 2]                  # one of these (also { choice = [...] })

Case i (from 0) draws from numpy's generator seeded with (seed, i), its variables in the order
written: case i is the same whatever `count` is, so a larger campaign extends a smaller one
and a case is reproduced from its number alone."""

from __future__ import annotations

import math

import numpy as np

from cosim.base.number_text import format_number
from cosim.system import System, SystemDescriptionError, checked_value, kind, parse_port
from cosim.verify.cases import start_value
from cosim.verify.reader import Reader

DISTRIBUTIONS = ("uniform", "normal", "integers", "choice")
MAX_COUNT = 1_000_000
REDRAWS = 1000  # a normal draw outside the declared range is drawn again at most this often


def _leaves(system: System, table: dict, prefix: str = "") -> dict:
    """comp.var -> its distribution: TOML's dotted keys nest tables (plant.sigma_w = {...} is
    {plant: {sigma_w: {...}}}), so a name ends where it names a variable of the system."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict) and _declared(system, name) is None and not (
                len(value) == 1 and next(iter(value)) in DISTRIBUTIONS):
            out.update(_leaves(system, value, name))
        else:
            out[name] = value
    return out


def _declared(system: System, name: str):
    try:
        comp, var = parse_port(name)
        found = system.components[comp].element(var)
    except (ValueError, KeyError):
        return None
    return found[0] if found else None


def _distribution(r: Reader, system: System, name: str, spec, where: str) -> tuple | None:
    """(kind, parameters), checked: the values it can give are values of the variable."""
    v = _declared(system, name)
    if v is None or v.causality not in ("parameter", "input"):
        start_value(r, system, name, 0, where)  # says what is wrong with the name
        return None
    if spec == "integers":
        if kind(v) != "Integer" or v.min is None or v.max is None:
            r.problem(where, f"'integers' draws over the declared range of an Integer variable; {name} has none: "
                      "give { integers = [lo, hi] }")
            return None
        spec = {"integers": [int(float(v.min)), int(float(v.max))]}
    if isinstance(spec, list):
        spec = {"choice": spec}
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        r.problem(where, f"{spec!r}: a distribution is 'integers', a list to choose from, or one of "
                  + ", ".join(f"{{ {d} = [...] }}" for d in DISTRIBUTIONS))
        return None
    (dist, args), = spec.items()
    if not isinstance(args, list) or not args or (dist != "choice" and len(args) != 2):
        r.problem(f"{where}.{dist}", f"{args!r}: expected " + ("a non-empty list" if dist == "choice" else "[a, b]"))
        return None
    if dist == "choice":
        values = [start_value(r, system, name, a, f"{where}.choice[{i}]") for i, a in enumerate(args)]
        return None if None in values else (dist, values)
    if dist == "integers" and not all(isinstance(a, int) and not isinstance(a, bool) for a in args):
        r.problem(f"{where}.integers", f"{args!r}: two whole numbers, lo and hi")
        return None
    a, b = (r.number(x, f"{where}.{dist}") for x in args)
    if a is None or b is None:
        return None
    if dist == "normal":
        if not b > 0:
            r.problem(f"{where}.normal", f"{args!r}: the standard deviation must be positive")
            return None
        lo, hi = (-math.inf if v.min is None else float(v.min)), (math.inf if v.max is None else float(v.max))
        return (dist, (float(a), float(b), lo, hi))
    if not a < b if dist == "uniform" else not a <= b:
        r.problem(f"{where}.{dist}", f"{args!r}: the first must be below the second")
        return None
    if None in (start_value(r, system, name, x, f"{where}.{dist}") for x in (args[0], args[1])):
        return None
    return (dist, (a, b))


def _checked(v, name: str, value):
    return checked_value(kind(v), v.min, v.max, value, name)


def _draw(rng: np.random.Generator, dist: str, params):
    if dist == "choice":
        return params[int(rng.integers(len(params)))]
    if dist == "integers":
        return int(rng.integers(params[0], params[1], endpoint=True))
    if dist == "uniform":
        return float(rng.uniform(params[0], params[1]))
    mean, sd, lo, hi = params
    for _ in range(REDRAWS):
        x = float(rng.normal(mean, sd))
        if lo <= x <= hi:
            return x
    raise ValueError(f"normal({mean}, {sd}) gave nothing inside [{lo}, {hi}] in {REDRAWS} draws")


def random_cases(r: Reader, system: System, table) -> list[tuple[str, dict]]:
    """(name, start values) of each drawn case: 'random 17: plant.seed=123, plant.sigma_w=0.81...'."""
    if not isinstance(table, dict):
        r.problem("random", "must be a table: count, seed and component.variable = distribution")
        return []
    count = r.number(table.get("count"), "random.count", positive=True) if "count" in table else None
    seed = table.get("seed")
    if count is None or not isinstance(count, int) or count > MAX_COUNT:
        r.problem("random.count", f"{table.get('count')!r}: a whole number of cases, 1 to {MAX_COUNT}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        r.problem("random.seed", f"{seed!r}: a whole number, 0 or more (the draws are the same for the same seed)")
    leaves = _leaves(system, {k: v for k, v in table.items() if k not in ("count", "seed")})
    if not leaves:
        r.problem("random", "draws nothing: give component.variable = distribution")
    dists = {name: _distribution(r, system, name, spec, f"random.{name}") for name, spec in leaves.items()}
    if r.problems or None in dists.values():
        return []
    cases, variables = [], {name: _declared(system, name) for name in dists}
    for i in range(count):
        rng = np.random.default_rng([seed, i])
        try:  # each draw typed and checked as any start value is
            values = {name: _checked(variables[name], name, _draw(rng, *d)) for name, d in dists.items()}
        except (ValueError, SystemDescriptionError) as exc:
            r.problem("random", f"case {i + 1}: {exc}")
            return []
        shown = ", ".join(f"{k}={_text(x)}" for k, x in values.items())
        cases.append((f"random {i + 1}: {shown}", values))
    return cases


def _text(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    return repr(value) if isinstance(value, float) and math.isfinite(value) else format_number(value)
