"""Benchmark: the paper mission (1440 s at h = 0.01 s, 144,000 macro steps of the three FMUs:
controller, plant, mission source; 8 variables recorded each step), in one run on this
machine, through
  - cosim with the compiled kernel (kernel="native", the default), FMI 2.0 and FMI 3.0 FMUs,
  - cosim's Python loop (kernel="python", the readable reference),
  - a plain loop over fmpy's FMU2Slave setReal/doStep/getReal,
  - a bare C loop over the same FMUs' fmi2 functions (tests/c/loop_floor.c: the floor),
  - libcosim with 0 worker threads on the same system (the .ssp `vdsiflc export` writes), where
    libcosimpy is installed.
Prints macro steps per second (the median of the runs, interleaved) and the ratios.
Usage: python tests/benchmarks/bench_master.py [--repeat N] [--profile]"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.ssp import write_ssp
from vdsiflc.depth_loop import DepthLoop, default_parameters
from vdsiflc.export_contents import exported_system
from vdsiflc.fmu.builder import fmi_headers_dir
from vdsiflc.scenario import load_scenario

RECORD = ["plant.z", "plant.w", "plant.q", "plant.theta", "plant.d", "controller.u", "controller.alpha",
          "controller.scale"]
ROOT = Path(__file__).resolve().parents[2]


def plain_fmpy_loop(scenario, fmus, h=0.01) -> tuple[float, float]:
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
    p.setInteger([pv["seed"]], [scenario.seed])  # the other defaults: Pareto solution 1, the paper mission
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
    return n / elapsed, rec[-1, 3]


class Floor:
    """tests/c/loop_floor.c, compiled once, run on the unzipped FMUs."""

    def __init__(self, fmus: dict, tmp: Path):
        self.exe = tmp / "loop_floor"
        subprocess.run(["cc", "-std=c99", "-O2", f"-I{fmi_headers_dir()}", "-o", str(self.exe),
                        str(ROOT / "tests/c/loop_floor.c"), "-ldl"], check=True)
        self.args, vrs = [], []
        wanted = {"controller": ["z_ref", "z", "u", "alpha", "scale"],
                  "plant": ["u", "strong", "seed", "z", "w", "q", "theta", "d"], "mission": ["z_ref", "strong"]}
        for name in ("controller", "plant", "mission"):
            d = extract(str(fmus[name]), str(tmp / name))
            md = read_model_description(d)
            lib = Path(d) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
            self.args += [str(lib), md.guid]
            vr = {v.name: v.valueReference for v in md.modelVariables}
            vrs += [vr[v] for v in wanted[name]]
        self.vrs = ",".join(map(str, vrs))

    def run(self, n: int, seed: int) -> tuple[float, float]:
        out = subprocess.run([str(self.exe), str(n), "0.01", str(seed), *self.args, self.vrs], capture_output=True,
                             text=True, check=True).stdout.split()
        return float(out[0]), float(out[1])


def libcosim_run(ssp: Path, n: int) -> tuple[float, float] | None:
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        return None
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp))  # the file's algorithm: fixed step, 0 worker threads
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    for name in RECORD:
        comp, var = name.split(".")
        vr = next(v.reference for v in execution.slave_variables(index[comp]) if v.name.decode() == var)
        observer.start_time_series(index[comp], vr, CosimVariableType.REAL)
    start = time.perf_counter()
    execution.simulate_until(int(round(n * 0.01 * 1e9)))
    return n / (time.perf_counter() - start), float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--profile", action="store_true", help="also profile one native and one Python run")
    args = parser.parse_args()
    sc = load_scenario("paper_mission")
    n = round(sc.stop_time / 0.01)
    loops = {"native": DepthLoop(record=RECORD), "native, FMI 3.0": DepthLoop(record=RECORD, fmi_version=3),
             "Python loop": DepthLoop(record=RECORD, kernel="python")}
    rates: dict[str, list[float]] = {k: [] for k in [*loops, "plain fmpy", "C floor", "libcosim"]}
    last_z = {}
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {name: c.fmu for name, c in loops["native"].sim.system.components.items()}
        floor = Floor(fmus, Path(tmp))
        ssp = write_ssp(exported_system(sc, default_parameters()), Path(tmp) / "loop.ssp")
        try:
            for _ in range(args.repeat):  # interleaved, so that a noisy moment hits every master
                for label, loop in loops.items():
                    start = time.perf_counter()
                    r = loop.run(sc)
                    rates[label].append(n / (time.perf_counter() - start))
                    last_z[label] = r["plant.z"][-1]
                rate, last_z["C floor"] = floor.run(n, sc.seed)
                rates["C floor"].append(rate)
                lib = libcosim_run(ssp, n)
                if lib:
                    rates["libcosim"].append(lib[0])
            rate, last_z["plain fmpy"] = plain_fmpy_loop(sc, fmus)
            rates["plain fmpy"].append(rate)
            if args.profile:
                for label in ("native", "Python loop"):
                    prof = cProfile.Profile()
                    prof.enable()
                    loops[label].run(sc)
                    prof.disable()
                    print(f"--- profile of one run, {label}")
                    pstats.Stats(prof, stream=sys.stdout).sort_stats("tottime").print_stats(8)
        finally:
            for loop in loops.values():
                loop.close()
    med = {k: statistics.median(v) for k, v in rates.items() if v}
    print(f"paper mission: {n} macro steps, 3 FMUs, {len(RECORD)} variables recorded per step; median of "
          f"{args.repeat} interleaved runs (plain fmpy: 1)")
    for label, rate in med.items():
        print(f"  {label:16s} {rate:10.0f} macro steps/s  ({n / rate:6.3f} s, {1e6 / rate:5.2f} us per step; "
              f"runs: {', '.join(f'{r:.0f}' for r in rates[label])})")
    same = {k: v == last_z["native"] for k, v in last_z.items()}
    print(f"  last depth equal to the native run's: {same}")
    nat = med["native"]
    ratios = [("native / Python loop", nat / med["Python loop"], ">= 5"),
              ("native / plain fmpy", nat / med["plain fmpy"], ">= 15"),
              ("C floor / native", med["C floor"] / nat, "<= 1.5"),
              ("FMI 3.0 / FMI 2.0, cost of a step", nat / med["native, FMI 3.0"], "")]
    if "libcosim" in med:
        ratios.insert(2, ("native / libcosim (0 worker threads)", nat / med["libcosim"], ">= 3"))
    for label, value, target in ratios:
        print(f"  {label:38s} {value:6.2f}" + (f"   (target {target})" if target else ""))


if __name__ == "__main__":
    main()
