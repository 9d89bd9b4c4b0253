"""`cosim falsify`: the [search] table read strictly (every problem named by its key, all at
once), searches that stop at the first violation (exit 1) or spend the budget and say they found
none (exit 0), the same runs for the same seed whatever the workers, and a worst case that
`cosim verify` judges again to the same verdict and margin, to the bit."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from cli_runs import cosim
from fmu_driver import cli_refused

from cosim.verify.falsify import OPTIMIZERS
from cosim.verify.search import Dimension

TOP = """system = "loop.ssp"
stop_time = 10.0
step = 0.01
[start]
"plant.waves" = true
"""
REQUIREMENT = """
[[requirement]]
id = "DEPTH"
text = "the depth stays above 9 m in the first 10 s"
kind = "bound"
signal = "plant.z"
max = 9.0
"""
SEARCH = """
[search]
"plant.sigma_w" = [0.2, 1.5]
"plant.seed" = [1, 1000]
[[search.fault]]
variable = "controller.u"
kind = "gain"
value = {gain}
start = [0.0, 5.0]
"""
VIOLATING, CLEAN = "[0.5, 1.5]", "[0.5, 0.9]"  # a command stronger by up to 50 % dives past 9 m in 10 s


def _plan(folder, loop_ssp, gain=VIOLATING, search=None, name="plan.toml"):
    shutil.copy(loop_ssp, folder / "loop.ssp")
    path = folder / name
    path.write_text(TOP + (SEARCH.format(gain=gain) if search is None else search) + REQUIREMENT)
    return path


def _falsify(plan, out, *more):
    return cosim("falsify", str(plan), "--requirement", "DEPTH", "--out", str(out), "--workers", "1", *more)


def test_a_whole_number_range_gives_each_value_alike_and_ranges_keep_their_ends():
    whole = Dimension("plant.seed", 1, 4, True)
    counts = np.bincount([whole.value(u) for u in (np.arange(4000) + 0.5) / 4000])
    assert counts.tolist() == [0, 1000, 1000, 1000, 1000]
    assert whole.value(1.0) == 4 and whole.value(0.0) == 1 and isinstance(whole.value(0.3), int)
    real = Dimension("plant.sigma_w", 0.2, 1.5, False)
    assert real.value(0.0) == 0.2 and real.value(1.0) == 1.5 and real.value(7.0) == 1.5


BAD = """
[search]
"plant.sigma_w" = [1.5, 0.2]
"plant.seed" = [1.5, 3]
"plant.nope" = [0, 1]
"plant.waves" = [0, 1]
"plant.current" = [-20.0, 1.0]
"plant.zeta" = 0.5
[[search.fault]]
variable = "controller.z"
kind = "stuck"
value = [0.0, 1.0]
[[search.fault]]
variable = "controller.z"
kind = "bias"
value = 1.0
start = [5.0, 50.0]
[[search.fault]]
variable = "controller.z"
kind = "warp"
value = [0.0, 1.0]
[[search.fault]]
variable = "controller.z"
kind = "noise"
value = 0.1
seed = [0, 2.5]
"""


def test_every_problem_of_a_search_is_named_by_its_key_at_once(tmp_path, loop_ssp):
    done = _falsify(_plan(tmp_path, loop_ssp, search=BAD), tmp_path / "out")
    cli_refused(done, "search.plant.sigma_w: [1.5, 0.2]: lo must be below hi",
                "search.plant.seed: [1.5, 3]: whole numbers only",
                "search.plant.nope: plant has no variable 'nope'",
                "search.plant.waves: plant.waves is Boolean: only Real and Integer",
                "search.plant.current", "-20.0", "search.plant.zeta: 0.5: a range is [lo, hi]",
                "search.fault[0].value: a stuck fault takes no value",
                "search.fault[1].start: 50 is not before the run's stop time",
                "search.fault[2].kind: 'warp' is not one of",
                "search.fault[3].seed: [0, 2.5]: whole numbers only")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("search, words", [
    ("", ["search: cosim falsify searches the ranges of a [search] table: the plan has none"]),
    ("[search]\n", ["search: searches nothing"]),
    ('[search]\n[[search.fault]]\nvariable = "plant.nope"\nkind = "bias"\nvalue = [0.0, 1.0]\n',
     ["search.fault:", "plant.nope"]),
    ('[search]\n[[search.fault]]\nvariable = "controller.z"\nkind = "bias"\nvalue = [0.0, 1.0]\n'
     "start = [1.0, 4.0]\nend = [2.0, 8.0]\n", ["search.fault[0].end: 2 is not after its start, 4"]),
])
def test_a_search_that_cannot_be_used_is_refused(tmp_path, loop_ssp, search, words):
    cli_refused(_falsify(_plan(tmp_path, loop_ssp, search=search), tmp_path / "out"), *words)


def test_options_that_cannot_be_used_are_refused(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp)
    cli_refused(cosim("falsify", str(plan), "--requirement", "NOPE"), "--requirement 'NOPE'", "DEPTH")
    cli_refused(_falsify(plan, tmp_path / "out", "--budget", "0"), "--budget")
    cli_refused(_falsify(plan, tmp_path / "out", "--optimizer", "guess"), "--optimizer")
    cli_refused(cosim("falsify", str(plan)), "--requirement")


def test_verify_runs_a_plan_with_a_search_and_ignores_it(tmp_path, loop_ssp):
    done = cosim("verify", str(_plan(tmp_path, loop_ssp, gain=CLEAN)), "--out", str(tmp_path / "v"),
                 "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert [c["name"] for c in json.loads((tmp_path / "v" / "verdicts.json").read_text())["cases"]] == ["nominal"]


def test_a_search_stops_at_its_first_violation_and_its_worst_case_reproduces_to_the_bit(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp)
    done = _falsify(plan, tmp_path / "out", "--budget", "60", "--population", "4", "--optimizer", "random")
    assert done.returncode == 1, done.stderr
    assert "DEPTH: FALSIFIED: violated at run" in done.stdout
    data = json.loads((tmp_path / "out" / "falsify.json").read_text())
    runs, first = data["runs"], data["first_violation"]
    assert data["violation_found"] and data["runs_used"] == len(runs) < 60
    assert len(runs) == -(-first // 4) * 4  # the batch with the violation, and no more
    assert all(r["verdict"] == "satisfied" for r in runs[:first - 1]) and runs[first - 1]["verdict"] == "violated"
    best = data["best"]
    assert best["margin"] == min(r["margin"] for r in runs) < 0
    for r in runs:  # every value inside its range
        assert 0.2 <= r["values"]["plant.sigma_w"] <= 1.5 and 1 <= r["values"]["plant.seed"] <= 1000
        assert 0.5 <= r["values"]["fault[0].value"] <= 1.5 and 0.0 <= r["values"]["fault[0].start"] <= 5.0
    block = (tmp_path / "out" / "worst_case.toml").read_text()
    assert 'name = "falsify: DEPTH worst"' in block and "seed =" not in block.split("[[case.fault]]")[1]
    assert "\n".join(line for line in block.splitlines() if not line.startswith("#")) in \
        (tmp_path / "out" / "report.md").read_text()
    again = tmp_path / "again.toml"  # the plan's top, the requirement and the block
    again.write_text(TOP + REQUIREMENT + block)
    done = cosim("verify", str(again), "--out", str(tmp_path / "v"), "--workers", "1")
    assert done.returncode == 1, done.stderr
    result, = json.loads((tmp_path / "v" / "verdicts.json").read_text())["results"]
    assert (result["verdict"], result["margin"]) == (best["verdict"], best["margin"])


def test_a_search_without_a_violation_spends_its_budget_and_says_so(tmp_path, loop_ssp):
    done = _falsify(_plan(tmp_path, loop_ssp, gain=CLEAN), tmp_path / "out", "--budget", "20")
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "out" / "falsify.json").read_text())
    assert not data["violation_found"] and data["first_violation"] is None and data["runs_used"] == 20
    smallest = min(r["margin"] for r in data["runs"])
    assert data["best"]["margin"] == smallest > 0
    assert f"no violation found in 20 runs; the smallest margin {smallest:.6g}" in done.stdout
    assert "**No violation found** in 20 runs" in (tmp_path / "out" / "report.md").read_text()


def test_the_same_seed_gives_the_same_runs_whatever_the_workers(tmp_path, loop_ssp):
    plan = _plan(tmp_path, loop_ssp, gain=CLEAN)
    files = []
    for out, workers in (("a", "1"), ("b", "2")):
        done = cosim("falsify", str(plan), "--requirement", "DEPTH", "--out", str(tmp_path / out), "--budget", "16",
                     "--seed", "5", "--workers", workers)
        assert done.returncode == 0, done.stderr
        files.append([(tmp_path / out / name).read_bytes() for name in ("falsify.json", "worst_case.toml")])
    assert files[0] == files[1]
    other = _falsify(plan, tmp_path / "c", "--budget", "16", "--seed", "6")
    assert other.returncode == 0 and (tmp_path / "c" / "falsify.json").read_bytes() != files[0][0]


@pytest.mark.parametrize("optimizer", sorted(OPTIMIZERS))
def test_every_optimizer_spends_the_budget_it_is_given(tmp_path, loop_ssp, optimizer):
    done = _falsify(_plan(tmp_path, loop_ssp, gain=CLEAN), tmp_path / "out", "--budget", "13", "--population", "4",
                    "--optimizer", optimizer)
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "out" / "falsify.json").read_text())
    assert data["optimizer"] == optimizer and data["runs_used"] == 13 and not data["violation_found"]
