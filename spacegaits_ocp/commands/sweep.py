"""``spacegaits sweep PROBLEM.toml --set KEY=V1,V2,..``: a parameter study, one solve per case.

Cases are the Cartesian product of the ``--set`` options (``KEY=START:STOP:COUNT`` for an
evenly spaced range).  Writes DIR (default ``results/<name>_sweep/``): ``sweep.csv`` (one row
per case, rewritten after every case), ``cases/<case>/`` (each case's solve results, no figures
unless ``--case-plots``),
``sweep_costs.png`` and ``sweep_hildebrand.png``.  An interrupted study resumes: finished
cases are read back, not solved again.  Exit code 0 when every case succeeded, 1 otherwise.
"""

from __future__ import annotations

import os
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
                        help="cases solved at once (processes; default 1)")
    parser.add_argument("--executor", default="local", help="local (processes) or dask")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="dask scheduler address (default: a local dask cluster)")
    parser.add_argument("--starts", type=int_at_least("--starts", 1), default=None,
                        help="multistart per case (default: the file's solver.starts)")
    parser.add_argument("--seed", type=int_at_least("--seed", 0), default=None)
    parser.add_argument("--case-plots", nargs="?", const="default", default="none", choices=("default", "all"),
                        help="also write each case's figures (default: the two of a result directory; all)")
    parser.set_defaults(run=run)


def run(args) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # imported here: keeps `spacegaits --help` and the other sub-commands from loading the
    # experiments, the solver and matplotlib
    from spacegaits_ocp.experiments.sweep import EXECUTORS, parse_setting, run_sweep
    from spacegaits_ocp.plots.sweep import plot_costs, plot_study_hildebrand
    from spacegaits_ocp.solve import default_progress

    base = problem_file.load(resolve_problem(args.problem))
    if not args.settings:
        raise InputError("command line", "--set", "(none)", "at least one --set KEY=V1,V2,..")
    if args.executor not in EXECUTORS:
        raise InputError("command line", "--executor", args.executor, "one of " + ", ".join(EXECUTORS))
    settings = [parse_setting(s, base) for s in args.settings]
    out = Path(args.out) if args.out else Path("results") / f"{base.name}_sweep"
    n = 1
    for s in settings:
        n *= len(s.values)
    default_progress(f"{base.name}: sweep of {n} case(s) over " + ", ".join(s.key for s in settings)
                     + f", {args.workers} worker(s), results in {out}/")
    result = run_sweep(base, settings, out, workers=args.workers, starts=args.starts, seed=args.seed,
                       plots=args.case_plots, executor=args.executor, scheduler=args.scheduler,
                       progress=default_progress)
    costs = [c for c in ("J1", "J2", "J3", "seed") if any(c in r for r in result.rows)]
    numeric = [s.key for s in settings if all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                              for v in s.values)]
    if numeric and costs:
        plot_costs(result.rows, numeric[0], costs, out / "sweep_costs.png")
    plot_study_hildebrand(result.rows, [s.key for s in settings], out / "sweep_hildebrand.png")
    print(f"{base.name}: {len(result.rows)} case(s), {result.failed} failed, {result.reused} read back "
          f"from an earlier run; table in {out}/sweep.csv")
    return 0 if result.failed == 0 else 1
