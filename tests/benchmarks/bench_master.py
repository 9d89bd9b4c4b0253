"""Benchmark: the paper mission (1440 s at h = 0.01 s, 144,000 macro steps of the three FMUs:
controller, plant, mission source; 8 variables recorded each step), in one run on this
machine, through
  - cosim with the compiled kernel (kernel="native", the default), FMI 2.0 and FMI 3.0 FMUs,
  - cosim's Python loop (kernel="python", the readable reference),
  - a plain loop over fmpy's FMU2Slave setReal/doStep/getReal,
  - a bare C loop over the same FMUs' fmi2 functions (tests/c/loop_floor.c: the floor),
  - libcosim with 0 worker threads on the same system (the .ssp `vdsiflc export` writes), where
    libcosimpy is installed.

What keeps it from misleading on a shared 2-core machine:
  - CPU time, not wall time: each master is timed by the CPU time of the thread that steps it
    (time.thread_time; the C floor reads CLOCK_THREAD_CPUTIME_ID itself), which another process's
    work on the same core does not inflate; wall time is printed beside it, with the machine's
    load average;
  - the same thing timed for each: the stepping loop alone (cosim's kernel calls, the C floor's
    loop, libcosim's simulate_until), and separately cosim's whole run (start values,
    initialisation, result array), so that a ratio never sets a whole run against a bare loop;
  - a warm-up round that is not counted, then rounds whose order rotates, so that no master is
    always the one after the Python loop or libcosim (which evict the caches);
  - every run listed, and the spread of each master's runs (their interquartile range over the
    median) checked against 10 %, with the runs over 1.2x the median counted: this VM's host has
    slow phases that no clock inside it can leave out.
Prints microseconds per macro step (the median of the rounds) and the ratios.
Usage: python tests/benchmarks/bench_master.py [--repeat N] [--profile]"""

from __future__ import annotations

import argparse
import cProfile
import ctypes
import os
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

from cosim import kernel
from cosim.ssp import write_ssp
from vdsiflc.depth_loop import DepthLoop, default_parameters
from vdsiflc.export_contents import exported_system
from vdsiflc.fmu.builder import fmi_headers_dir
from vdsiflc.scenario import load_scenario

RECORD = ["plant.z", "plant.w", "plant.q", "plant.theta", "plant.d", "controller.u", "controller.alpha",
          "controller.scale"]
ROOT = Path(__file__).resolve().parents[2]


class Clock:
    """This thread's CPU time and the wall time since it was made."""

    def __init__(self):
        self.cpu, self.wall = time.thread_time(), time.perf_counter()

    def stop(self) -> tuple[float, float]:
        return time.thread_time() - self.cpu, time.perf_counter() - self.wall


class KernelClock:
    """The CPU and wall time of cosim's kernel calls alone (the stepping, without the run's start
    values, initialisation and result array): cosim.kernel.load answers with this wrapper."""

    def __init__(self):
        self.real, self.cpu, self.wall = kernel.load(), 0.0, 0.0

    def __call__(self, *args):
        clock = Clock()
        try:
            return self.real(*args)
        finally:
            cpu, wall = clock.stop()
            self.cpu, self.wall = self.cpu + cpu, self.wall + wall

    def __enter__(self) -> KernelClock:
        self.load, kernel.load = kernel.load, lambda: self
        return self

    def __exit__(self, *exc) -> None:
        kernel.load = self.load


def plain_fmpy_loop(scenario, fmus, h=0.01) -> tuple[float, float, float]:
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
    clock = Clock()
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
    cpu, wall = clock.stop()
    for f, _ in slaves.values():
        f.freeInstance()
    return n / cpu, n / wall, rec[-1, 3]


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

    def run(self, n: int, seed: int) -> tuple[float, float, float]:
        """Steps per second of the stepping loop in CPU time and in wall time, and the last depth."""
        out = subprocess.run([str(self.exe), str(n), "0.01", str(seed), *self.args, self.vrs], capture_output=True,
                             text=True, check=True).stdout.split()
        return float(out[0]), float(out[1]), float(out[2])


def libcosim_run(ssp: Path, n: int) -> tuple[float, float] | None:
    """Steps per second of libcosim's simulate_until in CPU time and in wall time, run in a child
    process: once libcosim has run in a process, every later cosim run in it spent about 55 ms more
    outside its kernel (its result array and frame: memory), a 1.9x whole run that was libcosim's
    doing, not cosim's. None where libcosimpy is not installed."""
    out = subprocess.run([sys.executable, __file__, "--libcosim-child", str(ssp), str(n)], capture_output=True,
                         text=True, check=True).stdout.split()
    return (float(out[0]), float(out[1])) if out else None


def libcosim_child(ssp: Path, n: int) -> tuple[float, float] | None:
    """libcosim_run's measure, in this process (0 worker threads: libcosim steps in the calling
    thread, whose CPU time is read)."""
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
    clock = Clock()
    execution.simulate_until(int(round(n * 0.01 * 1e9)))
    cpu, wall = clock.stop()
    return n / cpu, n / wall


