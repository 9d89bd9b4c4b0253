"""`cosim verify` end to end on an exported .ssp: exit codes, verdicts.json, the JUnit file read
back by junitparser, the report, the same verdicts whatever the number of workers, the OSP
scenario of a fault case run in libcosim, and the UUV's acceptance plan from a fresh export."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from junitparser import Failure, JUnitXml, Skipped
from peers import libcosim_run

from cosim.cli import main
from cosim.results import load_csv
from vdsiflc.export_contents import ACCEPTANCE_PLAN, CAMPAIGN_PLAN, FALSIFY_PLAN

PLAN = """
description = "two seas, a biased sensor, an overridden depth"
system = "uuv_depth_loop.ssp"
stop_time = 60.0
step = 0.01
method = "{method}"
record = ["controller.u"]

[matrix]
"plant.seed" = [1, 2]

[[case]]
name = "sensor bias"
[[case.fault]]
variable = "controller.z"
kind = "bias"
value = 1.0
start = 40.0
[case.expect]
SETTLE = "violated"

[[case]]
name = "depth overridden"
[[case.fault]]
variable = "plant.z"
kind = "override"
value = 25.0
start = 20.0
end = 30.0
[[case.fault]]
variable = "plant.z"
kind = "bias"
value = -0.5
start = 45.0

[[requirement]]
id = "SETTLE"
kind = "settle"
signal = "plant.z"
reference = "mission.z_ref"
band_rel = 0.02
within = 45.0
cases = ["plant.seed=*", "sensor*"]

[[requirement]]
id = "PITCH"
kind = "bound"
signal = "plant.theta_deg"
min = -15.0
max = 15.0

[[requirement]]
id = "IAE"
kind = "integral"
signal = "plant.z"
reference = "mission.z_ref"
of = "IAE"
max = 400.0

[[requirement]]
id = "REF"
kind = "tube"
signal = "mission.z_ref"
file = "{mission_ref}"
column = "z_ref"
abs_tol = 1e-9
time_tol = 0.1

