"""``spacegaits solve PROBLEM.toml``: build and solve the NLP, check the gait, write results.

Writes DIR (default ``results/<name>/``): ``summary.json``, ``trajectory.csv``,
``solution.json`` and two PNG plots (``--plots all``: every plot of the model).  Exit code 0
when IPOPT succeeded and every physical check passed, 1 otherwise (the results are still
written, with ``"success": false`` and the reason); 2 for bad input (nothing is written).

``--guess RESULT_DIR`` starts the solve from a previous result of a compatible problem (the
same model and transcription method; the quadruped: the same contact sequence; any mesh,
scheme, cost or design: the back end interpolates it onto this problem's mesh,
:func:`spacegaits_ocp.records.read_solution`).  The stored solution is passed to
:func:`~spacegaits_ocp.solve.solve` as ``warm``: the design search over a free stiffness, the
presolve ladder and the warm-start cost (``solver.warm_start``) are skipped, and the local
solve starts from it on the file's mesh (then refines and checks as usual).  It is the only
start unless ``--starts N`` asks for N - 1 seeded guesses beside it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.records.common import PLOTS
from spacegaits_ocp.shipped import resolve_problem


def add_plot_arguments(parser: argparse.ArgumentParser) -> None:
    """--plots default|all|none and --no-plots (= --plots none): the figures of each result directory."""
    parser.add_argument("--plots", choices=PLOTS, default="default",
                        help="figures of each result directory: default (biped stick_figure.png, leg_forces.png; "
                             "quadruped stride_snapshots.png, footfall.png), all, none")
    parser.add_argument("--no-plots", dest="plots", action="store_const", const="none",
                        help="skip the PNG plots (--plots none)")


def add_solver_arguments(parser: argparse.ArgumentParser) -> None:
    """--starts, --workers, --seed, --plots / --no-plots (shared by solve and compare)."""
    parser.add_argument("--starts", type=int_at_least("--starts", 1), default=None,
                        help="multistart: number of initial guesses (default: the file's solver.starts)")
    parser.add_argument("--workers", type=int_at_least("--workers", 1), default=None,
                        help="processes for the multistart (default: one per start, at most the CPU count)")
    parser.add_argument("--seed", type=int_at_least("--seed", 0), default=None,
                        help="seed of the random initial guesses (default: the file's solver.seed)")
    add_plot_arguments(parser)


def register(subparsers) -> None:
    parser = subparsers.add_parser("solve", help="solve a problem file (best of N starts)",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("problem", metavar="PROBLEM",
                        help="a problem file, or the name of a shipped problem (see spacegaits list)")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="output directory (default results/<name>/)")
    parser.add_argument("--guess", metavar="RESULT_DIR", default=None,
                        help="start from the solution in RESULT_DIR (a result of the same model and transcription "
                        "method; quadruped: the same contact sequence; any mesh): skips the design search, the "
                        "presolve ladder and the warm-start cost; the only start unless --starts N")
    add_solver_arguments(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    # CasADi, scipy and the result writers load when a solve runs, not for `spacegaits --help`
    from spacegaits_ocp import records
    from spacegaits_ocp.solve import default_progress, solve

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    prob = problem_file.load(resolve_problem(args.problem))
    out = Path(args.out) if args.out else Path("results") / prob.name
    warm, starts = None, args.starts
    if args.guess is not None:
        warm = records.read_solution(args.guess, prob, source="command line", key="--guess")
        starts = 1 if starts is None else starts
        default_progress(f"{prob.name}: starting from {args.guess} (a solution of {warm.problem})")
    result = solve(prob, starts=starts, workers=args.workers, seed=args.seed, warm=warm, progress=default_progress)
    summary = records.write_result(result, out, plots=args.plots)
    print(records.outcome_line(result, summary, out))
    return 0 if result.success else 1
