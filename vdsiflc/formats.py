"""File formats the commands write beside the CSV results: strict JSON (no NaN or Infinity) and
MATLAB .mat files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cosim.base.result_folders import replaced


def strict_json(value):
    """value with every non-finite float as None (JSON has no Infinity or NaN); the metrics
    say separately whether a step settled."""
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def save_mat(result, path: Path) -> Path:
    """A result for MATLAB (scipy.io.savemat, format 5): one column vector per variable, named
    as in the CSV with '.' as '_' (MATLAB names), and `names`, the CSV names in that order."""
    from scipy.io import savemat

    names = list(result.dtype.names)
    data = {n.replace(".", "_"): result[n].reshape(-1, 1) for n in names}
    data["names"] = np.array(names, dtype=object)
    with replaced(path) as tmp, open(tmp, "wb") as f:
        savemat(f, data, do_compression=False, oned_as="column")
    return path
