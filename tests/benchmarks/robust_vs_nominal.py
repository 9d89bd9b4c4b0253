"""Robust against nominal tuning: Pareto solution 1 on the 8 seas of models/tuning/robust.toml
(nominal, mean, worst), and two fronts (a `vdsiflc tune --config paper` run and a `--config
robust` run) each judged on the nominal sea, the 8-sea mean and each solution's worst sea
(hypervolume at the configuration's reference point).
Usage: python tests/benchmarks/robust_vs_nominal.py NOMINAL_RUN_DIR ROBUST_RUN_DIR"""

from __future__ import annotations

import argparse
import csv

import numpy as np

from vdsiflc.objectives import OBJECTIVES
from vdsiflc.paper import pareto_solution
from vdsiflc.tuning.config import load_config
from vdsiflc.tuning.evaluator import CandidateEvaluator
from vdsiflc.tuning.nsga2 import hypervolume


def front(run_dir: str, names: list[str]) -> list[dict]:
    with open(f"{run_dir}/pareto.csv") as f:
        return [{n: float(r[n]) for n in names} for r in csv.DictReader(f)]


def objectives(evaluations, suffix: str = "") -> np.ndarray:
    return np.array([[e.metrics[k + suffix] for k in OBJECTIVES] for e in evaluations])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("nominal_run")
    p.add_argument("robust_run")
    args = p.parse_args()
    robust = load_config("robust")
    names, ref = list(robust.variables), robust.hv_reference
    seas, nominal = CandidateEvaluator(robust), CandidateEvaluator(load_config("paper"))
    try:
        p1 = {k: v for k, v in pareto_solution(1).items() if k in names}
        n1, r1 = nominal(p1), seas(p1)
        print("Pareto solution 1 on the tuning scenario:")
        for k, col in zip(OBJECTIVES, ("t_s", "ITAE", "q_max"), strict=True):
            print(f"  {col:6s} nominal sea {n1.metrics[k]:.4g}, mean of 8 seas {r1.metrics[k]:.4g}, worst sea "
                  f"{r1.metrics[k + '_worst']:.4g} (worst / nominal {r1.metrics[k + '_worst'] / n1.metrics[k]:.3f})")
        for label, run in (("nominal front", args.nominal_run), ("robust front", args.robust_run)):
            candidates = front(run, names)
            on_nominal, on_seas = [nominal(c) for c in candidates], [seas(c) for c in candidates]
            print(f"{label} ({len(candidates)} solutions): HV on the nominal sea "
                  f"{hypervolume(objectives(on_nominal), ref):.5g}, of the 8-sea mean "
                  f"{hypervolume(objectives(on_seas), ref):.5g}, of the worst sea "
                  f"{hypervolume(objectives(on_seas, '_worst'), ref):.5g}")
            ratio = [s.metrics["settling_time_worst"] / n.metrics["settling_time"]
                     for s, n in zip(on_seas, on_nominal, strict=True)]
            print(f"  worst-sea t_s / nominal t_s: median {np.median(ratio):.3f}, max {np.max(ratio):.3f}")
    finally:
        seas.close()
        nominal.close()


if __name__ == "__main__":
    main()
