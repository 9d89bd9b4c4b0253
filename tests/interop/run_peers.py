"""Run an export's archives (`vdsiflc export`: uuv_depth_loop.ssp, SSP 1.0 with the FMI 2.0
FMUs, and uuv_depth_loop_fmi3.ssp, SSP 2.0 with the FMI 3.0 FMUs) unmodified in the peer
masters that are not part of the test run, and compare each with cosim's Jacobi run:

    python tests/interop/run_peers.py [EXPORT_DIR] [--omsimulator PATH/TO/OMSimulator]

- OMSimulator (built from source, docs/export.md): its command-line tool with only the stop
  time given (it does not take it from the file), results as .mat (full precision), compared at
  the exact times it writes (each is written twice: the later row). Where it refuses the SSP
  2.0 archive, the same archive with the SSP 1.0 type names is tried, to tell the cause.
- fmpy's own SSP master (fmpy.ssp.simulate_ssp), with the archive's parameter sets passed by
  hand, since it does not read the bindings; and the export's run_with_fmpy.py.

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
from fmpy.util import read_csv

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
        where = (f"{len(differ)} points differ, from t = {ref['time'][differ[0]]:g} to {ref['time'][differ[-1]]:g} s"
                 if len(differ) else "identical")
        print(f"  {name:16s} max |diff| = {diff.max():.3g}  ({where})")


def _errors(text: str, most: int = 3) -> str:
    lines = list(dict.fromkeys(line.strip() for line in text.splitlines() if line.startswith(("error", "terminate"))))
    more = f"\n    ... {len(lines) - most} more" if len(lines) > most else ""
    return "\n".join(f"    {line}" for line in lines[:most]) + more


def omsimulator(tool: str, ssp: Path, stop: float, step: float, ref: np.ndarray) -> bool:
    """OMSimulator's run of ssp against ref, at the exact times it writes; False if it failed."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [tool, str(ssp.resolve()), f"--stopTime={stop:g}", "--resultFile=res.mat"]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        elapsed = time.perf_counter() - t0
        print(f"$ {' '.join(cmd[:1] + [ssp.name] + cmd[2:])}\n  exit {done.returncode}, {elapsed:.2f} s")
        if done.returncode != 0 or not (Path(tmp) / "res.mat").is_file():
            print(_errors(done.stdout + done.stderr))
            return False
        r = read_dymola_mat(Path(tmp) / "res.mat")
    prefix = next(k for k in r if k.endswith(".plant.z"))[: -len("plant.z")]
    t = r["time"]
    keep = np.r_[np.flatnonzero(np.diff(t) != 0), len(t) - 1]  # each time is written twice: the later row
    t = t[keep]
    print(f"  {len(r['time'])} rows, {len(t)} distinct times (cosim: {len(ref)} points)")
    n = min(len(t), len(ref))
    compare("OMSimulator vs cosim --method jacobi, point by point", t[:n],
            {name: r[prefix + name][keep][:n] for name in SIGNALS}, ref[:n])
    for i in range(n, len(t)):  # what it writes beyond cosim's points
        print(f"  extra point {i}: t = {float(t[i])!r} after a step of {t[i] - t[i - 1]:.3g} s from "
              f"t = {float(t[i - 1])!r}; "
              + ", ".join(f"{name} - cosim's last = {r[prefix + name][keep][i] - ref[name][-1]:.3g}"
                          for name in ("plant.z", "plant.q")))
    return True


def with_ssp1_type_names(ssp: Path, folder: Path) -> Path:
    """A copy of an SSP 2.0 archive whose type elements carry the SSP 1.0 names (Real, Integer)."""
    out = folder / f"{ssp.stem}_ssp1_types.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.endswith((".ssd", ".ssv")):
                for new, old in (("Real", "Float64"), ("Integer", "Int32")):
                    data = data.replace(f":{old} ".encode(), f":{new} ".encode()).replace(
                        f":{old}/".encode(), f":{new}/".encode())
            dst.writestr(info, data)
    return out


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


def fmpy_script(export_dir: Path, ssp: Path, ref: np.ndarray) -> None:
    """The export's run_with_fmpy.py (fmpy alone, the Jacobi masters' way)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(export_dir / "run_with_fmpy.py"), str(ssp), "--output", f"{tmp}/r.csv"],
                       check=True, capture_output=True)
        elapsed = time.perf_counter() - t0
        r = read_csv(f"{tmp}/r.csv")
    print(f"run_with_fmpy.py: {elapsed:.2f} s")
    compare("run_with_fmpy.py vs cosim --method jacobi", r["time"], {n: r[n] for n in SIGNALS}, ref)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("export_dir", nargs="?", default="build/export")
    p.add_argument("--omsimulator", help="the OMSimulator command-line tool")
    args = p.parse_args()
    export_dir = Path(args.export_dir)
    ssp, ssp2 = export_dir / "uuv_depth_loop.ssp", export_dir / "uuv_depth_loop_fmi3.ssp"
    system = read_ssp(ssp)
    stop, step = system.experiment.stop_time, system.experiment.step
    ref = simulate(system, stop, step, method="jacobi", record=SIGNALS)
    print(f"{ssp}: 0 to {stop:g} s at {step:g} s")
    ref2 = simulate(read_ssp(ssp2), stop, step, method="jacobi", record=SIGNALS)
    print(f"cosim --method jacobi on {ssp2.name} (SSP 2.0, FMI 3.0): "
          + ("identical to" if all(np.array_equal(ref[n], ref2[n]) for n in ref.dtype.names) else "differs from")
          + f" {ssp.name}")
    if args.omsimulator:
        omsimulator(args.omsimulator, ssp, stop, step, ref)
        if not omsimulator(args.omsimulator, ssp2, stop, step, ref):
            with tempfile.TemporaryDirectory() as tmp:
                print("  the same archive with the SSP 1.0 type names (Real, Integer):")
                omsimulator(args.omsimulator, with_ssp1_type_names(ssp2, Path(tmp)), stop, step, ref)
    fmpy_ssp(ssp, stop, step, ref)
    fmpy_script(export_dir, ssp, ref)
    return 0


if __name__ == "__main__":
    sys.exit(main())
