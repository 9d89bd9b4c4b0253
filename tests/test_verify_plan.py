"""The test plan of `cosim verify`, read strictly: the matrix's case names, start values in
their order of precedence, and a bad plan for every kind of key: exit 2, the file and the key
named, no traceback, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.cli import main
from cosim.ssp import write_ssv
from cosim.verify.testplan import PlanError, read_plan


@pytest.fixture(scope="module")
def export(fmus, tmp_path_factory) -> Path:
    from vdsiflc.commands.export import export as run_export

    out = tmp_path_factory.mktemp("verify-plan") / "export"
    run_export(out)
    return out


TOP = 'system = "uuv_depth_loop.ssp"\nstop_time = 2.0\nstep = 0.01\n'
CASE = '[[case]]\nname = "biased"\n[[case.fault]]\nvariable = "controller.z"\nkind = "bias"\nvalue = 1.0\n'
REQ = '[[requirement]]\nid = "DEPTH"\nkind = "bound"\nsignal = "plant.z"\nmax = 50.0\n'


def plan_file(folder: Path, top: str = TOP, case: str = CASE, req: str = REQ, name: str = "plan.toml") -> Path:
    path = folder / name
    path.write_text(top + "\n" + case + "\n" + req)
    return path


def test_the_matrix_names_its_cases_var_equals_value_in_the_order_written(export):
    top = TOP + '[matrix]\n"plant.seed" = [1, 2, 3]\n"plant.sigma_w" = [0.5, 1.0]\n'
    plan = read_plan(plan_file(export, top=top, case=""))
    assert [c.name for c in plan.cases] == [f"plant.seed={s}, plant.sigma_w={w}" for s in (1, 2, 3)
                                            for w in ("0.5", "1")]
    assert plan.cases[3].start == {"plant.seed": 2, "plant.sigma_w": 1.0}
    dotted = read_plan(plan_file(export, top=TOP + "[matrix]\nplant.seed = [7]\n", case=""))  # TOML's dotted keys
    assert [c.name for c in dotted.cases] == ["plant.seed=7"]


def test_start_values_apply_the_plan_then_the_parameter_files_then_the_case(export):
    write_ssv(export / "sea.ssv", {"plant.seed": 5, "plant.sigma_w": 0.8})
    top = TOP + '[start]\n"plant.seed" = 3\n"plant.sigma_w_strong" = 2.0\n'
    case = '[[case]]\nname = "c"\nparams = ["sea.ssv"]\nstart = { "plant.sigma_w" = 0.9 }\n'
    plan = read_plan(plan_file(export, top=top, case=case))
    assert plan.cases[0].start == {"plant.seed": 5, "plant.sigma_w_strong": 2.0, "plant.sigma_w": 0.9}
    assert read_plan(plan_file(export, case="")).cases[0].name == "nominal"  # no case given: one


BAD = [  # (what is changed: top, case, req), the key named, why
    (dict(top=TOP + "colour = 1\n"), "colour", "unknown key"),
    (dict(top='system = "nope.ssp"\n'), "system", "no such file"),
    (dict(top='system = "plan.toml"\n'), "system", "expected a .ssp or .ssd file"),
    (dict(top=TOP.replace("stop_time = 2.0", "stop_time = -1.0")), "stop_time", "must be positive"),
    (dict(top=TOP.replace("step = 0.01", "step = 0.3")), "stop_time, step", "not a whole number of steps"),
    (dict(top=TOP + 'method = "sideways"\n'), "method", "is not one of"),
    (dict(top=TOP + 'record = ["plant.nope"]\n'), "record[0]", "plant has no variable 'nope'"),
    (dict(top=TOP + '[start]\n"plant.nope" = 1\n'), "start.plant.nope", "plant has no variable"),
    (dict(top=TOP + '[start]\n"plant.seed" = -1\n'), "start.plant.seed", "outside the declared range"),
    (dict(top=TOP + '[start]\n"plant.z" = 1.0\n'), "start.plant.z", "takes no start value"),
    (dict(top=TOP + '[start]\n"plant.seed" = 1.5\n'), "start.plant.seed", "whole numbers only"),
    (dict(top=TOP + '[matrix]\n"plant.seed" = 1\n'), "matrix.plant.seed", "non-empty list"),
    (dict(top=TOP + '[matrix]\n"plant.seed" = [1, 1]\n'), "matrix.plant.seed", "lists a value twice"),
    (dict(case='[[case]]\nstart = {}\n'), "case[0].name", "not a non-empty string"),
    (dict(case='[[case]]\nname = "a"\ncolour = 1\n'), "case[0].colour", "unknown key"),
    (dict(case='[[case]]\nname = "a"\nparams = ["none.ssv"]\n'), "case[0].params[0]", "no such file"),
    (dict(case='[[case]]\nname = "a"\n[[case]]\nname = "a"\n'), "case", "two cases are named 'a'"),
    (dict(case=CASE.replace('"bias"', '"wobble"')), "case[0].fault[0].kind", "is not one of"),
    (dict(case=CASE.replace("value = 1.0\n", "")), "case[0].fault[0].value", "a bias fault needs a value"),
    (dict(case=CASE + "colour = 2\n"), "case[0].fault[0].colour", "unknown key"),
    (dict(case=CASE.replace("controller.z", "plant.w")), "case[0].fault", "no connection carries it"),
    (dict(case=CASE + "start = 5.0\n"), "case[0].fault[0].start", "the fault would never act"),
    (dict(case=CASE.replace('"bias"', '"noise"') + "seed = -3\n"), "case[0].fault[0].seed", "not a whole number >= 0"),
    (dict(case=CASE + "seed = 3\n"), "case[0].fault[0].seed", "a bias fault draws no random numbers"),
    (dict(case=CASE.replace('"bias"', '"delay"').replace("1.0", "2.5")), "case[0].fault[0]", "whole number of steps"),
    (dict(case=CASE + '[case.expect]\nNOPE = "violated"\n'), "case[0].expect.NOPE", "no requirement has the id"),
    (dict(case=CASE + '[case.expect]\nDEPTH = "maybe"\n'), "case[0].expect.DEPTH", "'maybe' is not one of"),
    (dict(req=REQ.replace('"bound"', '"vibe"')), "requirement[0] (DEPTH).kind", "is not one of"),
    (dict(req=REQ + "colour = 3\n"), "requirement[0] (DEPTH).colour", "unknown key"),
    (dict(req=REQ.replace("max = 50.0", 'max = "deep"')), "requirement[0] (DEPTH).max", "is not a finite number"),
    (dict(req=REQ + "min = 60.0\n"), "requirement[0] (DEPTH)", "min = 60.0 is not below max = 50.0"),
    (dict(req=REQ.replace("max = 50.0\n", "")), "requirement[0] (DEPTH)", "a bound needs at least one"),
    (dict(req=REQ + 'cases = ["zzz*"]\n'), "requirement[0] (DEPTH).cases", "matches no case"),
    (dict(req=REQ.replace("plant.z", "plant.nope")), "requirement[0] (DEPTH)", "plant has no variable 'nope'"),
    (dict(req=REQ.replace("plant.z", "delivered:plant.z")), "requirement[0] (DEPTH)", "no fault on plant.z"),
    (dict(req=REQ + "window = [1.0, 9.0]\n"), "requirement[0] (DEPTH).window", "is not inside the run"),
    (dict(req=REQ + "window = [1.0]\n"), "requirement[0] (DEPTH).window", "expected [t0, t1]"),
    (dict(req=REQ + REQ), "requirement", "two requirements have the id 'DEPTH'"),
    (dict(req='[[requirement]]\nid = "S"\nkind = "settle"\nsignal = "plant.z"\nreference = "mission.z_ref"\n'
              'band = 0.5\n'), "requirement[0] (S).within", "a settle requirement needs it"),
    (dict(req='[[requirement]]\nid = "S"\nkind = "settle"\nsignal = "plant.z"\nreference = "mission.z_ref"\n'
              'band = 0.5\nband_rel = 0.1\nwithin = 5.0\n'), "requirement[0] (S)", "give one of them"),
    (dict(req='[[requirement]]\nid = "I"\nkind = "integral"\nsignal = "plant.z"\nreference = "mission.z_ref"\n'
              'of = "IAB"\nmax = 1.0\n'), "requirement[0] (I)", "of = 'IAB': one of IAE, ISE, ITAE"),
    (dict(req='[[requirement]]\nid = "T"\nkind = "tube"\nsignal = "plant.z"\nfile = "ref.csv"\ncolumn = "nope"\n'),
     "requirement[0] (T).column", "is not a column of ref.csv"),
    (dict(req='[[requirement]]\nid = "E"\nkind = "error"\nexpect = "error"\ncomponent = "ghost"\n'),
     "requirement[0] (E).component", "no component 'ghost'"),
    (dict(req=""), "requirement", "a plan needs at least one [[requirement]]"),
    # what the fourth round of the reliability issue found: tracebacks, silent acceptance, misleading words
    (dict(top=TOP + '[matrix]\n"plant.sigma_w" = ["0.5", 1.0]\n'), "matrix.plant.sigma_w[0]", "a Real is a number"),
    (dict(top=TOP + '[matrix]\n"plant.sigma_w" = ["x"]\n'), "matrix.plant.sigma_w[0]", "a Real is a number"),
    (dict(top=TOP + '[matrix]\n"plant.sigma_w" = [[1], 2]\n'), "matrix.plant.sigma_w[0]", "a Real is a number"),
    (dict(top=TOP + '[matrix]\n"plant.seed" = [1979-05-27]\n'), "matrix.plant.seed[0]", "an Integer is a number"),
    (dict(top=TOP + '[matrix]\n"plant.seed" = [1, 1.0]\n'), "matrix.plant.seed", "lists a value twice"),
    (dict(case=CASE.replace('"bias"', '"stuck"')), "case[0].fault[0].value", "a stuck fault takes no value"),
    (dict(case=CASE.replace('"bias"', '"nan"')), "case[0].fault[0].value", "a nan fault takes no value"),
    (dict(case=CASE + "start = -5.0\n"), "case[0].fault[0].start", "before the run's start, 0"),
    (dict(case=CASE + "start = 1.0\nend = 1.0\n"), "case[0].fault[0].end", "not after its start"),
    (dict(top='description = 5\n' + TOP), "description", "5 is not a non-empty string"),
    (dict(top=f'description = "{"x" * 20_001}"\n' + TOP), "description", "20001 characters long; at most 20000"),
    (dict(req=REQ.replace('id = "DEPTH"', f'id = "{"D" * 1001}"')), "requirement[0]", "at most 1000"),
]


@pytest.mark.parametrize("change, key, why", BAD, ids=[f"{b[1]}:{b[2]}" for b in BAD])
def test_a_bad_plan_is_refused_naming_the_file_and_the_key(export, tmp_path, capsys, change, key, why):
    (export / "ref.csv").write_text('"time","z"\n0.0,1.0\n10.0,1.0\n')
    path = plan_file(export, **change)
    out = tmp_path / "out"
    assert main(["verify", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"{path}: {key}" in err and why in err, err
    assert not out.exists()


def test_a_file_that_is_not_toml_and_a_glob_that_matches_no_case(export, tmp_path, capsys):
    path = export / "broken.toml"
    path.write_text("system = [unclosed\n")
    assert main(["verify", str(path), "--out", str(tmp_path / "out")]) == 2
    assert f"{path}: not valid TOML" in capsys.readouterr().err
    good = plan_file(export)
    assert main(["verify", str(good), "--cases", "nothing*", "--out", str(tmp_path / "out")]) == 2
    assert "--cases 'nothing*': matches none of 'biased'" in capsys.readouterr().err
    with pytest.raises(PlanError) as info:  # every problem at once
        read_plan(plan_file(export, top=TOP + "colour = 1\nflavour = 2\n"))
    assert len(info.value.problems) == 2


def test_every_problem_of_a_requirement_is_listed_at_its_own_place(export, capsys):
    good = REQ.replace("DEPTH", "R{}")
    bad = '[[requirement]]\nid = "O"\nkind = "bound"\nsignal = "plant.nope"\nmin = 60.0\nmax = 50.0\ncolour = 1\n'
    path = plan_file(export, req="\n".join(good.format(i) for i in range(6)) + "\n" + bad)
    assert main(["verify", str(path)]) == 2
    err = capsys.readouterr().err
    for where, why in (("requirement[6] (O).colour", "unknown key"),
                       ("requirement[6] (O)", "min = 60.0 is not below max = 50.0"),
                       ("requirement[6] (O).signal", "'plant.nope': plant has no variable 'nope'")):
        assert f"{path}: {where}: {why}" in err, (where, err)
    assert "requirement[0] (O)" not in err


def test_a_plan_file_larger_than_a_plan_is_refused_unread(export, tmp_path, capsys):
    path = export / "huge.toml"
    path.write_text(TOP + f'description = "{"x" * 2**21}"\n' + REQ)
    assert main(["verify", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "a test plan is at most 1.0 MiB" in err and len(err) < 1000