def keep_freed_memory() -> bool:
    """Have glibc keep the memory a run frees for the next run (arrays below 32 MiB from the heap,
    the heap never trimmed), as it does in a long-lived process that runs the same case again and
    again: otherwise whether a run's 24 MB of frame and result come back as fresh pages, each
    faulted in again, depends on what the process allocated before (a Python loop or libcosim
    round), and that alone spread the whole runs of one master by 1.4-2x."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3  # malloc.h
    return bool(libc.mallopt(m_mmap_threshold, 32 * 2**20)) and bool(libc.mallopt(m_trim_threshold, 2**30))


def spread(values: list[float]) -> float:
    """The interquartile range of a master's runs over their median. Not (max - min): this VM's
    host has slow phases (up to 1.5x, with no steal time recorded) that hit one run in five or so,
    whichever master is running, and one such run would stand for the whole benchmark."""
    q1, _, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return (q3 - q1) / statistics.median(values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7, help="counted rounds (after one warm-up round)")
    parser.add_argument("--profile", action="store_true", help="also profile one native and one Python run")
    parser.add_argument("--libcosim-child", nargs=2, help=argparse.SUPPRESS)  # libcosim_run's child process
    args = parser.parse_args()
    if args.libcosim_child:
        rates = libcosim_child(Path(args.libcosim_child[0]), int(args.libcosim_child[1]))
        print(*(rates or ()))
        return
    sc = load_scenario("paper_mission")
    n = round(sc.stop_time / 0.01)
    loops = {"native": DepthLoop(record=RECORD), "native, FMI 3.0": DepthLoop(record=RECORD, fmi_version=3),
             "Python loop": DepthLoop(record=RECORD, kernel="python")}
    # label -> [(steps/s in CPU time, steps/s in wall time)], one per counted round
    rates: dict[str, list[tuple[float, float]]] = {}
    last_z = {}
    load = os.getloadavg()
    kept = keep_freed_memory()
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {name: c.fmu for name, c in loops["native"].sim.system.components.items()}
        floor = Floor(fmus, Path(tmp))
        ssp = write_ssp(exported_system(sc, default_parameters()), Path(tmp) / "loop.ssp")

        def measure(label: str) -> dict[str, tuple[float, float]]:
            if label in loops:
                with KernelClock() as k:
                    clock = Clock()
                    r = loops[label].run(sc)
                    cpu, wall = clock.stop()
                last_z[label] = r["plant.z"][-1]
                whole = {f"{label}, whole run": (n / cpu, n / wall)}
                return whole if label == "Python loop" else {**whole, f"{label}, kernel": (n / k.cpu, n / k.wall)}
            if label == "C floor":
                cpu_rate, wall_rate, last_z[label] = floor.run(n, sc.seed)
                return {label: (cpu_rate, wall_rate)}
            lib = libcosim_run(ssp, n)
            return {label: lib} if lib else {}

        masters = [*loops, "C floor", "libcosim"]
        try:
            for round_ in range(args.repeat + 1):  # round 0 warms up (imports, page faults, caches): not counted
                k = round_ % len(masters)
                for label in masters[k:] + masters[:k]:  # each master in every position in turn
                    for key, value in measure(label).items():
                        if round_:
                            rates.setdefault(key, []).append(value)
            cpu_rate, wall_rate, last_z["plain fmpy"] = plain_fmpy_loop(sc, fmus)
            rates["plain fmpy (1 run)"] = [(cpu_rate, wall_rate)]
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
    cpu = {k: statistics.median(r for r, _ in v) for k, v in rates.items()}
    wall = {k: statistics.median(w for _, w in v) for k, v in rates.items()}
    print(f"paper mission: {n} macro steps, 3 FMUs, {len(RECORD)} variables recorded per step; {args.repeat} "
          f"counted rounds in rotating order after a warm-up (plain fmpy: 1 run); load average before "
          f"{load[0]:.2f} (2 cores); freed memory kept for the next run: {kept}")
    print(f"  {'':28s} {'us/step (CPU)':>13s} {'spread':>7s} {'us/step (wall)':>15s}   runs, us/step (CPU)")
    for label, rate in cpu.items():
        runs = [r for r, _ in rates[label]]
        width = spread(runs) if len(runs) > 1 else 0.0
        slow = sum(r < rate / 1.2 for r in runs)  # runs over 1.2x the median's time
        note = ("  > 10 %" if width > 0.10 else "") + (f"  ({slow} slow)" if slow else "")
        print(f"  {label:28s} {1e6 / rate:13.3f} {width:7.1%} {1e6 / wall[label]:15.3f}   "
              f"{', '.join(f'{1e6 / r:.3f}' for r in runs)}{note}")
    same = {k: bool(v == last_z["native"]) for k, v in last_z.items()}
    print(f"  last depth equal to the native run's: {same}")
    ratios = [("cost of a step, FMI 3.0 / FMI 2.0 (kernel)", cpu["native, kernel"] / cpu["native, FMI 3.0, kernel"],
               "within 1.1"),
              ("native kernel / C floor (stepping alone)", cpu["C floor"] / cpu["native, kernel"], "<= 1.5"),
              ("native whole run / its kernel", cpu["native, kernel"] / cpu["native, whole run"], ""),
              ("Python loop / native (whole runs)", cpu["native, whole run"] / cpu["Python loop, whole run"], ">= 5"),
              ("plain fmpy / native kernel", cpu["native, kernel"] / cpu["plain fmpy (1 run)"], ">= 15")]
    if "libcosim" in cpu:
        ratios.append(("libcosim / native kernel (stepping alone)", cpu["native, kernel"] / cpu["libcosim"], ">= 3"))
    print("ratios of the cost of a step (CPU time, medians):")
    for label, value, target in ratios:
        print(f"  {label:46s} {value:6.2f}" + (f"   (target {target})" if target else ""))


if __name__ == "__main__":
    main()
