"""Benchmark: the depth loop as one FMU (vdsiflc.loop_fmu, the export's uuv_depth_loop.fmu)
against cosim running the same system from its three FMUs, over the paper mission (1440 s at
0.01 s, 144,000 coupling steps), in one sitting, rounds interleaved, medians printed:

  - cosim: `cosim.simulate` of the system, Gauss-Seidel, three outputs recorded (the compiled
    stepping kernel calls the three FMUs' fmi2DoStep every 0.01 s);
  - the loop FMU through fmpy's FMU2Slave, one fmi2DoStep of 0.01 s per coupling step and z read
    after each (what an importer that samples at the coupling step pays: a Python call a step);
  - the loop FMU with communication steps of 1 s (100 coupling steps inside each fmi2DoStep, z
    read each second): the coupling in C, as a Simulink or Modelica block at a coarse rate sees it.

Both FMU runs give z at their points bit for bit equal to cosim's (checked here too).

Usage: python tests/benchmarks/bench_loop_fmu.py [--rounds N]"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim import simulate
from vdsiflc.depth_loop import default_parameters
from vdsiflc.export_contents import exported_system
from vdsiflc.loop_fmu import build_loop_fmu
from vdsiflc.scenario import load_scenario

STOP, STEP = 1440.0, 0.01


def run_cosim(system) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    result = simulate(system, STOP, STEP, record=["plant.z", "plant.q", "controller.u"])
    return time.perf_counter() - t0, result["plant.z"]


def run_fmu(folder: str, md, interval: float) -> tuple[float, np.ndarray]:
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="loop")
    vr = next(v.valueReference for v in md.modelVariables if v.name == "plant.z")
    t0 = time.perf_counter()
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=STOP)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    n = round(STOP / interval)
    z = np.empty(n + 1)
    z[0] = fmu.getReal([vr])[0]
    do_step, get = fmu.doStep, fmu.getReal
    for i in range(n):
        do_step(currentCommunicationPoint=i * interval, communicationStepSize=interval)
        z[i + 1] = get([vr])[0]
    fmu.terminate()
    elapsed = time.perf_counter() - t0
    fmu.freeInstance()
    return elapsed, z


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args()
    system = exported_system(load_scenario("paper_mission"), default_parameters())
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_loop_fmu(system, Path(tmp), 2)
        folder = extract(str(fmu), str(Path(tmp) / "x"))
        md = read_model_description(folder)
        runs = {"cosim (3 FMUs)": lambda: run_cosim(system),
                "loop FMU, H = 0.01 s": lambda: run_fmu(folder, md, 0.01),
                "loop FMU, H = 1 s": lambda: run_fmu(folder, md, 1.0)}
        times: dict[str, list[float]] = {name: [] for name in runs}
        reference = None
        for _ in range(args.rounds):
            for name, run in runs.items():
                elapsed, z = run()
                times[name].append(elapsed)
                if reference is None:
                    reference = z
                every = round((len(reference) - 1) / (len(z) - 1))
                assert np.array_equal(z, reference[::every]), f"{name}: z differs from cosim's"
    base = statistics.median(times["cosim (3 FMUs)"])
    print(f"paper mission, {round(STOP / STEP)} coupling steps of {STEP} s; {args.rounds} rounds, interleaved; "
          "z bit-identical to cosim in every run")
    print(f"{'run':24s} {'median s':>9s} {'min s':>7s} {'max s':>7s} {'us/step':>8s} {'vs cosim':>9s}")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"{name:24s} {med:9.3f} {min(ts):7.3f} {max(ts):7.3f} {med / (STOP / STEP) * 1e6:8.2f} "
              f"{med / base:8.2f}x")


if __name__ == "__main__":
    main()
