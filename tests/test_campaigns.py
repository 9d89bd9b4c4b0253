"""Campaigns: cases drawn by [random], statistical requirements judged over them (exact
Clopper-Pearson intervals, checked against the beta quantiles and by simulation), the sequential
test's error rates measured by simulation, a campaign that runs in bounded memory, an estimate
that refuses a plan over --max-time, and worst cases that reproduce."""

from __future__ import annotations

import json
import re
import shutil
import sys

import numpy as np
import pytest
from cli_runs import cosim
from junitparser import JUnitXml
from process_tools import peak_tree_rss
from scipy.stats import binomtest

from cosim.pool import chunks
from cosim.verify.statistics import interval, judge, look_level, look_sizes, sequential

PLAN = """
system = "loop.ssp"
stop_time = {stop}
step = 0.01
[start]
"plant.waves" = true
[random]
count = {count}
seed = 7
"plant.seed" = "integers"
"plant.sigma_w" = {{ uniform = [0.2, 1.5] }}

[[requirement]]
id = "DEPTH"
kind = "bound"
signal = "plant.z"
max = {max}
probability = 0.9
{extra}
"""


def _plan(folder, loop_ssp, count=30, stop=5.0, max=20.2, extra="", name="plan.toml"):
    shutil.copy(loop_ssp, folder / "loop.ssp")
    path = folder / name
    path.write_text(PLAN.format(count=count, stop=stop, max=max, extra=extra))
    return path


def test_the_interval_is_clopper_pearsons():
    """Against scipy's own exact interval (found by root-finding), and at the ends by hand:
    k = 0 gives [0, 1 - (a/2)^(1/n)], k = n gives [(a/2)^(1/n), 1]."""
    for k, n, level in [(0, 10, 0.95), (10, 10, 0.95), (37, 50, 0.9), (999, 1000, 0.99), (1, 3, 0.5)]:
        ci = binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
        assert interval(k, n, level) == pytest.approx((ci.low, ci.high), abs=1e-9)
    assert interval(0, 10, 0.95) == pytest.approx((0.0, 1 - 0.025 ** 0.1), abs=1e-12)
    assert interval(10, 10, 0.95) == pytest.approx((0.025 ** 0.1, 1.0), abs=1e-12)


def test_the_interval_covers_the_probability_as_often_as_its_level_says():
    rng = np.random.default_rng(3)
    for p, n in [(0.9, 40), (0.97, 200), (0.5, 25)]:
        ks = rng.binomial(n, p, 4000)
        bounds = {k: interval(int(k), n, 0.9) for k in np.unique(ks)}
        covered = np.mean([bounds[k][0] <= p <= bounds[k][1] for k in ks])
        assert covered >= 0.9 - 3 * np.sqrt(0.09 / 4000)  # exact intervals are conservative


def test_a_fixed_campaign_decides_wrongly_at_most_as_often_as_its_confidence_allows():
    """At the boundary (true P = the probability asked), either decision is wrong: each at most
    (1 - c) / 2 of the time."""
    rng = np.random.default_rng(5)
    p, n, c = 0.9, 100, 0.9
    ks = rng.binomial(n, p, 4000)
    verdicts = {k: judge(int(k), n, p, c).verdict for k in np.unique(ks)}
    for wrong in ("satisfied", "violated"):
        rate = np.mean([verdicts[k] == wrong for k in ks])
        assert rate <= (1 - c) / 2 + 3 * np.sqrt(0.05 * 0.95 / 4000), (wrong, rate)


def test_the_sequential_test_keeps_its_error_rate_and_saves_runs():
    rng = np.random.default_rng(11)
    p, c, total = 0.8, 0.9, 640
    assert look_sizes(total) == [10, 20, 40, 80, 160, 320, 640]
    assert sum((1 - look_level(c, j)) for j in range(50)) == pytest.approx(1 - c)  # alpha spent at most
    wrong, runs = 0, []
    for _ in range(1500):  # at the boundary every decision is wrong
        decided = sequential(list(rng.random(total) < p), total, p, c)
        wrong += decided.verdict != "undecided"
        runs.append(decided.runs)
    assert wrong / 1500 <= (1 - c) + 3 * np.sqrt(0.1 * 0.9 / 1500)  # both directions: (1 - c) / 2 each
    far = [sequential(list(rng.random(total) < 0.99), total, p, c) for _ in range(200)]
    assert all(d.verdict == "satisfied" for d in far) and np.mean([d.runs for d in far]) < 60  # far: early


