"""``spacegaits sweep PROBLEM.toml --set KEY=V1,V2,..``: a parameter study, one solve per case.

Cases are the Cartesian product of the ``--set`` options (``KEY=START:STOP:COUNT`` for an
evenly spaced range).  By default they are solved by continuation: the cases that share every
value but the ``--chain`` key's (default: the last ``--set`` key) form a chain, in the order of
that key's values; the first case of a chain is solved from its own starts, each later one from
its predecessor's stored solution (and, with ``--starts N``, also from N cold starts; the better
kept).  A chain runs in one worker, the chains in parallel, so that the results do not depend
on ``--workers`` or on where a resumed run restarted.  ``--cold`` solves every case on its own.

Writes DIR (default ``results/<name>_sweep/``): ``sweep.csv`` (one row per case, rewritten
after every case; ``start`` says which start won, ``iterations_total`` counts the case's
solves), ``cases/<case>/`` (each case's solve results, no figures unless ``--case-plots``),
``sweep_costs.png`` and ``sweep_hildebrand.png``.  One progress line per finished case (done /
total, failures, rate, time left).  A case whose solve raises is recorded in sweep.csv with the
reason; the sweep goes on.  SIGINT or SIGTERM stops the workers at once and writes sweep.csv
(exit code 130 / 143); the same command again resumes: finished cases are read back, not
solved again.  Exit code 0 when every case succeeded, 1 otherwise.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.shipped import resolve_problem


def register(subparsers) -> None:
    parser = subparsers.add_parser("sweep", help="parameter study: one solve per combination of values",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("problem", metavar="PROBLEM",
                        help="a problem file, or the name of a shipped problem (see spacegaits list)")
    parser.add_argument("--set", dest="settings", action="append", metavar="KEY=V1,V2,..", default=[],
                        help="a problem key (table.key) and its values, or KEY=START:STOP:COUNT; repeat "
                             "for a grid")
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default "
                        "results/<name>_sweep/)")
    parser.add_argument("--workers", type=int_at_least("--workers", 1), default=1,
                        help="chains solved at once (processes; default 1: in this process)")
    parser.add_argument("--executor", default="local", help="local (processes) or dask")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="dask scheduler address (default: a local dask cluster)")
    parser.add_argument("--starts", type=int_at_least("--starts", 1), default=None,
                        help="multistart per case (default: the file's solver.starts at a chain's first "
                             "case, the predecessor alone at the others)")
    parser.add_argument("--chain", metavar="KEY", default=None,
                        help="the --set key along which cases start from their predecessor (default: the "
                             "last --set key)")
    parser.add_argument("--cold", action="store_true",
                        help="no continuation: every case from its own starts")
    parser.add_argument("--seed", type=int_at_least("--seed", 0), default=None)
    parser.add_argument("--case-plots", nargs="?", const="default", default="none", choices=("default", "all"),
                        help="also write each case's figures (default: the two of a result directory; all)")
    parser.set_defaults(run=run)


def run(args) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # imported here: keeps `spacegaits --help` and the other sub-commands from loading the
    # experiments, the solver and matplotlib
    from spacegaits_ocp.experiments.sweep import EXECUTORS, SweepInterrupted, chains, parse_setting, run_sweep
    from spacegaits_ocp.plots.sweep import plot_costs, plot_study_hildebrand
    from spacegaits_ocp.solve import default_progress

    base = problem_file.load(resolve_problem(args.problem))
    if not args.settings:
        raise InputError("command line", "--set", "(none)", "at least one --set KEY=V1,V2,..")
    if args.executor not in EXECUTORS:
        raise InputError("command line", "--executor", args.executor, "one of " + ", ".join(EXECUTORS))
    settings = [parse_setting(s, base) for s in args.settings]
    out = Path(args.out) if args.out else Path("results") / f"{base.name}_sweep"
    groups = chains(settings, args.chain, args.cold)
    n = sum(len(g) for g in groups)
    how = "each case on its own" if args.cold else \
        f"{len(groups)} chain(s) along {args.chain or settings[-1].key}"
    default_progress(f"{base.name}: sweep of {n} case(s) over " + ", ".join(s.key for s in settings)
                     + f", {how}, {args.workers} worker(s), results in {out}/")
    try:
        result = run_sweep(base, settings, out, workers=args.workers, starts=args.starts, seed=args.seed,
                           plots=args.case_plots, executor=args.executor, scheduler=args.scheduler,
                           progress=default_progress, chain=args.chain, cold=args.cold)
    except SweepInterrupted as stop:
        print(f"{base.name}: sweep {stop}: {stop.finished} of {n} case(s) finished, in {out}/sweep.csv; "
              "run the same command again to resume", file=sys.stderr)
        return 128 + stop.signum
    costs = [c for c in ("J1", "J2", "J3", "seed") if any(c in r for r in result.rows)]
    numeric = [s.key for s in settings if all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                              for v in s.values)]
    if numeric and costs:
        plot_costs(result.rows, numeric[0], costs, out / "sweep_costs.png")
    plot_study_hildebrand(result.rows, [s.key for s in settings], out / "sweep_hildebrand.png")
    print(f"{base.name}: {len(result.rows)} case(s), {result.failed} failed, {result.reused} read back "
          f"from an earlier run; table in {out}/sweep.csv")
    return 0 if result.failed == 0 else 1
