"""Run an exported uuv_depth_loop.ssp (`vdsiflc export`) unmodified in the peer masters that
are not part of the test run, and compare each with cosim's Jacobi run of the same file:

    python tests/interop/run_peers.py [EXPORT_DIR] [--omsimulator PATH/TO/OMSimulator]

- OMSimulator (built from source, docs/handoff.md): its command-line tool with only the stop
  time given (it does not take it from the file), results as .mat (full precision).
- fmpy's own SSP master (fmpy.ssp.simulate_ssp), with the archive's parameter sets passed by
  hand, since it does not read the bindings.

libcosim is compared in the test run (tests/test_export.py). Prints, per signal, the largest
difference and the first communication point where the results differ.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import scipy.io

from cosim.simulation import simulate
from cosim.ssp import read_ssp, read_ssv

SIGNALS = ["plant.z", "plant.q", "controller.u", "mission.z_ref"]


def read_dymola_mat(path: Path) -> dict[str, np.ndarray]:
    """A result in the Dymola 'binTrans' MAT layout that OMSimulator writes: {name: values}."""
    m = scipy.io.loadmat(str(path), chars_as_strings=False)
    names = ["".join(m["name"][:, j]).strip("\x00 ") for j in range(m["name"].shape[1])]
    out = {}
    for j, name in enumerate(names):
        matrix, column = int(m["dataInfo"][0, j]), int(m["dataInfo"][1, j])
        data = m[f"data_{matrix or 2}"]
        out[name] = np.sign(column) * data[abs(column) - 1, :]
    return out


def compare(label: str, times: np.ndarray, values: dict, ref: np.ndarray) -> None:
    print(f"{label}: {len(times)} points; max |t - t_k| = {np.max(np.abs(times - ref['time'])):.3g} s")
    for name in SIGNALS:
        if name not in values:
            continue
        diff = np.abs(values[name] - ref[name])
        differ = np.flatnonzero(diff)
        where = (f"first at t = {ref['time'][differ[0]]:g} s, {len(differ)} points differ" if len(differ)
                 else "identical")
        print(f"  {name:16s} max |diff| = {diff.max():.3g}  ({where})")


def omsimulator(tool: str, ssp: Path, stop: float, step: float, ref: np.ndarray) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [tool, str(ssp.resolve()), f"--stopTime={stop:g}", "--resultFile=res.mat"]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        elapsed = time.perf_counter() - t0
        print(f"$ {' '.join(cmd[:1] + [ssp.name] + cmd[2:])}\n  exit {done.returncode}, {elapsed:.2f} s")
        if done.returncode != 0:
            print(done.stdout[-2000:], done.stderr[-2000:])
            return
        r = read_dymola_mat(Path(tmp) / "res.mat")
    prefix = next(k for k in r if k.endswith(".plant.z"))[: -len("plant.z")]
    k = np.rint(r["time"] / step).astype(int)
    last = np.r_[np.flatnonzero(np.diff(k)), len(k) - 1]  # it writes each point twice: keep the later row
    assert np.array_equal(k[last], np.arange(len(last))), "not one row per communication point"
    compare("OMSimulator vs cosim --method jacobi", r["time"][last], {n: r[prefix + n][last] for n in SIGNALS}, ref)


def fmpy_ssp(ssp: Path, stop: float, step: float, ref: np.ndarray) -> None:
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    parameters = []
    with zipfile.ZipFile(ssp) as zf, tempfile.TemporaryDirectory() as tmp:
        for member in zf.namelist():
            if member.endswith(".ssv"):
                component = Path(member).stem
                for name, value in read_ssv(zf.extract(member, tmp)).items():
                    parameters.append(Parameter(name=f"{component}.{name}", value=value))
    t0 = time.perf_counter()
    r = simulate_ssp(str(ssp), stop_time=stop, step_size=step, parameter_set=ParameterSet(parameters=parameters))
    print(f"fmpy.ssp.simulate_ssp: {time.perf_counter() - t0:.2f} s, {len(r)} steps to t = {r['time'][-1]:.15g} + "
          f"{step:g} (row k holds the outputs after the step from t_k, labelled t_k; it steps while t < stop)")
    # relabel: the outputs after the step from t_k belong to t_{k+1}; row 0 has no fmpy value
    values = {n: np.r_[ref[n][0], r[n][:len(ref) - 1]] for n in SIGNALS}
    compare("fmpy.ssp vs cosim --method jacobi (rows relabelled)", ref["time"], values, ref)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("export_dir", nargs="?", default="build/export")
    p.add_argument("--omsimulator", help="the OMSimulator command-line tool")
    args = p.parse_args()
    ssp = Path(args.export_dir) / "uuv_depth_loop.ssp"
    system = read_ssp(ssp)
    stop, step = system.experiment.stop_time, system.experiment.step
    ref = simulate(system, stop, step, method="jacobi", record=SIGNALS)
    print(f"{ssp}: 0 to {stop:g} s at {step:g} s")
    if args.omsimulator:
        omsimulator(args.omsimulator, ssp, stop, step, ref)
    fmpy_ssp(ssp, stop, step, ref)
    return 0


if __name__ == "__main__":
    sys.exit(main())
