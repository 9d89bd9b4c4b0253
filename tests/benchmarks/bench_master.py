"""Benchmark: the paper mission (1440 s at h = 0.01 s, 144,000 macro steps, three FMUs:
controller, plant, mission source; 8 variables recorded each step) through cosim with the
FMI 2.0 FMUs and with the FMI 3.0 FMUs, and through a plain loop over fmpy's FMU2Slave
setReal/doStep/getReal over the same three FMUs, in one run on this machine. Prints macro steps per second and the ratios.
Usage: python tests/benchmarks/bench_master.py [--repeat N] [--profile]"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from vdsiflc.depth_loop import DepthLoop
from vdsiflc.scenario import load_scenario

RECORD = ["plant.z", "plant.w", "plant.q", "plant.theta", "plant.d", "controller.u", "controller.alpha",
          "controller.scale"]


def plain_fmpy_loop(scenario, fmus, h=0.01) -> float:
    """The same system with fmpy's FMU2Slave methods, recording the same 8 variables."""
    slaves = {}
    for name in ("controller", "plant", "mission"):
        d = extract(str(fmus[name]))
        md = read_model_description(d)
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        f.instantiate()
        f.setupExperiment(startTime=0.0, stopTime=scenario.stop_time)
        slaves[name] = (f, {v.name: v.valueReference for v in md.modelVariables})
    (c, cv), (p, pv), (m, mv) = slaves["controller"], slaves["plant"], slaves["mission"]
    c.setReal([cv["h"]], [h])
    p.setInteger([pv["seed"]], [scenario.seed])  # the mission's defaults are the paper mission
    for f, _ in slaves.values():
        f.enterInitializationMode()
    for f, _ in slaves.values():
        f.exitInitializationMode()
    n = round(scenario.stop_time / h)
    times = h * np.arange(n + 1)
    c_in, p_in, m_out = [cv["z_ref"], cv["z"]], [pv["u"], pv["strong"]], [mv["z_ref"], mv["strong"]]
    c_out = [cv["u"], cv["alpha"], cv["scale"]]
    p_out = [pv["z"], pv["w"], pv["q"], pv["theta"], pv["d"]]
    rec = np.empty((n + 1, 8))
    z = p.getReal([pv["z"]])[0]
    zref, gate = m.getReal(m_out)
    start = time.perf_counter()
    for i in range(n):
        t = times[i]
        c.setReal(c_in, [zref, z])
        c.doStep(t, h)
        cu = c.getReal(c_out)
        p.setReal(p_in, [cu[0], gate])
        p.doStep(t, h)
        pz = p.getReal(p_out)
        z = pz[0]
        m.doStep(t, h)  # last, as in the system's order: its signals at t fed this step
        zref, gate = m.getReal(m_out)
        rec[i + 1, :3] = cu
        rec[i + 1, 3:] = pz
    elapsed = time.perf_counter() - start
    for f, _ in slaves.values():
        f.freeInstance()
    return n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--profile", action="store_true", help="also profile one cosim run")
    args = parser.parse_args()
    sc = load_scenario("paper_mission")
    n = round(sc.stop_time / 0.01)
    rates = {2: [], 3: []}
    loops = {v: DepthLoop(step=0.01, record=RECORD, fmi_version=v) for v in rates}
    try:
        fmus = {name: c.fmu for name, c in loops[2].sim.system.components.items()}
        for _ in range(args.repeat):  # interleaved, so that a noisy moment hits both versions
            for version, loop in loops.items():
                start = time.perf_counter()
                loop.run(sc)
                rates[version].append(n / (time.perf_counter() - start))
        if args.profile:
            prof = cProfile.Profile()
            prof.enable()
            loops[2].run(sc)
            prof.disable()
            pstats.Stats(prof).sort_stats("tottime").print_stats(8)
    finally:
        for loop in loops.values():
            loop.close()
    plain = [plain_fmpy_loop(sc, fmus) for _ in range(max(1, args.repeat // 3))]
    cosim, cosim3, fmpy_rate = statistics.median(rates[2]), statistics.median(rates[3]), statistics.median(plain)
    print(f"paper mission: {n} macro steps, 3 FMUs, {len(RECORD)} variables recorded per step")
    for label, rate, runs in (("cosim, FMI 2.0:", cosim, rates[2]), ("cosim, FMI 3.0:", cosim3, rates[3])):
        print(f"{label:18s}{rate:10.0f} macro steps/s  (whole mission {n / rate:.3f} s, "
              f"{sc.stop_time * rate / n:.0f} x real time; runs: {', '.join(f'{r:.0f}' for r in runs)})")
    print(f"plain fmpy loop:  {fmpy_rate:10.0f} macro steps/s  (whole mission {n / fmpy_rate:.2f} s)")
    print(f"ratio cosim / plain fmpy: {cosim / fmpy_rate:.1f}  (targets: >= 150000 steps/s, ratio >= 3)")
    print(f"cost of a coupled step, FMI 3.0 / FMI 2.0: {cosim / cosim3:.2f}")


if __name__ == "__main__":
    main()
