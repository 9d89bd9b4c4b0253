"""Benchmark: what faults cost a run. The paper mission (1440 s at 0.01 s, 144,000 steps of the
three FMUs, the signals an acceptance plan records) through the compiled kernel, without faults
and with one fault of each kind on the depth sensor (controller.z), then with five at once;
runs interleaved, the median of --repeat each. Prints steps per second and each run's time
as a ratio of the fault-free one (the target: at most 1.20).

Usage: python tests/benchmarks/bench_faults.py [--repeat N]"""

from __future__ import annotations

import argparse
import statistics
import time

from cosim.manipulators import Fault
from cosim.simulation import Simulation
from vdsiflc.depth_loop import depth_loop_system
from vdsiflc.product_fmus import build_all

RECORD = ["plant.z", "plant.theta_deg", "plant.q", "plant.theta", "plant.w", "mission.z_ref", "mission.strong",
          "controller.u", "controller.alpha", "controller.z"]
STOP, H = 1440.0, 0.01
FAULTS = {
    "none": [],
    "override": [Fault("controller.z", "override", 20.0, start=500.0, end=600.0)],
    "stuck": [Fault("controller.z", "stuck", start=500.0)],
    "bias": [Fault("controller.z", "bias", 1.0, start=400.0)],
    "gain": [Fault("controller.z", "gain", 1.01)],
    "noise": [Fault("controller.z", "noise", 0.1, seed=7)],
    "delay": [Fault("controller.z", "delay", 5)],
    "dropout": [Fault("controller.z", "dropout", 0.3, seed=2)],
    "five at once": [Fault("controller.z", "noise", 0.1, seed=7), Fault("controller.z", "delay", 5),
                     Fault("plant.z", "bias", 0.2), Fault("controller.u", "gain", 0.9),
                     Fault("mission.z_ref", "dropout", 0.1, seed=3)],
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--repeat", type=int, default=7)
    args = p.parse_args()
    build_all()
    times: dict[str, list[float]] = {name: [] for name in FAULTS}
    with Simulation(depth_loop_system(), H, record=RECORD) as sim:
        sim.run(10.0)  # warm: the instances, the kernel, the caches
        for _ in range(args.repeat):
            for name, faults in FAULTS.items():
                started = time.perf_counter()
                sim.run(STOP, faults=faults)
                times[name].append(time.perf_counter() - started)
    base = statistics.median(times["none"])
    steps = round(STOP / H)
    print(f"paper mission, {steps} steps, {len(RECORD)} signals recorded, median of {args.repeat} interleaved runs")
    print(f"{'faults':>14} {'run [s]':>9} {'steps/s':>9} {'vs none':>8}")
    for name, t in times.items():
        m = statistics.median(t)
        print(f"{name:>14} {m:9.3f} {steps / m:9.0f} {m / base:8.3f}")
    worst = max(statistics.median(t) / base for t in times.values())
    print(f"worst ratio {worst:.3f} (target <= 1.20): {'met' if worst <= 1.20 else 'NOT met'}")


if __name__ == "__main__":
    main()
