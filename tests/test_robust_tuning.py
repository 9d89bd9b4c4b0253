"""Robust tuning ([seas] in a tuning configuration, models/tuning/robust.toml): every candidate
runs over the same seas, each objective is the mean, the worst or a quantile over them (held
to numpy on the candidate's one-sea runs), pareto.csv keeps the combined and the worst sea's
values, `vdsiflc pick` reads it, a killed robust run resumes to the same result, and the pool
and a Dask LocalCluster agree."""

from __future__ import annotations

import dataclasses
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
from test_tuning import rows as pareto_rows  # pareto.csv's rows, as the nominal tuning tests read them

from vdsiflc.objectives import METRIC_KEYS, OBJECTIVES
from vdsiflc.paper import pareto_solution
from vdsiflc.tuning.config import Seas, TuningConfig, load_config
from vdsiflc.tuning.evaluator import CandidateEvaluator

TUNE = [sys.executable, "-m", "vdsiflc.cli", "tune", "--config", "robust"]
SEEDS = (2022, 1, 2)


def test_the_shipped_robust_configuration_is_eight_seas_of_the_tuning_scenario():
    config = load_config("robust")
    assert config.scenario == "tuning" and config.seas.seeds == (2022, 1, 2, 3, 4, 5, 6, 7)
    assert config.seas.combine == "mean" and config.variables == load_config("paper").variables
    assert TuningConfig.from_data(config.to_data(), "x") == config  # what a checkpoint keeps
    old = {k: v for k, v in load_config("paper").to_data().items() if k != "seas"}
    assert TuningConfig.from_data(old, "x").seas is None  # a checkpoint from before robust tuning


@pytest.fixture(scope="module")
def one_sea_runs():
    """Pareto solution 1's metrics on each sea alone (one-sea configurations), and an evaluator."""
    base = load_config("robust")
    values = {k: v for k, v in pareto_solution(1).items() if k in base.variables}
    per_sea = []
    for seed in SEEDS:
        evaluator = CandidateEvaluator(dataclasses.replace(base, seas=Seas((seed,))))
        per_sea.append(evaluator(values).metrics)
        evaluator.close()
    return base, values, per_sea


@pytest.mark.parametrize("combine,reference", [("mean", np.mean), ("worst", np.max),
                                                ("quantile", lambda v: np.quantile(v, 0.75))])
def test_the_objectives_are_combined_over_the_same_seas(one_sea_runs, combine, reference):
    base, values, per_sea = one_sea_runs
    evaluator = CandidateEvaluator(dataclasses.replace(base, seas=Seas(SEEDS, combine=combine, quantile=0.75)))
    first, again = evaluator(values), evaluator(values)
    evaluator.close()
    assert first == again  # the same seas for every evaluation: common random numbers
    for k in METRIC_KEYS:
        seas = [m[k] for m in per_sea]
        assert first.metrics[k] == pytest.approx(reference(seas), rel=1e-15)
        assert first.metrics[f"{k}_worst"] == max(seas)
    assert first.objectives == tuple(first.metrics[k] for k in OBJECTIVES)
    assert len({m["itae"] for m in per_sea}) == len(SEEDS)  # three seas, three different runs


def test_a_sea_of_the_scenarios_own_seed_is_the_nominal_run(one_sea_runs):
    base, values, per_sea = one_sea_runs
    nominal = CandidateEvaluator(load_config("paper"))
    assert nominal(values).metrics == {k: per_sea[0][k] for k in METRIC_KEYS}
    nominal.close()


@pytest.mark.parametrize("table,words", [
    ("seeds = [1, 1]", "listed twice"),
    ("seeds = [1, 2]\nsigma_w = [0.5]", "1 strengths for 2 seeds"),
    ("seeds = [1, 2]\ncombine = 'median'", "one of mean, worst, quantile"),
    ("seeds = [1]\ncombine = 'quantile'\nquantile = 1.5", "a number in [0, 1]"),
    ("seeds = [-3]", "is not a seed"),
    ("combine = 'mean'", "needs seeds"),
])
def test_a_bad_seas_table_is_refused_with_its_cause(tmp_path, table, words):
    path = tmp_path / "bad.toml"
    path.write_text("scenario = 'tuning'\n[variables]\nk = [0.5, 5.0]\n[seas]\n" + table + "\n")
    with pytest.raises(ValueError, match=re.escape(words)):
        load_config(path)


@pytest.fixture(scope="module")
def robust_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("robust")
    proc = subprocess.run([*TUNE, "--pop", "8", "--gens", "3", "--seed", "4", "--workers", "2", "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_pareto_csv_has_the_combined_and_the_worst_sea_and_pick_reads_it(robust_run, tmp_path):
    rows = pareto_rows(robust_run)
    assert rows and list(rows[0])[8:12] == ["t_s_mean", "t_s_worst", "ITAE_mean", "ITAE_worst"]
    for r in rows:
        for c in ("t_s", "ITAE", "q_max", "theta_max_deg"):
            assert float(r[f"{c}_mean"]) <= float(r[f"{c}_worst"])
    out = tmp_path / "picked.ssv"
    done = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "pick", str(robust_run), "--weights", "ts=1",
                           "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    fastest = min(rows, key=lambda r: float(r["t_s_mean"]))
    assert f"# = {fastest['#']}," in done.stdout and out.is_file()


@pytest.mark.slow
def test_a_killed_robust_run_resumes_and_dask_agrees(robust_run, tmp_path):
    args = ["--pop", "8", "--gens", "3", "--seed", "4"]
    cut = tmp_path / "cut"
    proc = subprocess.Popen([*TUNE, *args, "--workers", "1", "--out", str(cut)], stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        if line.startswith("gen   1/3"):
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait(timeout=60)
    resumed = subprocess.run([*TUNE[:3], "tune", "--resume", str(cut), "--workers", "1"], capture_output=True,
                             text=True, timeout=600)
    assert resumed.returncode == 0 and "resuming" in resumed.stderr, resumed.stderr[-2000:]
    assert (cut / "pareto.csv").read_text() == (robust_run / "pareto.csv").read_text()
    dask = tmp_path / "dask"
    done = subprocess.run([*TUNE, *args, "--dask", "local", "--out", str(dask)], capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (dask / "pareto.csv").read_text() == (robust_run / "pareto.csv").read_text()


def test_a_candidate_that_fails_on_one_sea_is_penalised_naming_the_sea():
    config = dataclasses.replace(load_config("robust"), seas=Seas(SEEDS), max_depth_error=0.5)
    evaluator = CandidateEvaluator(config)
    e = evaluator({k: v for k, v in pareto_solution(1).items() if k in config.variables})
    evaluator.close()
    assert e.reason.startswith("sea (seed 2022): diverged")  # the first sea already leaves the 0.5 m bound
    assert e.objectives == tuple(config.penalty_for(k) for k in OBJECTIVES)
    assert set(e.metrics) == {*METRIC_KEYS, *(f"{k}_worst" for k in METRIC_KEYS)}  # a robust row, all NaN