[[requirement]]
id = "NO-ERROR"
kind = "error"
"""


@pytest.fixture(scope="module")
def export(fmus, tmp_path_factory) -> Path:
    from vdsiflc.commands.export import export as run_export

    out = tmp_path_factory.mktemp("verify") / "export"
    run_export(out)
    return out


def write_plan(export: Path, method: str = "gauss-seidel", name: str = "plan.toml", **replace) -> Path:
    ref = next(export.glob("fmus/2.0/**/vdsiflc_mission_ref.csv")).relative_to(export)
    text = PLAN.format(method=method, mission_ref=ref.as_posix())
    for old, new in replace.items():
        text = text.replace(old, new)
    path = export / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def verified(export, tmp_path_factory):
    """The plan run with one worker and with two: {workers: (exit code, output folder)}."""
    plan = write_plan(export)
    runs = {}
    for workers in (1, 2):
        out = tmp_path_factory.mktemp("verified") / f"w{workers}"
        code = main(["verify", str(plan), "--out", str(out), "--workers", str(workers), "--results", "all",
                     "--junit", str(out.parent / f"junit{workers}.xml")])
        runs[workers] = (code, out)
    return runs


def test_the_verdicts_are_those_expected_and_the_exit_code_says_so(verified):
    code, out = verified[1]
    data = json.loads((out / "verdicts.json").read_text())
    assert code == 0 and data["summary"]["passed"]
    names = [c["name"] for c in data["cases"]]
    assert names == ["plant.seed=1", "plant.seed=2", "sensor bias", "depth overridden"]
    by = {(r["case"], r["requirement"]): r for r in data["results"]}
    assert len(data["results"]) == 3 * 5 + 4  # SETTLE does not apply to the overridden depth
    bias = by[("sensor bias", "SETTLE")]
    # the controller sees 1 m more from 40 s: the vehicle rises out of the 0.4 m band, at 45 s the test begins
    assert bias["verdict"] == "violated" and bias["passed"] and bias["first_violation"]["time"] == pytest.approx(45.0)
    assert bias["first_violation"]["bound"] == pytest.approx(20 - 0.4) and bias["margin"] < 0
    for case in ("plant.seed=1", "plant.seed=2"):
        assert by[(case, "SETTLE")]["verdict"] == "satisfied" and by[(case, "SETTLE")]["margin"] > 0
    # requirements read the FMUs' own values: the override made the controller see 25 m, not the plant be there
    result = load_csv(out / data["cases"][3]["result"])
    window = (result["time"] > 20.005) & (result["time"] < 29.995)
    assert np.all(result["delivered:plant.z"][window] == 25.0) and np.all(result["plant.z"][window] < 24.0)


def test_one_worker_and_two_give_the_same_verdicts_and_results(verified):
    (_, one), (_, two) = verified[1], verified[2]
    assert (one / "verdicts.json").read_bytes() == (two / "verdicts.json").read_bytes()
    for csv in sorted((one / "results").iterdir()):
        assert csv.read_bytes() == (two / "results" / csv.name).read_bytes(), csv.name


def test_the_junit_file_loads_in_junitparser_with_the_counts_of_verdicts_json(verified):
    code, out = verified[2]
    data = json.loads((out / "verdicts.json").read_text())
    xml = JUnitXml.fromfile(str(out.parent / "junit2.xml"))
    suites = list(xml)
    assert [s.name for s in suites] == [c["name"] for c in data["cases"]]
    assert sum(s.tests for s in suites) == len(data["results"]) == xml.tests
    failed = [r for r in data["results"] if not r["passed"] and r["verdict"] != "undecided"]
    skipped = [r for r in data["results"] if not r["passed"] and r["verdict"] == "undecided"]
    assert xml.failures == len(failed) and xml.skipped == len(skipped) and xml.errors == 0
    for suite in suites:
        for case in suite:
            r = next(r for r in data["results"] if r["case"] == suite.name and r["requirement"] == case.name)
            kinds = {type(x) for x in case.result}
            assert kinds == (set() if r["passed"] else {Skipped if r["verdict"] == "undecided" else Failure})
    assert (out / "junit.xml").read_bytes() == (out.parent / "junit2.xml").read_bytes()


def test_an_unexpected_violation_exits_1_and_is_a_junit_failure_with_its_time(export, tmp_path, capsys):
    plan = write_plan(export, name="strict.toml", **{'SETTLE = "violated"': 'PITCH = "satisfied"'})
    out = tmp_path / "out"
    assert main(["verify", str(plan), "--out", str(out)]) == 1
    assert "1 not as expected" in capsys.readouterr().out
    xml = JUnitXml.fromfile(str(out / "junit.xml"))
    suite = next(s for s in xml if s.name == "sensor bias")
    failure = next(r for case in suite if case.name == "SETTLE" for r in case.result)
    assert isinstance(failure, Failure) and "at t = 45 s" in failure.message and "bound 19.6" in failure.message
    # only the failing case's run is kept by default, and its figure is in the report
    assert [p.name for p in (out / "results").iterdir()] == ["003-sensor_bias.csv"]
    page = (out / "report.html").read_text()
    assert "data:image/png;base64," in page and "src=\"http" not in page
    assert (out / "figures" / "003-sensor_bias-SETTLE.png").stat().st_size > 10_000
    assert "| sensor bias | NOT AS EXPECTED: violated, expected satisfied (margin" in (out / "report.md").read_text()


def test_an_error_that_stops_a_run_leaves_the_window_after_it_undecided(export, tmp_path):
    extra = '[[case]]\nname = "nan"\n[[case.fault]]\nvariable = "controller.u"\nkind = "nan"\nstart = 30.0\n'
    first = '[[requirement]]\nid = "SETTLE"'
    plan = write_plan(export, name="nan.toml", **{first: extra + first})
    out = tmp_path / "out"
    assert main(["verify", str(plan), "--out", str(out), "--cases", "nan"]) == 1
    by = {r["requirement"]: r for r in json.loads((out / "verdicts.json").read_text())["results"]}
    assert by["NO-ERROR"]["verdict"] == "violated" and by["NO-ERROR"]["first_violation"]["time"] == pytest.approx(29.99)
    assert by["PITCH"]["verdict"] == "undecided" and by["IAE"]["verdict"] == "undecided"
    assert by["REF"]["verdict"] == "undecided"


def test_the_osp_scenario_of_a_fault_case_gives_cosims_jacobi_results_in_libcosim(export, tmp_path):
    plan = write_plan(export, method="jacobi", name="jacobi.toml")
    out = tmp_path / "out"
    assert main(["verify", str(plan), "--out", str(out), "--cases", "depth overridden", "--results", "all"]) == 0
    scenario = out / "osp" / "004-depth_overridden.json"
    events = json.loads(scenario.read_text())["events"]
    # an output's modifier acts from the end of the step it is set before: one step earlier
    assert [(e["time"], e["action"]) for e in events] == [(19.99, "override"), (29.99, "reset"), (44.99, "bias")]
    ours = load_csv(out / "results" / "004-depth_overridden.csv")
    theirs = libcosim_run(export / "uuv_depth_loop.ssp", 60.0, 0.01, [("plant", "z"), ("controller", "u")], scenario)
    # libcosim observes an output as its modifier leaves it: what cosim records as delivered
    np.testing.assert_array_equal(theirs["plant.z"], ours["delivered:plant.z"])
    np.testing.assert_array_equal(theirs["controller.u"], ours["controller.u"])
    assert np.ptp(ours["controller.u"][(ours["time"] > 19) & (ours["time"] < 31)]) > 0.5  # the fault did something


def test_the_acceptance_plan_from_a_fresh_export_runs_as_expected(export, tmp_path):
    """The plan `vdsiflc export` ships, as its README says to run it, in an empty folder: the
    cross-check case and the fault cases (the 24 seas are the plan's own; all of it takes about
    25 s on two cores)."""
    folder = tmp_path / "export"
    shutil.copytree(export, folder)
    plan = folder / ACCEPTANCE_PLAN
    out = tmp_path / "verdicts"
    code = main(["verify", str(plan), "--out", str(out), "--cases", "cross-check*", "--cases", "fault: *"])
    data = json.loads((out / "verdicts.json").read_text())
    assert code == 0, [r for r in data["results"] if not r["passed"]]
    assert len(data["cases"]) == 6
    verdicts = {r["verdict"] for r in data["results"]}
    assert verdicts == {"satisfied", "violated", "undecided"}  # the faults show all three


def test_the_shipped_falsification_finds_the_envelope_breach_it_expects(export, tmp_path):
    """The search the export ships, as its README runs it: a bias beyond ~20.5 m lifts the vehicle
    out of the water, and the search finds one (within a short budget here)."""
    folder = tmp_path / "export"
    shutil.copytree(export, folder)
    out = tmp_path / "falsify"
    code = main(["falsify", str(folder / FALSIFY_PLAN), "--requirement", "DEPTH-ENVELOPE", "--expect", "falsified",
                 "--budget", "60", "--out", str(out)])
    data = json.loads((out / "falsify.json").read_text())
    assert code == 0 and data["violation_found"], data["best"]
    assert data["best"]["values"]["fault[0].value"] > 20.0 and data["best"]["margin"] < 0


def test_the_shipped_campaign_draws_its_seas_and_samples_its_statistical_requirement(export, tmp_path):
    """The campaign the export ships, cut to its first 20 seas: every sea settles, and 20 runs are
    too few to decide P >= 0.95 (its sequential test needs 160 when all settle: docs/acceptance.md)."""
    folder = tmp_path / "export"
    shutil.copytree(export, folder)
    plan = folder / CAMPAIGN_PLAN
    plan.write_text(plan.read_text().replace("count = 1000", "count = 20"))
    out = tmp_path / "campaign"
    code = main(["verify", str(plan), "--out", str(out)])
    data = json.loads((out / "verdicts.json").read_text())
    stat = data["statistics"][0]
    assert (stat["requirement"], stat["runs"], stat["satisfied"]) == ("SETTLE-P95", 20, 20)
    assert stat["verdict"] == "undecided"
    assert code == 1 and not stat["passed"]  # expected satisfied: not yet
    sigma = [c["start"]["plant.sigma_w"] for c in data["cases"]]
    assert len(set(sigma)) == 20 and all(0.5 <= s <= 1.0 for s in sigma)


def test_the_report_says_an_expected_violation_is_one_and_verdicts_json_is_the_same_anywhere(verified, export,
                                                                                              tmp_path):
    code, out = verified[1]
    report = (out / "report.md").read_text()
    assert "ALL AS EXPECTED" in report and "| NOT AS EXPECTED" not in report
    assert "| sensor bias | violated, as expected (margin -" in report and ", first at 45 s)" in report
    data = json.loads((out / "verdicts.json").read_text())
    assert (data["plan"], data["system"]) == ("plan.toml", "uuv_depth_loop.ssp")  # relative to the plan
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(export, elsewhere)
    assert main(["verify", str(elsewhere / "plan.toml"), "--out", str(tmp_path / "o"), "--workers", "1",
                 "--results", "all"]) == 0
    assert (tmp_path / "o" / "verdicts.json").read_bytes() == (out / "verdicts.json").read_bytes()


def test_a_plan_too_large_for_memory_is_refused_before_its_first_line(export, tmp_path, capsys):
    plan = write_plan(export, name="long.toml", **{"stop_time = 60.0": "stop_time = 5e6"})
    assert main(["verify", str(plan), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "needs" in err and "of memory" in err and "use a shorter stop_time" in err
    assert "cases on" not in err and not (tmp_path / "o").exists()  # nothing ran, nothing was written
