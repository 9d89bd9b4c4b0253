"""Benchmark: the stl requirement kind (cosim.verify.stl) on the paper mission (1440 s at
h = 0.01 s: 144,001 samples of plant.z and mission.z_ref, run once through cosim; --synthetic:
a made-up signal of the same length instead). Prints, the best of --repeat each:
  - the robustness at every sample (stl.robustness) of always[0,10](abs(e) <= 0.5), of the
    nested settling formula and of two untils (the target: each formula under 0.1 s),
  - the verdict through the requirement (Stl.evaluate on a Run: the trace cut to what the
    formula reads, then judged),
  - rtamt's discrete-time offline monitor (where installed) on the first 2,001 samples of the
    first formula, against ours on the same samples (the values agree to 1e-12).

Usage: python tests/benchmarks/bench_stl.py [--repeat N] [--synthetic]"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cosim.verify import stl
from cosim.verify.requirements import Stl
from cosim.verify.verdicts import Run

STOP, H = 1440.0, 0.01
E = "abs(plant.z - mission.z_ref)"
FORMULAS = [
    "always[0,10](abs(e) <= 0.5)",
    f"always({E} > 2 implies eventually[0,45](always[0,10]({E} <= 0.5)))",
    f"({E} < 30) until[0,45] ({E} <= 0.5)",
    f"({E} < 30) until ({E} <= 0.1)",
]


def mission(synthetic: bool) -> np.ndarray:
    """A structured result: time, plant.z, mission.z_ref, e."""
    if synthetic:
        t = H * np.arange(round(STOP / H) + 1)
        z_ref = 10.0 * np.floor(t / 240.0) + 5.0
        z = z_ref - 5.0 * np.exp(-(t % 240.0) / 8.0) + 0.05 * np.random.default_rng(0).normal(size=t.size)
        columns = {"time": t, "plant.z": z, "mission.z_ref": z_ref}
    else:
        from cosim.simulation import Simulation
        from vdsiflc.depth_loop import depth_loop_system
        from vdsiflc.product_fmus import build_all

        build_all()
        with Simulation(depth_loop_system(), H, record=["plant.z", "mission.z_ref"]) as sim:
            run = sim.run(STOP)
        columns = {name: run[name] for name in ("time", "plant.z", "mission.z_ref")}
    result = np.zeros(len(columns["time"]), dtype=[(n, "f8") for n in (*columns, "e")])
    for name, values in columns.items():
        result[name] = values
    result["e"] = result["plant.z"] - result["mission.z_ref"]
    return result


def best(repeat: int, work) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        out = work()
        times.append(time.perf_counter() - started)
    return min(times), out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--synthetic", action="store_true", help="a made-up signal, not the paper mission")
    args = p.parse_args()
    result = mission(args.synthetic)
    run = Run(result, 0.0, STOP, None)
    print(f"{'synthetic signal' if args.synthetic else 'paper mission'}: {len(result)} samples at {H} s, "
          f"best of {args.repeat}")
    print(f"{'robustness [ms]':>16} {'verdict [ms]':>13} {'margin':>10}  formula")
    slowest = 0.0
    for text in FORMULAS:
        formula = stl.parse(text)
        values = {name: result[name] for name in formula.signals()}
        full, _ = best(args.repeat, lambda f=formula, v=values: stl.robustness(f, v, H))
        judged, verdict = best(args.repeat, lambda t=text: Stl(id="B", formula=t).evaluate(run))
        slowest = max(slowest, full, judged)
        print(f"{1e3 * full:16.1f} {1e3 * judged:13.1f} {verdict.margin:10.4g}  {text}")
    print(f"slowest {1e3 * slowest:.1f} ms (target < 100 ms): {'met' if slowest < 0.1 else 'NOT met'}")
    compare_with_rtamt(result[:2001])


def compare_with_rtamt(result: np.ndarray) -> None:
    try:
        import rtamt
    except ImportError:
        print("rtamt is not installed: no comparison")
        return
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("e", "float")
    spec.set_sampling_period(10, "ms", 0.1)
    spec.spec = FORMULAS[0]
    spec.parse()
    dataset = {"time": [float(t) for t in result["time"]], "e": [float(x) for x in result["e"]]}
    started = time.perf_counter()
    theirs = np.array([v for _, v in spec.evaluate(dataset)])
    took = time.perf_counter() - started
    mine, ours = best(3, lambda: stl.robustness(stl.parse(FORMULAS[0]), {"e": result["e"]}, H))
    agree = np.allclose(ours, theirs, rtol=0, atol=1e-12)
    print(f"rtamt {rtamt_version()} discrete-time offline, {len(result)} samples of {FORMULAS[0]}: "
          f"{took:.2f} s; ours {1e3 * mine:.2f} ms; {'the same values' if agree else 'DIFFERENT values'}")


def rtamt_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rtamt")
    except PackageNotFoundError:
        return "?"


if __name__ == "__main__":
    main()
