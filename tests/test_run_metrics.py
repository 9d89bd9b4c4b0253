"""metrics.json describes the run that happened: a mission changed by --set is measured as it
ran, z_initial starts the vehicle where it says, the file is strict JSON (no Infinity, no NaN)
recording the scenario and the parameters given, and its numbers hold no rounding artefacts."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_runs import SHORT, metrics, vdsiflc
from fmu_driver import cli_refused


def test_a_mission_set_by_set_is_measured_as_it_ran(tmp_path, short_scenario):
    from fmpy.util import read_csv

    from vdsiflc.metrics import settling_time

    out = tmp_path / "set"
    done = vdsiflc("simulate", "--scenario", short_scenario, "--no-baseline", "--set", "mission.ref_depth[1]=30",
                   "--out", out)
    assert done.returncode == 0, done.stderr
    block = metrics(out)["VD-SIFLC"]["blocks"][0]
    r = read_csv(str(out / "results.csv"))
    assert block["z_ref"] == 30.0 and np.all(r["mission.z_ref"] == 30.0)
    # the same dive from a scenario file that says 30 m, and the band of 2 % of 30 m on the recorded error
    (tmp_path / "thirty.toml").write_text(SHORT.replace("depths = [20.0]", "depths = [30.0]"))
    other = tmp_path / "file"
    assert vdsiflc("simulate", "--scenario", tmp_path / "thirty.toml", "--no-baseline", "--out", other).returncode == 0
    assert metrics(other)["VD-SIFLC"]["blocks"][0] == block
    direct = settling_time(r["time"], r["mission.z_ref"] - r["plant.z"], 0.0, 10.0, 30.0)
    assert block["settling_time"] == (None if direct == float("inf") else direct)
    assert metrics(out)["start_values"]["VD-SIFLC"]["mission.ref_depth[1]"] == 30.0


def test_z_initial_sets_the_vehicle_start_depth_too(tmp_path):
    from fmpy.util import read_csv

    sc = tmp_path / "deep.toml"
    sc.write_text("z_initial = 20.0\n" + SHORT.replace("depths = [20.0]", "depths = [25.0]"))
    out = tmp_path / "o"
    assert vdsiflc("simulate", "--scenario", sc, "--no-baseline", "--out", out).returncode == 0
    r = read_csv(str(out / "results.csv"))
    assert r["plant.z"][0] == 20.0  # the vehicle starts at 20 m
    block = metrics(out)["VD-SIFLC"]["blocks"][0]
    assert block["ref_before"] == 20.0 and block["z_ref"] == 25.0  # a 5 m step
    start = metrics(out)["start_values"]["VD-SIFLC"]
    assert start["controller.z_initial"] == 20.0 and start["plant.x0[4]"] == 20.0
    both = tmp_path / "both.toml"
    both.write_text(SHORT + "[plant]\n\"x0[4]\" = 3.0\n")
    cli_refused(vdsiflc("simulate", "--scenario", both, "--out", out), "[plant] x0[4]", "z_initial")


def test_metrics_json_is_strict_and_records_where_it_came_from(tmp_path, short_scenario):
    # 10 s: the 20 m step cannot settle
    done = vdsiflc("simulate", "--scenario", short_scenario, "--no-baseline", "--set", "k=2", "--out",
                   tmp_path / "out")
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "out" / "metrics.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    m = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    block = m["VD-SIFLC"]["blocks"][0]
    assert block["settling_time"] is None and block["settled"] is False
    assert m["scenario"]["stop_time"] == 10.0 and m["scenario"]["seed"] == 3
    assert m["parameters"]["given"] == {"k": 2.0}
    assert "SIFLC-B" not in done.stdout  # --no-baseline: no word of the baseline


def test_summaries_hold_no_rounding_artefacts(tmp_path):
    out = tmp_path / "o"
    assert vdsiflc("simulate", "--scenario", "tuning", "--no-baseline", "--out", out).returncode == 0
    ts = metrics(out)["VD-SIFLC"]["blocks"][0]["settling_time"]
    assert ts == round(ts, 2) and len(repr(ts)) <= 8, ts  # a time on the 0.01 s grid, e.g. 37.7
