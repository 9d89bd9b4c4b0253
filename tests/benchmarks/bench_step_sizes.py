"""The paper mission through cosim at communication steps H = 0.01, 0.02 and 0.05 s, the
controller sampling every h = 0.01 s in each: the metrics side by side (what H > h gives up,
docs/fmus.md) and the speed of each run. Usage: python tests/benchmarks/bench_step_sizes.py"""

from __future__ import annotations

import time

from vdsiflc.depth_loop import RECORD, DepthLoop, default_parameters
from vdsiflc.metrics import mission_metrics
from vdsiflc.scenario import load_scenario

STEPS = (0.01, 0.02, 0.05)

scenario = load_scenario("paper_mission")
rows = []
for step in STEPS:
    with DepthLoop(step=step, record=RECORD) as loop:
        t0 = time.perf_counter()
        result = loop.run(scenario, default_parameters())
        elapsed = time.perf_counter() - t0
    m = mission_metrics(result)
    rows.append((step, m, scenario.stop_time / elapsed))

print(f"paper mission, {scenario.stop_time:g} s, controller h = 0.01 s")
print(f"{'H [s]':>6} | {'t_s of the 4 steps [s]':>30} | {'q extrema [rad/s]':>34} | {'ln ITAE':>7} | "
      f"{'x real time':>11}")
for step, m, speed in rows:
    ts = " ".join(f"{b['settling_time']:7.2f}" for b in m["blocks"])
    q = " ".join(f"{b['q_extremum']:+8.3f}" for b in m["blocks"])
    print(f"{step:6.2f} | {ts:>30} | {q:>34} | {m['log_itae']:7.3f} | {speed:11.0f}")
