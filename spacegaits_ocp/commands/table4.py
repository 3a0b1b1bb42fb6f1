"""``spacegaits table4 [--solve]``: the seed's quadruped Table 4 beside this project's optima.

With ``--solve`` every quadruped problem (the shipped ``quadruped_*``, or those in
``--problems DIR``) is solved into ``RESULTS/<name>/`` first (summary.json, trajectory.csv,
solution.json and two figures; ``--plots all`` for every one).  Then ``RESULTS/table4.md`` and
``table4.csv`` (Earth and Mars design optima beside the seed's Table 4) and ``gaits.md`` /
``gaits.csv`` (one line per solved problem) are written from the result directories in RESULTS
(default ``results/quadruped/``).  Exit code 0 when every solve succeeded (or nothing was
solved), 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import os
from pathlib import Path

from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.commands.solve import add_plot_arguments
from spacegaits_ocp.errors import InputError


def register(subparsers) -> None:
    parser = subparsers.add_parser("table4", help="the seed's quadruped Table 4 and the solved quadruped gaits",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("--results", metavar="DIR", default="results/quadruped",
                        help="results directory (default results/quadruped)")
    parser.add_argument("--solve", action="store_true", help="solve every quadruped problem first")
    parser.add_argument("--problems", metavar="DIR", default=None,
                        help="solve the quadruped_*.toml files of DIR (default: the shipped ones)")
    parser.add_argument("--workers", type=int_at_least("--workers", 1), default=None,
                        help="processes for each multistart (default: one per start, at most the CPU count)")
    add_plot_arguments(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if args.problems is not None and not Path(args.problems).is_dir():
        raise InputError("command line", "--problems", args.problems, "an existing directory of quadruped_*.toml files")
    # imported here: keeps `spacegaits --help` and the other sub-commands from loading the experiment
    from spacegaits_ocp.experiments.table4 import run as run_table4
    from spacegaits_ocp.solve import default_progress

    ok, files = run_table4(Path(args.results), solve=args.solve,
                           problems=Path(args.problems) if args.problems else None, plots=args.plots,
                           workers=args.workers, progress=default_progress)
    for path in files:
        print(path)
    return 0 if all(ok) else 1
