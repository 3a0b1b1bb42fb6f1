"""Benchmark: build and solve each shipped biped problem (one start), the whole
``solve`` pipeline with mesh refinement and checks.

Run: ``python benchmarks/biped.py [PROBLEM ...] [--presolve P]`` (PROBLEM a file or a
shipped problem's name; default every shipped free-collocation biped).  Prints, per
problem, the NLP build time, IPOPT iterations, IPOPT wall time and its
function-evaluation share, the meshes solved, the whole command's wall and CPU time, and
the cost.  ``--presolve P`` overrides the files'
``transcription.presolve`` (the multistart on P intervals, then warm starts up to the
file's mesh).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import PROBLEM_DIR, resolve_problem
from spacegaits_ocp.solve import local_solve


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*")
    parser.add_argument("--presolve", type=int, default=None, metavar="P")
    args = parser.parse_args(argv)
    files = [resolve_problem(a) for a in args.problems] or sorted(
        p for p in PROBLEM_DIR.glob("biped_*.toml") if load(p)["transcription"]["method"] == "collocation")
    print(f"{'problem':22s} {'ok':>3s} {'build s':>8s} {'iters':>6s} {'IPOPT s':>8s} {'f-eval %':>9s} "
          f"{'meshes':>14s} {'total s':>8s} {'CPU s':>6s}  cost")
    for path in files:
        prob = load(path)
        if args.presolve is not None:
            prob = prob.with_changes({"transcription.presolve": args.presolve})
        t0, c0 = time.perf_counter(), time.process_time()
        rep = local_solve(prob, starts=1, workers=1, progress=None)
        total, cpu = time.perf_counter() - t0, time.process_time() - c0
        s = rep.solution.solver
        share = 100 * s.time_function_eval / s.wall_time if s.wall_time else 0.0
        meshes = "/".join(str(m) for m in s.meshes)
        print(f"{prob.name:22s} {'yes' if rep.success else 'no':>3s} {s.build_time:8.2f} {s.iterations:6d} "
              f"{s.wall_time:8.2f} {share:9.1f} {meshes:>14s} {total:8.2f} {cpu:6.2f}  "
              f"{prob.cost} = {rep.solution.costs[prob.cost]:.5g}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
