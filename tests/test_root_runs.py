"""The root-finding of the reproduce report's difference (a) without repeated runs
(vdsiflc/analysis/root_runs.py), held to vdsiflc.baselines, which runs every gain brentq asks
for and the root once more: the same K_s and the same metrics, to the bit, in fewer runs."""

from vdsiflc import baselines
from vdsiflc.analysis import root_runs
from vdsiflc.analysis.findings import MEASURED
from vdsiflc.depth_loop import DepthLoop
from vdsiflc.metrics import mission_metrics
from vdsiflc.paper import pareto_solution
from vdsiflc.scenario import load_scenario


class Counted:
    """A loop that counts its runs."""

    def __init__(self, loop):
        self.loop, self.runs = loop, 0

    def run(self, *args, **kwargs):
        self.runs += 1
        return self.loop.run(*args, **kwargs)


def test_siflc_a_is_baselines_to_the_bit_in_fewer_runs(fmus):
    mission, p1 = load_scenario("paper_mission"), pareto_solution(1)
    with DepthLoop(record=MEASURED) as loop:
        target = mission_metrics(loop.run(mission, p1))["itae"]
        assert root_runs.mission_itae(loop.run(mission, p1)) == target
        every, remembered = Counted(loop), Counted(loop)
        k_every, m_every = baselines.siflc_a(every, mission, p1, target, 0.8)
        k_once, m_once = root_runs.siflc_a(remembered, mission, p1, target, 0.8)
    assert k_once == k_every
    assert m_once == m_every
    assert remembered.runs <= every.runs - 3  # brentq's two ends again, and the root's run


def test_matched_run_keeps_the_run_of_the_gain_it_finds(fmus):
    mission, p1 = load_scenario("paper_mission"), pareto_solution(1)
    candidate = baselines.siflc_a_candidate(p1)
    q = lambda r: abs(mission_metrics(r)["blocks"][0]["q_extremum"])
    with DepthLoop(record=MEASURED) as loop:
        gain, run, n = root_runs.matched_run(loop, mission, candidate, q, 0.8, lo=p1["b"] / 2, hi=p1["b"])
        assert (gain, n) == baselines.matched_gain(loop, mission, candidate, q, 0.8, lo=p1["b"] / 2, hi=p1["b"])
        assert mission_metrics(run) == mission_metrics(loop.run(mission, candidate(gain)))
