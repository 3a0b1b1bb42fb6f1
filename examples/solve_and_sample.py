"""Solve a shipped problem from Python, sample the gait and write its result directory.

Shows the Python API behind ``spacegaits solve``: a shipped problem file
(:func:`spacegaits_ocp.shipped.problem_path`, :func:`spacegaits_ocp.problem.load`) made
coarse with :meth:`~spacegaits_ocp.problem.Problem.with_changes`, solved by
:func:`spacegaits_ocp.solve.solve` (a :class:`~spacegaits_ocp.solve.result.SolveResult`),
its costs, its trajectory sampled at any times with ``result.solution.sample(t)``, and the
result directory (``summary.json``, ``trajectory.csv``, ``solution.json``) written by
:func:`spacegaits_ocp.records.write_result`.  The directory can start another solve:
``spacegaits solve biped_J1_k0 --guess OUT_DIR``.

The problem is the compliant biped for J1 at k = 0 (``biped_J1_k0``) on 10 collocation
intervals from one start (the shipped file: 30 intervals after a presolve ladder, 2 starts);
the mesh is refined if a check needs it.  About 5 s on a quiet machine.

Run from the repository root::

    python examples/solve_and_sample.py [OUT_DIR]     # default results/examples/solve_and_sample
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from spacegaits_ocp import records
from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import problem_path
from spacegaits_ocp.solve import solve
from spacegaits_ocp.solve.result import SolveResult

#: Columns of the samples printed (units in the README's trajectory.csv table).
COLUMNS = ("t", "q5", "dq5", "u1", "grf_y", "com_x", "com_y")


def main(out_dir, intervals: int = 10, samples: int = 5, plots: bool = False) -> SolveResult:
    """Solve ``biped_J1_k0`` on ``intervals`` intervals, print its costs and ``samples`` rows
    of the trajectory, write the result directory ``out_dir``; returns the result."""
    problem = load(problem_path("biped_J1_k0")).with_changes(
        {"transcription.intervals": intervals, "transcription.presolve": 0, "solver.starts": 1})
    result = solve(problem, progress=None)
    sol = result.solution
    print(f"{problem.name}: {'success' if result.success else 'FAILED: ' + result.reason}")
    print("costs: " + ", ".join(f"{name} = {value:.6g}" for name, value in sol.costs.items()))
    print(f"step time T = {sol.step_time:.4f} s, speed {sol.speed:.4f} m/s, k = {sol.stiffness:.1f} N/m, "
          f"{sol.N} intervals, {sol.solver.iterations} IPOPT iterations")
    t = np.linspace(0.0, sol.step_time, samples)
    table = sol.sample(t)  # column name -> (samples,) array
    print("  ".join(f"{c:>10}" for c in COLUMNS))
    for i in range(samples):
        print("  ".join(f"{table[c][i]:10.4f}" for c in COLUMNS))
    summary = records.write_result(result, out_dir, plots=plots)
    print(records.outcome_line(result, summary, out_dir))
    return result


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/examples/solve_and_sample"), plots=True)
