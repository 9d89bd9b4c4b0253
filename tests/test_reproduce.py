"""`vdsiflc reproduce --quick`: every figure and table is there, and each number in the
tables is what the metrics give for the run kept beside the report."""

import json
import re
import subprocess
import sys

import pytest
from fmpy.util import read_csv

from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics
from vdsiflc.paper import pareto_solution
from vdsiflc.scenario import load_scenario

pytestmark = pytest.mark.slow  # the whole module: reproduce --quick / valgrind and sanitizers

FIGURES = ("fig05_06_orders.png", "fig08_09_scales.png", "fig11_waves.png", "fig12_mission.png")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    proc = subprocess.run([sys.executable, "-m", "vdsiflc.cli", "reproduce", "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, (out / "report.md").read_text(), json.loads((out / "tables.json").read_text())


def table(md: str, heading: str) -> list[list[str]]:
    """The rows of the first table after a heading."""
    lines = md.split(f"## {heading}", 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| "))
    rows = []
    for line in lines[start + 2:]:  # after the header and the separator
        if not line.startswith("| "):
            break
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]])
    return rows


def test_every_figure_and_table_is_there(report):
    out, md, _ = report
    for fig in FIGURES:
        assert (out / fig).stat().st_size > 20_000 and f"]({fig})" in md
    for heading in ("Headline claims", "Figures 5 and 6", "Figures 8 and 9", "Figure 11", "Figure 12 and Table 6",
                    "Table 7", "Table 5", "Where our numbers differ", "The four differences from the paper, tested"):
        assert f"## {heading}" in md
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(FIGURES)  # self-contained
    assert (out / "tune" / "pareto.csv").is_file()


def test_table_numbers_are_the_metrics_of_the_kept_runs(report):
    out, md, data = report
    recomputed = {name: mission_metrics(read_csv(str(out / "runs" / f"{name}.csv")))
                  for name in ("vdsiflc", "siflc_a", "siflc_b", "vdsiflc_strong50", "siflc_b_strong50",
                               "vdsiflc_lag", "vdsiflc_lag_strong50")}
    assert json.loads(json.dumps(recomputed, default=float)) == data["metrics"]
    rows = table(md, "Figure 12 and Table 6")
    vd, sa = recomputed["vdsiflc"], recomputed["siflc_a"]
    for i in range(4):
        assert rows[i][1] == f"{vd['blocks'][i]['settling_time']:.4f}"
        assert rows[i][2] == f"{sa['blocks'][i]['settling_time']:.4f}"
        assert rows[i][5] == f"{vd['blocks'][i]['q_extremum']:.4f}"
        assert rows[i][6] == f"{sa['blocks'][i]['q_extremum']:.4f}"
        assert rows[i][9] == f"{vd['blocks'][i]['theta_extremum_deg']:.4f}"
    assert rows[4][1] == f"{vd['log_itae']:.4f}" and rows[4][3] == "14.5276"  # ours, then the paper's
    # SIFLC-A was tuned to VD-SIFLC's ITAE
    assert sa["itae"] == pytest.approx(vd["itae"], rel=1e-6)
    rows7 = table(md, "Table 7")
    for i, r in enumerate(rows7):
        assert r[1] == f"{recomputed['vdsiflc']['ise_q'][i]['ise']:.4f}"
        assert r[3] == f"{recomputed['siflc_b']['ise_q'][i]['ise']:.4f}"
        assert r[4] == f"{recomputed['vdsiflc_strong50']['ise_q'][i]['ise']:.4f}"
    rows5 = table(md, "Table 5")
    ts = [r["t_s"] for r in data["pareto"]]
    assert rows5[7][0] == "t_s" and rows5[7][1] == f"{min(ts):.4f}" and rows5[7][2] == f"{max(ts):.4f}"


def test_claims_get_quantitative_verdicts_computed_from_the_runs(report):
    """Each verdict follows from the kept runs' metrics and the claim as models/paper/tables.toml
    states it (read here with tomllib, not through vdsiflc.paper)."""
    import tomllib

    from vdsiflc.paths import MODELS

    claimed = tomllib.loads((MODELS / "paper" / "tables.toml").read_text())["claims"]
    out, md, data = report
    rows = table(md, "Headline claims")
    assert len(rows) == len(data["claims"]) == 7
    m = {n: mission_metrics(read_csv(str(out / "runs" / f"{n}.csv"))) for n in ("vdsiflc", "siflc_a")}
    for row, key, claim in ((rows[0], "q_extremum", "q_extremum_ratio"), (rows[1], "theta_extremum_deg",
                                                                           "theta_extremum_ratio")):
        ratios = [abs(v[key]) / abs(a[key])
                  for v, a in zip(m["vdsiflc"]["blocks"], m["siflc_a"]["blocks"], strict=True)]
        smaller = "yes" if max(ratios) < 1 else "no"
        near = "yes" if all(abs(r - claimed[claim]) <= claimed["about"] * claimed[claim] for r in ratios) else "no"
        assert row[3].startswith(f"smaller: {smaller}; about {round(100 * claimed[claim])}%: {near} (")
        assert f"{round(100 * min(ratios))}%" in row[2]
    ise_vd = [v["ise"] for v in data["metrics"]["vdsiflc"]["ise_q"]]
    ise_b = [b["ise"] for b in data["metrics"]["siflc_b"]["ise_q"]]
    below = sum(v < b for v, b in zip(ise_vd, ise_b, strict=True))
    assert rows[2][2] == f"{below} of 4" and rows[2][3].startswith(
        f"{below} of 4: {'yes' if below >= claimed['ise_windows_lower'] else 'no'}")
    assert rows[6][3].startswith("faster: yes; about 6 x: no (")  # thousands of times real time, not 6


def test_paper_table5_is_kept_as_data():
    from vdsiflc.paper import paper_tables, table5_spans

    t5 = paper_tables()["table5"]
    assert len(t5["rows"]) == 7 and all(len(r) == len(t5["columns"]) for r in t5["rows"])
    spans = table5_spans()
    assert spans["alpha3"] == (0.6937, 1.4123) and spans["t_s"] == (25.5903, 99.6377)  # TABLES.md, Table 5


def test_differences_section_is_recomputed_from_the_runs(report):
    """The four difference tables: their literal rows are the kept runs' numbers (Table 7's ISE
    integrated here with scipy, over the windows and over the blocks), and each table shows
    tables.json's numbers."""
    from scipy.integrate import trapezoid

    out, md, data = report
    diffs = {d["key"]: d for d in data["differences"]}
    assert sorted(diffs) == ["a", "b", "c", "d"]
    mission = load_scenario("paper_mission")
    runs = {n: read_csv(str(out / "runs" / f"{n}.csv")) for n in ("vdsiflc", "siflc_a", "siflc_b")}

    def ise(r, a, b):
        m = (r["time"] >= a - 1e-9) & (r["time"] <= b + 1e-9)
        return trapezoid(r["plant.q"][m] ** 2, r["time"][m])

    blocks = next(h["values"] for h in diffs["d"]["hypotheses"] if h["label"] == "ISE over each whole block")
    for over, row in ((mission.windows, diffs["d"]["literal"]), ([(a, a + 360.0) for a in mission.times], blocks)):
        vd, b = [ise(runs["vdsiflc"], *w) for w in over], [ise(runs["siflc_b"], *w) for w in over]
        assert row[0] == pytest.approx(sum(vd) / 4, rel=1e-9) and row[1] == pytest.approx(sum(b) / 4, rel=1e-9)
        assert row[2] == sum(x < y for x, y in zip(vd, b, strict=True))
    sa = mission_metrics(runs["siflc_a"])["blocks"][0]  # (a)'s literal row is Table 6's SIFLC-A
    assert diffs["a"]["literal"][:3] == [sa["q_extremum"], sa["theta_extremum_deg"], sa["settling_time"]]
    for d in diffs.values():
        rows = [[c.replace("\\|", "|") for c in r] for r in table(md, f"({d['key']})")]  # '### (a) ...'
        assert len(rows) == len(d["hypotheses"]) + 2 and rows[0][0] == "literal reading (the default)"
        assert rows[-1][0] == "the paper"
        for row, h in zip(rows[1:], d["hypotheses"], strict=False):
            assert row[0] == h["label"] and row[-1] == h["verdict"]
            for cell, n, v in zip(row[1:], d["numbers"], h["values"], strict=False):
                assert cell == (f"{v:.0f}" if n["count"] else f"{v:.4f}")
    assert "What ships by default: the literal reading" in md


def test_difference_a_tries_every_reading_of_the_first_second(report):
    """(a) carries the readings of VD-SIFLC's pitch angle, each row's theta/q its own
    |theta| / |q|; the servo-lag row is an FMU run with that lag, recomputed here."""
    from vdsiflc.analysis.theta_readings import OUSTALOUP, SAMPLE_PERIODS, SERVO_LAGS

    _, md, data = report
    a = next(d for d in data["differences"] if d["key"] == "a")
    rows = {h["label"]: h["values"] for h in a["hypotheses"]}
    wanted = [f"stern-plane servo lag {tau:g} s" for tau in SERVO_LAGS] + [
        f"sample period h = {h * 1e3:g} ms" for h in SAMPLE_PERIODS] + [
        "the fractional derivative of -z, not of e (fd_input = 1)"]
    assert all(w in rows for w in wanted), sorted(rows)
    assert sum(label.startswith("Oustaloup's derivative") for label in rows) == len(OUSTALOUP)
    assert any(label.startswith("stern-plane travel limited to 30 deg") for label in rows)
    for values in [a["literal"], *rows.values()]:
        assert values[6] == pytest.approx(abs(values[5]) / abs(values[4]), rel=1e-12)
    with DepthLoop() as loop:
        lag = mission_metrics(loop.run(load_scenario("paper_mission"),
                                       {**pareto_solution(1), "plant.servo_tau": 0.2}))["blocks"][0]
    assert rows["stern-plane servo lag 0.2 s"][4:6] == [lag["q_extremum"], lag["theta_extremum_deg"]]
    facts = a["facts"]
    assert facts["reverses_literal"] is True and isinstance(facts["reverses_minus_z"], bool)
    summary = [r for rs in facts["theta_readings"].values() for r in rs]
    assert len(summary) == len(wanted) + len(OUSTALOUP) + 1
    assert all(rows[r["reading"]][6] == r["theta_per_q"] for r in summary)
    assert "What stays open: the shapes of the membership functions" in md