def test_chunks_start_with_one_case_per_worker_and_never_exceed_the_most():
    items = list(range(1000))
    runs = chunks(items, 8, most=16, workers=2)
    assert [len(r) for _, r in runs[:6]] == [1, 1, 2, 2, 4, 4] and max(len(r) for _, r in runs) == 16
    assert [x for _, r in runs for x in r] == items and all(r[0] == s for s, r in runs)
    for n_items, workers in ((1000, 2), (100, 2), (100, 1), (7, 4), (1, 2)):  # tuning's: shrinking runs
        items = list(range(n_items))
        runs = chunks(items, 8, workers=workers)
        sizes = [len(r) for _, r in runs]
        assert [x for _, r in runs for x in r] == items and all(r[0] == s for s, r in runs)
        assert sizes[0] == -(-n_items // (2 * workers)) and sizes == sorted(sizes, reverse=True) and sizes[-1] == 1
        # each run at most half of what the others have left: no worker waits for more than one run's end
        assert all(size <= max(1, -(-sum(sizes[k:]) // (2 * workers))) for k, size in enumerate(sizes))
        assert len(runs) <= 2 * workers * (1 + np.log(max(n_items, 1))) + 1


def test_random_cases_are_reproducible_and_a_larger_count_extends_a_smaller(tmp_path, loop_ssp):
    from cosim.verify.testplan import read_plan

    small = read_plan(_plan(tmp_path, loop_ssp, count=5, name="a.toml"))
    large = read_plan(_plan(tmp_path, loop_ssp, count=40, name="b.toml"))
    assert [c.start for c in small.cases] == [c.start for c in large.cases[:5]]
    assert [c.name for c in small.cases] == [c.name for c in read_plan(tmp_path / "a.toml").cases]
    sigma = [c.start["plant.sigma_w"] for c in large.cases]
    seeds = [c.start["plant.seed"] for c in large.cases]
    assert all(0.2 <= s <= 1.5 for s in sigma) and len(set(seeds)) == 40 and all(isinstance(s, int) for s in seeds)
    first = large.cases[0]
    assert first.name == f"random 1: plant.seed={seeds[0]}, plant.sigma_w={sigma[0]!r}"
    assert first.start["plant.waves"] is True  # [start] under every drawn case


@pytest.mark.parametrize("spec,words", [
    ('"plant.sigma_w" = { uniform = [1.5, 0.2] }', "first must be below"),
    ('"plant.sigma_w" = { normal = [1.0, 0.0] }', "standard deviation must be positive"),
    ('"plant.sigma_w" = { gamma = [1.0, 2.0] }', "a distribution is"),
    ('"plant.sigma_w" = "integers"', "Integer variable"),
    ('"plant.nope" = [1, 2]', "no variable"),
    ('"plant.z" = [1.0]', "output"),
    ('"controller.mode" = { integers = [0.5, 1] }', "two whole numbers"),
])
def test_a_bad_distribution_is_refused_with_its_key(tmp_path, loop_ssp, spec, words):
    path = _plan(tmp_path, loop_ssp)
    path.write_text(path.read_text().replace('"plant.sigma_w" = { uniform = [0.2, 1.5] }', spec))
    done = cosim("verify", str(path), "--out", str(tmp_path / "out"))
    assert done.returncode == 2 and "random." in done.stderr and words in done.stderr, done.stderr
    assert not (tmp_path / "out").exists()


def test_a_campaign_judges_its_statistical_requirement_and_stops_when_sequential(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp, count=200, extra="sequential = true")
    runs = {}
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        done = cosim("verify", str(plan), "--out", str(out), "--workers", workers, "--results", "all")
        assert done.returncode == 0, done.stderr
        runs[workers] = json.loads((out / "verdicts.json").read_text())
        # the runs past the stop that happened to come back leave no file
        assert len(list((out / "results").glob("*.csv"))) == runs[workers]["summary"]["cases"]
    assert runs["1"] == runs["2"]  # where it stops and what it says: the plan's, not the workers'
    data = runs["1"]
    stat = data["statistics"][0]
    assert stat["verdict"] == "satisfied" and stat["runs"] == data["summary"]["cases"] < 200
    assert stat["runs"] in look_sizes(200) and stat["satisfied"] == stat["runs"]
    assert stat["interval"][0] >= 0.9 and data["summary"]["cases_planned"] == 200
    assert all(r["expected"] is None and r["passed"] for r in data["results"])  # samples, not tests
    suites = {s.name: s for s in JUnitXml.fromfile(str(tmp_path / "w1" / "junit.xml"))}
    assert [c.name for c in suites["statistical requirements"]] == ["DEPTH"]
    assert "satisfied" in done.stdout and "runs saved" in done.stdout


def test_a_worst_case_block_reproduces_its_margin_to_the_bit(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp, count=12, max=20.0)  # tight: some runs break it
    out = tmp_path / "out"
    done = cosim("verify", str(plan), "--out", str(out), "--workers", "1")
    data = json.loads((out / "verdicts.json").read_text())
    stat = data["statistics"][0]
    assert done.returncode == (0 if stat["passed"] else 1)
    worst = stat["worst"][0]
    report = (out / "report.md").read_text()
    block = re.search(r"(\[\[case\]\]\nname = \"worst 1 of DEPTH[^`]*?)\n```", report)[1]
    again = tmp_path / "again.toml"
    again.write_text(PLAN.format(count=1, stop=5.0, max=20.0, extra="").split("[random]")[0]
                     + block + '\n[[requirement]]\nid = "DEPTH"\nkind = "bound"\nsignal = "plant.z"\nmax = 20.0\n')
    cosim("verify", str(again), "--out", str(tmp_path / "again"), "--workers", "1")
    margin = json.loads((tmp_path / "again" / "verdicts.json").read_text())["results"][0]["margin"]
    assert margin == worst["margin"]
    assert (out / "figures" / "campaign-DEPTH.png").stat().st_size > 1000


def test_a_plan_over_max_time_is_refused_with_its_estimate(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp, count=100000, stop=100.0)
    done = cosim("verify", str(plan), "--out", str(tmp_path / "out"), "--max-time", "30s")  # minutes here
    assert done.returncode == 2 and "would take about" in done.stderr and "--max-time" in done.stderr
    assert "nothing was written" in done.stderr and not (tmp_path / "out").exists()
    bad = cosim("verify", str(plan), "--max-time", "soon")
    assert bad.returncode == 2 and "positive duration" in bad.stderr


@pytest.mark.slow  # two campaigns in subprocesses: about a minute
def test_a_campaigns_memory_does_not_grow_with_its_cases(tmp_path, loop_ssp):
    peaks = {}
    for count in (20, 400):
        plan = _plan(tmp_path, loop_ssp, count=count, stop=20.0, name=f"p{count}.toml")
        peak, done = peak_tree_rss([sys.executable, "-m", "cosim", "verify", str(plan), "--out",
                                    str(tmp_path / f"out{count}"), "--workers", "2", "--results", "all"])
        assert done.returncode in (0, 1), done.stderr
        peaks[count] = peak
    assert len(list((tmp_path / "out400" / "results").glob("*.csv"))) == 400
    assert peaks[400] < peaks[20] + 40 * 2**20, {k: v / 2**20 for k, v in peaks.items()}  # MB


def test_a_case_cannot_expect_a_verdict_of_a_statistical_requirement(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp, count=3)
    plan.write_text(plan.read_text() + '\n[[case]]\nname = "one"\n[case.expect]\nDEPTH = "violated"\n')
    done = cosim("verify", str(plan), "--out", str(tmp_path / "out"))
    assert done.returncode == 2 and "expect.DEPTH" in done.stderr and "judged over the cases" in done.stderr


def test_the_estimate_takes_the_fastest_of_a_short_cases_repeated_runs(monkeypatch):
    """A short case runs again while its runs stay within the budget, and the fastest run after the
    first is the estimate's (the second alone was about twice a worker's steady case); one that
    stopped on an error runs once."""
    from cosim.verify import estimate

    clock, calls, plan = [0.0], [], {}

    def run_case(folder, job):
        calls.append(job)
        clock[0] += next(plan["durations"])
        return type("Outcome", (), {"error": plan["error"]})()

    monkeypatch.setattr(estimate, "run_case", run_case)
    monkeypatch.setattr(estimate, "simulation", lambda folder, settings: None)
    monkeypatch.setattr(estimate, "release", lambda: None)
    monkeypatch.setattr(estimate.time, "perf_counter", lambda: clock[0])
    job = type("Job", (), {"settings": None})

    def first(durations, error=None):
        plan.update(durations=iter(durations), error=error)
        calls.clear()
        return estimate.first_case("folder", job)[2], len(calls)

    # a short case: five repeats in 0.28 s, the fastest of them
    assert first([0.3, 0.08, 0.05, 0.06, 0.04, 0.05, 0.05]) == (pytest.approx(0.04), 6)
    assert first([2.0, 0.9, 0.8]) == (pytest.approx(0.9), 2)  # a long case: timed once after the first
    assert first([0.1], error="failed") == (pytest.approx(0.1), 1)  # stopped on an error: once
