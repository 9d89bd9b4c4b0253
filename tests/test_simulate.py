"""`vdsiflc simulate` on the paper mission with the default parameters: the files it writes,
and metrics of the magnitude SPEC 3 and the paper's Tables 6-7 describe."""

import json
import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("simulate")
    proc = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--out", str(out), "--format", "mat"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_writes_results_figure_and_metrics(paper_run):
    out, proc = paper_run
    result = read_csv(str(out / "results.csv"))
    assert result.dtype.names[0] == "time" and len(result) == 144001
    assert {"mission.z_ref", "plant.z", "plant.q", "plant.theta", "controller.u"} <= set(result.dtype.names)
    assert (out / "mission.png").stat().st_size > 50_000
    # --format mat: the same runs for MATLAB, beside the CSV files
    import scipy.io
    for stem in ("results", "results_siflc_b"):
        csv, mat = read_csv(str(out / f"{stem}.csv")), scipy.io.loadmat(str(out / f"{stem}.mat"))
        assert [str(x[0]) for x in mat["names"].ravel()] == list(csv.dtype.names)
        for name in csv.dtype.names:
            np.testing.assert_array_equal(mat[name.replace(".", "_")].ravel(), csv[name])
    assert str(out / "metrics.json") in proc.stdout
    assert "38.01" in proc.stdout  # the paper's settling time printed next to ours
    assert "x real time" in proc.stderr  # progress


def test_metrics_have_the_papers_magnitude(paper_run):
    out, _ = paper_run
    m = json.loads((out / "metrics.json").read_text())
    vd, base = m["VD-SIFLC"], m["SIFLC-B"]
    signs = [-1, -1, 1, -1]  # dives pitch nose down (q, theta < 0), the ascent nose up
    for blk, calm, sign in zip(vd["blocks"], m["VD-SIFLC calm"]["blocks"], signs):
        assert 30.0 < blk["settling_time"] < 45.0  # paper Table 6: 32.9-69.0 s
        assert 30.0 < calm["settling_time"] < 45.0
        assert np.sign(blk["q_extremum"]) == sign and 0.5 < abs(blk["q_extremum"]) < 0.9  # paper 0.64-0.72
        assert np.sign(blk["theta_extremum_deg"]) == sign and 5 < abs(blk["theta_extremum_deg"]) < 15
    for v, b in zip(vd["blocks"], base["blocks"]):
        assert abs(v["q_extremum"]) < 0.7 * abs(b["q_extremum"])  # VD-SIFLC's smaller pitch-rate peak
    assert 12.5 < vd["log_itae"] < 15.5  # paper e^14.53
    assert len(vd["ise_q"]) == 4 and all(0 < w["ise"] < 0.2 for w in vd["ise_q"])


@pytest.mark.parametrize("args,words", [
    (["--scenario", "nope"], "no scenario 'nope' (known: paper_mission, tuning)"),
    (["--set", "nope=1"], "controller has no variable 'nope'"),
    (["--set", "alpha3=2.5", "--scenario", "tuning"], "'alpha3' = 2.5 is outside its domain [0, 2]"),
    (["--set", "k"], "expected name=value"),
    (["--step", "0.02", "--scenario", "tuning"], None),  # any step: the controller samples every 0.01 s
])
def test_bad_input_is_reported_without_a_traceback(tmp_path, args, words):
    proc = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--no-baseline", "--out", str(tmp_path),
                           *args], capture_output=True, text=True, timeout=300)
    if words is None:
        assert proc.returncode == 0, proc.stderr
        return
    assert proc.returncode == 2 and words in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_simulate_with_the_fmi3_fmus_writes_the_same_results(tmp_path):
    outs = {}
    for version in ("2", "3"):
        outs[version] = tmp_path / version
        proc = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--scenario", "tuning", "--no-baseline",
                               "--fmi", version, "--out", str(outs[version])], capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr
    for name in ("results.csv", "metrics.json"):
        assert (outs["3"] / name).read_bytes() == (outs["2"] / name).read_bytes(), name
    bad = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--fmi", "4"], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr
