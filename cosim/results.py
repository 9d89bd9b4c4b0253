"""Results of a run: a numpy structured array with a 'time' column. CSV in fmpy's format (the
text of fmpy.util.write_csv: quoted names, then every value as Python's shortest repr), so files
read back with fmpy.util.read_csv and compare with FMI cross-check tools."""

from __future__ import annotations

from importlib.util import find_spec
from pathlib import Path

import numpy as np
from fmpy.util import read_csv, write_csv

from cosim.base.output_file import head
from cosim.base.result_folders import replaced

CHUNK_ROWS = 65_536  # rows formatted at a time: the text of a long run is never held whole
CSV_BYTES_PER_VALUE = 20  # a double's shortest repr and its comma, typically (for a disk check, not a bound)


def csv_size(rows: int, columns: int) -> int:
    """About how many bytes the CSV of a result of rows x columns (the time column included) takes."""
    return rows * columns * CSV_BYTES_PER_VALUE


def _csv_chunks(result: np.ndarray):
    """The text fmpy.util.write_csv writes for a result of float64 columns, formatted in C
    (cosim/_csv.c: Python's shortest round-trip repr of each value, which is what str() of a
    numpy float64 gives), without a Python object per value, CHUNK_ROWS rows at a time."""
    from cosim import _csv

    names = result.dtype.names
    yield (",".join(f'"{n}"' for n in names) + "\n").encode()
    for start in range(0, len(result), CHUNK_ROWS):
        part = result[start:start + CHUNK_ROWS]
        rows = np.ascontiguousarray(np.column_stack([part[n] for n in names]), dtype=np.float64)
        yield _csv.format_rows(rows, len(names))


def save_csv(result: np.ndarray, path: str | Path) -> Path:
    """results as CSV, written to a temporary name and renamed (a complete file or none).
    Float64 columns take the compiled formatter; anything else, or a package installed without
    its extensions, fmpy's own writer (the same text, slower)."""
    path = Path(path)
    try:
        fast = all(result.dtype[n] == np.float64 for n in result.dtype.names) and find_spec("cosim._csv")
    except ImportError:
        fast = False
    with replaced(path) as tmp:
        if fast:
            with open(tmp, "wb") as f:
                for chunk in _csv_chunks(result):
                    f.write(chunk)
        else:
            write_csv(str(tmp), result)
    return path


def written_as_results(path: str | Path) -> bool:
    """Whether path reads as a result CSV of save_csv's (or fmpy's write_csv's) form: a header of
    quoted names, "time" first, then rows of as many numbers: the file rule's test before
    `cosim --output-file` replaces a file (cosim.base.output_file)."""
    lines = head(Path(path), 1 << 16).split(b"\n")
    names = lines[0].split(b",")
    if names[0] != b'"time"' or not all(len(n) > 2 and n.startswith(b'"') and n.endswith(b'"') for n in names):
        return False
    for row in lines[1:-1][:3]:  # whole lines only: the last one read may be cut
        fields = row.split(b",")
        try:
            [float(f) for f in fields]
        except ValueError:
            return False
        if len(fields) != len(names):
            return False
    return True


def load_csv(path: str | Path) -> np.ndarray:
    return read_csv(str(path))
