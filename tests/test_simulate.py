"""`vdsiflc simulate` on the paper mission with the default parameters: the files it writes,
and metrics of the magnitude docs/models.md 3 and the paper's Tables 6-7 describe."""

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


def test_metrics_against_the_papers_table_6_and_7(paper_run):
    """Against the paper's own numbers (models/paper/tables.toml, read here with tomllib), with
    the differences docs/paper.md documents held to what it says."""
    import tomllib

    from vdsiflc.paths import MODELS

    paper = tomllib.loads((MODELS / "paper" / "tables.toml").read_text())
    t6, t7 = paper["table6"], paper["table7"]
    out, _ = paper_run
    m = json.loads((out / "metrics.json").read_text())
    vd, base = m["VD-SIFLC"], m["SIFLC-B"]
    for i, blk in enumerate(vd["blocks"]):
        # the sign of each extremum is the paper's: dives pitch nose down, the ascent nose up
        assert np.sign(blk["q_extremum"]) == np.sign(t6["q_extremum_vdsiflc"][i])
        assert np.sign(blk["theta_extremum_deg"]) == np.sign(t6["theta_extremum_deg_vdsiflc"][i])
        # the pitch angle peaks lower than the paper's (docs/paper.md), but not by half
        assert 0.5 < abs(blk["theta_extremum_deg"]) / abs(t6["theta_extremum_deg_vdsiflc"][i]) < 1.0
    for i in (0, 1, 3):  # the dives; the paper's ascent (step 3, 69 s) is the open asymmetry of docs/paper.md
        assert vd["blocks"][i]["settling_time"] == pytest.approx(t6["settling_time_vdsiflc"][i], rel=0.2)
        assert vd["blocks"][i]["q_extremum"] == pytest.approx(t6["q_extremum_vdsiflc"][i], rel=0.05)
    for v, b in zip(vd["blocks"], base["blocks"], strict=True):
        assert abs(v["q_extremum"]) < abs(b["q_extremum"])  # VD-SIFLC's pitch-rate peak is below SIFLC-B's
    assert vd["log_itae"] == pytest.approx(t6["log_itae_vdsiflc"], abs=1.5)  # ours is ~e^1.2 smaller
    # at the stated internal-wave strength our ISE is about 100 x below Table 7's (docs/models.md 1.2)
    ratios = [w["ise"] / p for w, p in zip(vd["ise_q"], t7["ise_q_vdsiflc"], strict=True)]
    assert len(ratios) == 4 and all(1 / 300 < r < 1 / 30 for r in ratios), ratios


@pytest.mark.parametrize("args,words", [
    (["--scenario", "nope"], "no scenario 'nope' (known: paper_mission, tuning)"),
    (["--set", "nope=1"], "controller has no variable 'nope'"),
    (["--set", "alpha3=2.5", "--scenario", "tuning"], "--set alpha3 = 2.5: outside the declared range [0, 2]"),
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
    assert (outs["3"] / "results.csv").read_bytes() == (outs["2"] / "results.csv").read_bytes()
    metrics = {v: json.loads((outs[v] / "metrics.json").read_text()) for v in outs}
    assert [metrics[v]["parameters"].pop("fmi_version") for v in ("2", "3")] == [2, 3]  # the one thing that differs
    assert metrics["3"] == metrics["2"]
    bad = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--fmi", "4"], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr
