"""Run uuv_depth_loop.ssp (SSP 1.0, FMI 2.0 co-simulation FMUs) with fmpy alone, as the fixed-step
Jacobi masters do (cosim --method jacobi, libcosim, OMSimulator), bit for bit:

    python run_with_fmpy.py uuv_depth_loop.ssp [--stop 1440] [--output results.csv]

Needs fmpy and numpy only. Every component gets the start values its ParameterBinding names
before initialisation; the connections are propagated at the start time in initialisation
mode; then at every communication point t_k = start + k h each component's inputs are set
from the outputs at t_k and every component steps from t_k by h. Each row holds the outputs at
its time, the first at the start time.

fmpy's own SSP master, fmpy.ssp.simulate_ssp (0.3), cannot give these results: it applies no
ParameterBindings (a parameter_set of 'component.name' parameters must be passed), takes
neither the stop time nor the step from the file, starts every connector at 0 (the controller's
first step sees depth 0 and reference 0) and labels each row with the time before its step.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.util import write_csv

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
OSP_STEP = ".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm"


def start_values(folder: Path, component: ET.Element) -> dict[str, tuple[str, str]]:
    """name -> (type, value text) of the .ssv files bound to the component."""
    values = {}
    for binding in component.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        for p in ET.parse(folder / binding.get("source")).getroot().iterfind("ssv:Parameters/ssv:Parameter", NS):
            typed = p[0]
            values[p.get("name")] = (typed.tag.rpartition("}")[2], typed.get("value"))
    return values


class Component:
    """One FMU, instantiated and given its start values."""

    def __init__(self, folder: Path, element: ET.Element, start: float, stop: float):
        fmu = str(folder / element.get("source"))
        md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.unzipped = extract(fmu)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipped, instanceName=element.get("name"),
                             modelIdentifier=md.coSimulation.modelIdentifier)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=start, stopTime=stop)
        for name, (kind, text) in start_values(folder, element).items():
            if kind in ("Real", "Float64"):
                self.fmu.setReal([self.vr[name]], [float(text)])
            elif kind in ("Integer", "Int32"):
                self.fmu.setInteger([self.vr[name]], [int(text)])
            else:
                self.fmu.setBoolean([self.vr[name]], [text in ("true", "1")])
        self.fmu.enterInitializationMode()

    def get(self, name: str) -> float:
        return self.fmu.getReal([self.vr[name]])[0]

    def set(self, name: str, value: float) -> None:
        self.fmu.setReal([self.vr[name]], [value])


def run(ssp: Path, stop: float | None = None) -> np.ndarray:
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(ssp) as zf:
        zf.extractall(tmp)
        folder = Path(tmp)
        root = ET.parse(folder / "SystemStructure.ssd").getroot()
        experiment = root.find("ssd:DefaultExperiment", NS)
        start, step = float(experiment.get("startTime", "0")), float(root.find(OSP_STEP).get("baseStepSize"))
        stop = float(experiment.get("stopTime")) if stop is None else stop
        comps = {e.get("name"): Component(folder, e, start, stop)
                 for e in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)}
        links = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
                 for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NS)]
        for _ in comps:  # at the start time: a chain of n components settles in n passes
            for src, out, dst, inp in links:
                comps[dst].set(inp, comps[src].get(out))
        for c in comps.values():
            c.fmu.exitInitializationMode()
        columns = [(name, out) for name, c in comps.items() for out in c.outputs]
        n = round((stop - start) / step)
        rows = np.zeros(n + 1, dtype=[("time", "f8")] + [(f"{name}.{out}", "f8") for name, out in columns])
        for k in range(n + 1):
            t = start + k * step
            rows[k] = (t, *(comps[name].get(out) for name, out in columns))
            if k == n:
                break
            values = [comps[src].get(out) for src, out, _, _ in links]  # every input from the outputs at t
            for (_, _, dst, inp), value in zip(links, values, strict=True):
                comps[dst].set(inp, value)
            for c in comps.values():
                c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        for c in comps.values():
            c.fmu.terminate()
            c.fmu.freeInstance()
            shutil.rmtree(c.unzipped, ignore_errors=True)
    return rows


def refused_output(output: Path, ssp: Path) -> str | None:
    """Why --output must not be written, or None: the rule cosim's own file options follow. Never
    the archive (nor a link to it), never a folder or a device, never a file that is not a result
    CSV (fmpy's form: a header of quoted names, "time" first)."""
    if output.is_dir():
        return "this is a folder; give a file name"
    if not output.exists():
        return None if output.resolve().parent.is_dir() else f"the folder {output.resolve().parent} does not exist"
    if os.path.samefile(output, ssp):
        return f"this is {ssp}, the archive this run reads"
    if not output.is_file():
        return "not a regular file"
    with open(output, "rb") as f:
        if not f.readline().startswith(b'"time"'):
            return "the file is there and is not a result CSV; choose another name, or remove it if it is not needed"
    return None


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("ssp", type=Path)
    p.add_argument("--stop", type=float, help="stop time (default: the file's DefaultExperiment)")
    p.add_argument("--output", type=Path, default=Path("results_fmpy.csv"),
                   help="the result CSV (default results_fmpy.csv; an earlier result is replaced, nothing else)")
    args = p.parse_args()
    why = refused_output(args.output, args.ssp)
    if why:
        print(f"run_with_fmpy.py: --output {args.output}: {why} (nothing was written)", file=sys.stderr)
        return 2
    rows = run(args.ssp, args.stop)
    fd, tmp = tempfile.mkstemp(prefix=f".{args.output.name}.partial-", suffix=".csv", dir=args.output.resolve().parent)
    os.close(fd)
    try:  # written whole: a reader never sees half a file under the name
        write_csv(tmp, rows)
        os.replace(tmp, args.output)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    print(f"{args.output}: written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
