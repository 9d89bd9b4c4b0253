"""Results written at the speed of the simulation: the compiled CSV writer gives fmpy's text
byte for byte, the figure's decimation keeps every extremum, and the .mat files read back."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
from fmpy.util import write_csv

from cosim.results import load_csv, save_csv
from vdsiflc.formats import save_mat
from vdsiflc.plots import envelope


def awkward(n: int = 5000) -> np.ndarray:
    """Columns that exercise every branch of a float's repr."""
    rng = np.random.default_rng(7)
    r = np.zeros(n, dtype=[("time", "f8"), ("a.x", "f8"), ("b.y", "f8"), ("c.z", "f8")])
    r["time"] = 0.01 * np.arange(n)
    r["a.x"] = rng.standard_normal(n) * 10.0 ** rng.integers(-320, 300, n)
    special = np.array([0.0, -0.0, 1e16, 1e15, 1e-5, 1e-4, 5e-324, 1.7976931348623157e308, np.nan, np.inf, -np.inf,
                        0.1, 2 / 3, 20.0, 9999999999999998.0, 123456789.0])
    r["b.y"] = np.resize(special, n)
    r["c.z"] = rng.integers(-5, 5, n).astype(float)
    return r


def test_the_compiled_writer_gives_fmpys_text_byte_for_byte(tmp_path):
    r = awkward()
    write_csv(str(tmp_path / "fmpy.csv"), r)  # the reference: fmpy's per-value writer
    save_csv(r, tmp_path / "ours.csv")
    assert (tmp_path / "ours.csv").read_bytes() == (tmp_path / "fmpy.csv").read_bytes()
    back = load_csv(tmp_path / "ours.csv")
    for name in r.dtype.names:
        np.testing.assert_array_equal(back[name], r[name])  # every value reads back exactly


def test_an_empty_result_is_its_header(tmp_path):
    r = np.zeros(0, dtype=[("time", "f8"), ("x.y", "f8")])
    assert save_csv(r, tmp_path / "e.csv").read_bytes() == b'"time","x.y"\n'


def test_the_envelope_keeps_every_extremum_and_the_ends():
    t = np.linspace(0, 1440, 144001)
    y = np.sin(t / 7) + (np.arange(len(t)) == 77777) * 5.0 - (np.arange(len(t)) == 123) * 3.0  # two spikes
    te, ye = envelope(t, y, buckets=1000)
    assert len(te) <= 2002 and np.all(np.diff(te) > 0)
    assert ye.max() == y.max() and ye.min() == y.min() and te[np.argmax(ye)] == t[77777]
    assert (te[0], te[-1]) == (t[0], t[-1])
    # only real samples
    assert set(zip(te.tolist(), ye.tolist(), strict=True)) <= set(zip(t.tolist(), y.tolist(), strict=True))
    short = np.arange(10.0)
    assert envelope(short, short)[0] is short


@pytest.mark.parametrize("n", [1, 1000])
def test_mat_files_hold_every_column(tmp_path, n):
    r = awkward(n)
    save_mat(r, tmp_path / "r.mat")
    m = scipy.io.loadmat(str(tmp_path / "r.mat"))
    assert [str(x[0]) for x in m["names"].ravel()] == list(r.dtype.names)  # a cell array of char
    for name in r.dtype.names:
        np.testing.assert_array_equal(m[name.replace(".", "_")].ravel(), r[name])
