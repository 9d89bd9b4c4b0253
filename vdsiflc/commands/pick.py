"""`vdsiflc pick`: one solution from a run's Pareto set (vdsiflc.tuning.selection), written as an
.ssv; into the run folder, it joins the files its marker lists."""

from __future__ import annotations

import os
from pathlib import Path, PurePosixPath

from cosim.base.output_file import OutputFile
from cosim.base.refusal import Refusal
from cosim.base.result_folders import listed, register
from cosim.ssp.ssv import stamped, written_here
from vdsiflc.tuning.pareto import read_pareto
from vdsiflc.tuning.selection import choose, parse_pairs

__all__ = ["parse_pairs", "pick", "write_pick"]


def pick(run_dir: Path, index: int | None = None, weights: dict | None = None, bounds: dict | None = None) -> dict:
    rows = read_pareto(run_dir)
    if not rows:
        raise Refusal(f"{run_dir}/pareto.csv holds no solution")
    return choose(rows, index, weights, bounds)


def pick_output(run_dir: Path, out: Path, option: str = "--out") -> OutputFile:
    """Where the picked .ssv may go (cosim.base.output_file's rule): never a file of the run itself
    (pareto.csv, its solutions, its checkpoint: what the run is made of), never a file that is
    not an .ssv of ours. The run's own are every file its marker lists but the picks, which are
    .ssv files at its top."""
    files = listed(run_dir)
    picks = {f for f in files if PurePosixPath(f).parent == PurePosixPath(".") and f.endswith(".ssv")}
    own = [Path(run_dir) / f for f in files - picks]
    earlier = {os.path.realpath(Path(run_dir) / f) for f in picks}  # picks the marker lists, of any version
    ours = lambda path: written_here(path) or os.path.realpath(path) in earlier
    return OutputFile(Path(out), option, "an .ssv parameter set", ours, (Path(run_dir) / "pareto.csv", *own),
                      "vdsiflc")


def write_pick(run_dir: Path, row: dict, out: Path) -> Path:
    """The picked solution's .ssv at out (checked by pick_output); written into the run folder,
    it joins the files its marker lists (so that the run can still be replaced or resumed)."""
    source = Path(run_dir) / "solutions" / f"solution_{row['#']:02d}.ssv"
    output = pick_output(run_dir, out)
    output.check()
    if Path(out).resolve().parent == Path(run_dir).resolve() and listed(run_dir):
        register(run_dir, Path(out).name)
    with output.write() as tmp:
        tmp.write_bytes(stamped(source))  # known as ours the next time, whichever version wrote the run
    return out
