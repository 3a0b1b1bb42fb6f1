"""Benchmark: the HZD transcription on each shipped ``biped_hzd_*`` problem.

Run: ``python benchmarks/hzd.py [--compile auto|never] [PROBLEM ...]`` (PROBLEM a file or
a shipped problem's name).  Prints, per problem, the whole solve of one start
(:func:`spacegaits_ocp.solve.solve` with ``starts=1``, the analytic guess:
NLP build, IPOPT, extraction and checks) in wall and CPU time (``time.process_time``, less
distorted by other processes), split into the build (kernels and NLP, IPOPT's solver object),
IPOPT (iterations, wall time, function-evaluation share) and the extraction and checks; then
IPOPT from two seeded random guesses on the same NLP.  The first run with ``--compile auto``
on a cold kernel cache ($SPACEGAITS_CACHE) compiles the kernels and the check functions
(printed separately, before the solves).  The Fig. 2 study by HZD is timed by its command:
``spacegaits study fig2_hzd --workers 2`` prints its wall time.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import PROBLEM_DIR, resolve_problem
from spacegaits_ocp.solve import backend_named, local_solve
from spacegaits_ocp.solve.hzd_solution import check_functions
from spacegaits_ocp.transcription.biped_common import robot_parameters
from spacegaits_ocp.transcription.hzd import hzd_kernels


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compile", choices=("auto", "never"), default="auto")
    ap.add_argument("problems", nargs="*")
    args = ap.parse_args(argv)
    files = [resolve_problem(a) for a in args.problems] or sorted(PROBLEM_DIR.glob("biped_hzd_*.toml"))
    t0, c0 = time.perf_counter(), time.process_time()
    backend = backend_named("biped-hzd")
    model = backend.model
    print(f"models built in {time.perf_counter() - t0:.2f} s wall, {time.process_time() - c0:.2f} s CPU")
    if args.compile == "auto":
        prob = load(files[0])
        M = prob["transcription"]["bezier_degree"]
        t0, c0 = time.perf_counter(), time.process_time()
        k = hzd_kernels(model, backend.hzd_model(M), robot_parameters(prob), compile=True)
        fns = check_functions(model, backend.hzd_model(M), compile=True)
        print(f"kernels: compiled = {k.compiled} (check functions {fns.compiled}), NLP kernels' code generation "
              f"and gcc {k.seconds:.1f} s (0: cached); all {time.perf_counter() - t0:.2f} s wall, "
              f"{time.process_time() - c0:.2f} s CPU (gcc runs in a subprocess)")
    print(f"{'problem':20s} {'start':>5s} {'total s':>8s} {'CPU s':>6s} {'build s':>7s} {'iters':>5s} "
          f"{'IPOPT s':>7s} {'f-eval %':>8s} {'checks s':>8s}  result")
    for path in files:
        prob = load(path).with_changes({"solver.compile": args.compile})
        t0, c0 = time.perf_counter(), time.process_time()
        rep = local_solve(prob, starts=1, workers=1, progress=None)
        total, cpu = time.perf_counter() - t0, time.process_time() - c0
        info, sol = rep.solution.solver, rep.solution
        share = 100 * info.time_function_eval / info.wall_time if info.wall_time else 0.0
        checks = total - info.build_time - info.wall_time
        print(f"{prob.name:20s} {0:5d} {total:8.2f} {cpu:6.2f} {info.build_time:7.2f} {info.iterations:5d} "
              f"{info.wall_time:7.2f} {share:8.1f} {checks:8.2f}  {prob.cost} = {sol.costs[prob.cost]:.5g}, "
              f"k = {sol.stiffness:.1f}, delta_zero^2 = {sol.delta_zero_sq:.4f}, "
              + ("checks passed" if rep.checks.passed else "FAILED " + ",".join(rep.checks.failed())),
              flush=True)
        ocp = rep.ocp
        for i in (1, 2):
            w0 = ocp.guess_from_shape(ocp.random_shape(np.random.default_rng([0, i])))
            c0 = time.process_time()
            r = ocp.nlp.solve(w0)
            share = 100 * r.time_function_eval / r.wall_time if r.wall_time else 0.0
            print(f"{prob.name:20s} {i:5d} {'':8s} {time.process_time() - c0:6.2f} {'':7s} {r.iterations:5d} "
                  f"{r.wall_time:7.2f} {share:8.1f} {'':8s}  {r.status}, {prob.cost} = {r.f:.5g}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
