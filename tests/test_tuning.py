"""NSGA-II tuning through the real FMUs: a small run's Pareto set is within bounds and
non-dominated, and its objective values are what `vdsiflc simulate` gives for the
solutions' .ssv files; a killed run resumes to the same result; the local pool, the serial
backend and a Dask LocalCluster agree; failing candidates and dying workers are survived."""

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vdsiflc.tuning.config import load_config

TUNE = [sys.executable, "-m", "vdsiflc.cli", "tune"]


def tune(out, *args, env=None, check=True):
    proc = subprocess.run([*TUNE, "--out", str(out), *args], capture_output=True, text=True, timeout=900,
                          env={**os.environ, **(env or {})})
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def rows(run_dir):
    with open(run_dir / "pareto.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune")
    proc = tune(out, "--pop", "12", "--gens", "4", "--seed", "5", "--workers", "2")
    return out, proc


def test_small_run_front_is_within_bounds_and_non_dominated(small_run):
    out, proc = small_run
    front = rows(out)
    assert len(front) >= 3
    config = load_config("paper")
    for r in front:
        for name, (lo, hi) in config.variables.items():
            assert lo <= float(r[name]) <= hi
    F = np.array([[float(r["t_s"]), float(r["ITAE"]), float(r["q_max"])] for r in front])
    for i in range(len(F)):
        for j in range(len(F)):
            assert not (np.all(F[j] <= F[i]) and np.any(F[j] < F[i])), (i, j)
    assert "gen   4/4" in proc.stderr and "HV" in proc.stderr  # progress per generation
    assert len(list((out / "solutions").glob("solution_*.ssv"))) == len(front)
    for name in ("pareto.png", "hypervolume.csv", "hypervolume.png", "failures.csv"):
        assert (out / name).is_file()


@pytest.mark.parametrize("pick", [0, -1])
def test_pareto_objectives_are_what_simulate_gives(small_run, tmp_path, pick):
    out, _ = small_run
    row = rows(out)[pick]
    ssv = out / "solutions" / f"solution_{int(row['#']):02d}.ssv"
    proc = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "simulate", "--scenario", "tuning", "--params",
                           str(ssv), "--no-baseline", "--out", str(tmp_path)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())["VD-SIFLC"]
    assert m["blocks"][0]["settling_time"] == float(row["t_s"])
    assert m["itae"] == float(row["ITAE"])
    assert abs(m["blocks"][0]["q_extremum"]) == float(row["q_max"])


@pytest.mark.slow
def test_killed_run_resumes_to_the_same_result(tmp_path):
    args = ["--pop", "10", "--gens", "5", "--seed", "9", "--workers", "1"]
    whole = tmp_path / "whole"
    tune(whole, *args)
    cut = tmp_path / "cut"
    proc = subprocess.Popen([*TUNE, "--out", str(cut), *args], stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        if line.startswith("gen   2/5"):  # printed after generation 2's checkpoint
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (cut / "pareto.csv").exists()
    stale = cut / ".checkpoint.json.partial-k1lledXX.json"  # what a kill during a save leaves
    stale.write_text('{"format": "vdsiflc tuning checkpoint", "sha256": "00')
    resumed = subprocess.run([*TUNE, "--resume", str(cut), "--workers", "1"], capture_output=True, text=True,
                             timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert not stale.exists()
    assert "resuming" in resumed.stderr
    assert (cut / "pareto.csv").read_text() == (whole / "pareto.csv").read_text()


@pytest.mark.slow
def test_pool_serial_and_dask_give_the_same_pareto_set(small_run, tmp_path):
    out, _ = small_run
    serial = tmp_path / "serial"
    tune(serial, "--pop", "12", "--gens", "4", "--seed", "5", "--workers", "1")
    assert (serial / "pareto.csv").read_text() == (out / "pareto.csv").read_text()
    dask = tmp_path / "dask"
    tune(dask, "--pop", "12", "--gens", "4", "--seed", "5", "--dask", "local")
    assert (dask / "pareto.csv").read_text() == (out / "pareto.csv").read_text()


def test_failing_candidates_are_penalised_and_logged(tmp_path):
    config = tmp_path / "bad.toml"
    config.write_text('name = "bad"\nscenario = "tuning"\n[variables]\nk = [0.5, 5.0]\n'
                      'x_e = [0.001, 0.05]   # above x_p = 0.02 the FMU refuses to initialise\n')
    out = tmp_path / "run"
    proc = tune(out, "--config", str(config), "--pop", "8", "--gens", "2", "--seed", "2", "--workers", "2")
    with open(out / "failures.csv") as f:
        failures = list(csv.DictReader(f))
    assert failures and all("x_e" in r["reason"] and "must be smaller than x_p" in r["reason"] for r in failures)
    assert all(float(r["x_e"]) >= 0.02 for r in failures)
    assert "penalised" in proc.stderr
    assert rows(out) and all(float(r["x_e"]) < 0.02 for r in rows(out))


def test_a_dying_worker_loses_nothing(small_run, tmp_path):
    out, _ = small_run
    marker = tmp_path / "killed-once"
    again = tmp_path / "again"
    proc = subprocess.run([sys.executable, str(Path(__file__).parent / "kill_worker_once.py"), str(marker), "tune",
                           "--out", str(again), "--pop", "12", "--gens", "4", "--seed", "5", "--workers", "2"],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert marker.exists()  # a worker did die
    assert "worker process died" in proc.stderr
    assert (again / "pareto.csv").read_text() == (out / "pareto.csv").read_text()


def test_pick(small_run, tmp_path):
    out, _ = small_run
    front = rows(out)
    run = lambda *a: subprocess.run([sys.executable, "-m", "vdsiflc.cli", "pick", str(out), *a, "--out",
                                     str(tmp_path / "p.ssv")], capture_output=True, text=True)
    first = run("--index", "1")
    assert first.returncode == 0
    assert (tmp_path / "p.ssv").read_bytes() == (out / "solutions/solution_01.ssv").read_bytes()
    fastest = min(front, key=lambda r: float(r["t_s"]))
    assert f"# = {fastest['#']}," in run("--weights", "ts=1").stdout
    gentlest = min(front, key=lambda r: float(r["q_max"]))
    bound = float(gentlest["q_max"]) + 1e-9
    assert f"# = {gentlest['#']}," in run("--max", f"q={bound}").stdout
    bad = run("--max", "q=0.0")
    assert bad.returncode == 2 and "no Pareto solution satisfies" in bad.stderr


def test_bad_configurations_are_refused(tmp_path):
    config = tmp_path / "c.toml"
    config.write_text('name = "c"\n[variables]\nkk = [0, 1]\nalpha3 = [0.0, 2.5]\n[constraints]\nfoo = 1\n')
    with pytest.raises(ValueError) as info:
        load_config(config)
    text = str(info.value)
    assert "no parameter 'kk'" in text and "alpha3: range [0.0, 2.5]" in text and "constraint foo" in text
