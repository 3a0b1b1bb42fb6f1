"""Audit: fixed-k solves of a k-free problem against its reported optimum (issue 7's "done when").

Run: ``python benchmarks/audit.py PROBLEM [--reported RESULT_DIR] [--k 5000,7000,...] [--random N]``
(PROBLEM a file or a shipped name).  The reported optimum is read from ``RESULT_DIR/summary.json``
(a ``spacegaits solve`` or ``compare`` result), or found by ``spacegaits solve``'s own search
when no directory is given.  Then the same file is solved with ``design.k_mode = "fixed"`` at
each ``--k`` value and at ``--random`` values drawn log-uniformly inside the file's bounds
(seed ``--seed``), with the file's own starts, seed and refinement, exactly as
``spacegaits solve`` with k fixed does.  Prints each fixed-k cost, its mesh, and whether it
beats the reported optimum by more than 1 % and more than 1e-5 (a counterexample), and the
count of counterexamples.  Exit code 1 when there is one.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import resolve_problem
from spacegaits_ocp.solve import solve

#: A fixed-k cost is a counterexample when below the reported one by more than both of these.
RELATIVE, ABSOLUTE = 1e-2, 1e-5


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem")
    parser.add_argument("--reported", type=Path, help="result directory holding the reported optimum")
    parser.add_argument("--k", default="", help="fixed stiffnesses [N/m], comma separated")
    parser.add_argument("--random", type=int, default=0, help="further stiffnesses, log-uniform in the bounds")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    prob = load(resolve_problem(args.problem))
    ds = prob["design"]
    if args.reported is not None:
        summary = json.loads((args.reported / "summary.json").read_text())
        reported, k_rep = summary["costs"][prob.cost], summary["design"]["k"]
    else:
        t0 = time.perf_counter()
        res = solve(prob, progress=None)
        reported, k_rep = res.cost, res.solution.design["k"]
        print(f"search: {time.perf_counter() - t0:.0f} s")
    print(f"{prob.name}: reported {prob.cost} = {reported:.6g} at k = {k_rep:.6g} N/m")
    ks = [float(v) for v in args.k.split(",") if v]
    lo = max(ds["k_min"], 1e-3 * ds["k_max"])
    ks += list(np.exp(np.random.default_rng(args.seed).uniform(np.log(lo), np.log(ds["k_max"]), args.random)))
    print(f"{'k [N/m]':>10s} {'cost':>11s} {'mesh':>5s} {'wall s':>7s} verdict")
    beaten = 0
    for k in ks:
        t0 = time.perf_counter()
        r = solve(prob.with_changes({"design.k_mode": "fixed", "design.k": k}), progress=None)
        below = r.success and r.cost < reported * (1 - RELATIVE) and reported - r.cost > ABSOLUTE
        beaten += below
        verdict = "COUNTEREXAMPLE" if below else ("failed" if not r.success else "ok")
        mesh = r.solution.mesh_size  # intervals; per phase (a list) for the quadruped
        mesh = "+".join(str(m) for m in mesh) if isinstance(mesh, (list, tuple)) else str(mesh)
        print(f"{k:10.5g} {r.cost:11.5g} {mesh:>5s} {time.perf_counter() - t0:7.1f} {verdict}", flush=True)
    print(f"{beaten} of {len(ks)} fixed-k solves beat the reported optimum by more than "
          f"{RELATIVE:.0%} and {ABSOLUTE:g}")
    return 1 if beaten else 0


if __name__ == "__main__":
    raise SystemExit(main())
