"""Benchmark: the HZD transcription on each shipped ``problems/biped_hzd_*.toml``.

Run: ``python benchmarks/hzd.py [PROBLEM.toml ...]`` (from the repository root).  Prints,
per problem, the NLP + IPOPT build time (SX expansion), then for the analytic default
guess and two seeded random guesses the IPOPT status, iterations, wall time and
function-evaluation share, and the time of the post-solve integration and checks.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from spacegaits_ocp.models.biped import build_biped
from spacegaits_ocp.models.biped_hzd import build_biped_hzd
from spacegaits_ocp.problem import load
from spacegaits_ocp.solution import SolverInfo
from spacegaits_ocp.solve import ipopt_options
from spacegaits_ocp.solve_hzd import EXPAND, check_hzd_solution, extract
from spacegaits_ocp.transcription.hzd import BipedHZDOCP

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str]) -> int:
    files = [Path(a) for a in argv] or sorted((ROOT / "problems").glob("biped_hzd_*.toml"))
    model = build_biped()
    hzd = {}
    print(f"{'problem':22s} {'build s':>8s} {'start':>5s} {'status':>16s} {'iters':>6s} {'IPOPT s':>8s} "
          f"{'f-eval %':>9s} {'checks s':>8s}  cost")
    for path in files:
        prob = load(path)
        M = prob["transcription"]["bezier_degree"]
        hzd.setdefault(M, build_biped_hzd(model, M))
        t0 = time.perf_counter()
        ocp = BipedHZDOCP(prob, model, hzd[M])
        ocp.nlp.build_solver(ipopt_options(prob), expand=EXPAND)
        build = time.perf_counter() - t0
        shapes = [ocp.default_shape()] + [ocp.random_shape(np.random.default_rng([0, i])) for i in (1, 2)]
        for i, sh in enumerate(shapes):
            r = ocp.nlp.solve(ocp.guess_from_shape(sh))
            t1 = time.perf_counter()
            sol = extract(ocp, r, SolverInfo(r.status, r.success, r.iterations, r.wall_time, r.time_function_eval))
            check_hzd_solution(sol, prob)
            checks = time.perf_counter() - t1
            share = 100 * r.time_function_eval / r.wall_time if r.wall_time else 0.0
            print(f"{prob.name:22s} {build if i == 0 else 0:8.2f} {i:5d} {r.status[:16]:>16s} {r.iterations:6d} "
                  f"{r.wall_time:8.2f} {share:9.1f} {checks:8.2f}  {prob.cost} = {r.f:.5g}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
