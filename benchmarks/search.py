"""Benchmark: the design search over k of every shipped problem with a free stiffness.

Run: ``python benchmarks/search.py [PROBLEM ...] [--workers 1,2]`` (PROBLEM a file or a
shipped name; default every shipped problem whose ``design.k_mode`` is free).  Prints, per
problem and worker count, the whole search's wall and CPU time (this process and its
workers), the number of NLP solves it ran (profile points times their starts, joint solves,
the local multistart, the final refinement) and their IPOPT iterations, the reported cost
and k, and whether the certificate holds.  Targets (issue 7, this 2-core machine, kernel
cache warm): the biped J1 search under 15 s, the biped J2 one under 30 s, a quadruped
design search under 60 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import PROBLEM_DIR, resolve_problem
from spacegaits_ocp.solve import search_solve
from spacegaits_ocp.solve.search import searches


def _cpu() -> float:
    """CPU seconds of this process and its finished children."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def count_solves(result) -> tuple[int, int]:
    """(solves, IPOPT iterations) of a search: profile points (every start tried), joint solves,
    the local multistart, and the final solve with its refinement."""
    s = result.search
    solves = sum(len(p["tried"]) for p in s["profile"])  # every start of both chains
    solves += len(s["joint"]) + len(s["local"]["starts"]) + len(result.history)
    iterations = s["iterations"]["profile"] + s["iterations"]["joint"] + s["iterations"]["local"]
    iterations += result.solution.solver.iterations
    return solves, iterations


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*")
    parser.add_argument("--workers", default="1,2", help="worker counts to time, comma separated")
    args = parser.parse_args(argv)
    files = [resolve_problem(a) for a in args.problems] or sorted(
        p for p in PROBLEM_DIR.glob("*.toml") if searches(load(p)))
    print(f"{'problem':24s} {'workers':>7s} {'wall s':>7s} {'CPU s':>7s} {'solves':>6s} {'iters':>6s} "
          f"{'cost':>10s} {'k [N/m]':>9s} certificate")
    for path in files:
        prob = load(path)
        for workers in (int(w) for w in args.workers.split(",")):
            t0, c0 = time.perf_counter(), _cpu()
            res = search_solve(prob, workers=workers, progress=None)
            wall, cpu = time.perf_counter() - t0, _cpu() - c0
            solves, iterations = count_solves(res)
            print(f"{prob.name:24s} {workers:7d} {wall:7.1f} {cpu:7.1f} {solves:6d} {iterations:6d} "
                  f"{res.cost:10.5g} {res.solution.design['k']:9.1f} "
                  f"{'holds' if res.search['certificate']['holds'] else 'FAILS'}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
