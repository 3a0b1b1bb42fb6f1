"""``spacegaits transcriptions``: free collocation vs HZD for the six Table II problems.

Reads the free-collocation optima ``RESULTS/<cost>_<k0|kfree>/`` (``spacegaits compare``),
solves the shipped ``biped_hzd_*`` problems into ``RESULTS/hzd_<cost>_<k>/`` (two figures each;
``--plots all`` for every one), simulates every optimum in closed loop (``RESULTS/hzd_*/simulation/``,
``RESULTS/transcriptions/``) and writes ``RESULTS/transcriptions.md`` and ``transcriptions.json``
(RESULTS default ``results/biped/``).  ``--table-only`` rewrites the markdown from the JSON.
Exit code 0 when every HZD solve succeeded, 1 otherwise (the tables are still written), 2 for
bad input.
"""

from __future__ import annotations

import os
from pathlib import Path

from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.commands.solve import add_plot_arguments
from spacegaits_ocp.errors import InputError


def register(subparsers) -> None:
    parser = subparsers.add_parser("transcriptions", help="free collocation vs HZD: cost, solve time, "
                                   "closed-loop stability", description=__doc__.splitlines()[0])
    parser.add_argument("--results", metavar="DIR", default="results/biped",
                        help="results directory with the free optima of spacegaits compare (default results/biped)")
    parser.add_argument("--steps", type=int_at_least("--steps", 1), default=65,
                        help="closed-loop steps per simulation (default 65)")
    parser.add_argument("--table-only", action="store_true",
                        help="rewrite transcriptions.md from an existing transcriptions.json")
    add_plot_arguments(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    results = Path(args.results)
    # imported here: keeps `spacegaits --help` and the other sub-commands from loading the experiment
    from spacegaits_ocp.experiments import transcriptions
    from spacegaits_ocp.solve import default_progress

    if args.table_only:
        if not (results / "transcriptions.json").is_file():
            raise InputError("command line", "--results", str(results),
                             "a directory with transcriptions.json (run without --table-only first)")
        print(f"wrote {transcriptions.rewrite_markdown(results, args.steps)}")
        return 0
    rows = transcriptions.compare_transcriptions(results, args.steps, plots=args.plots, progress=default_progress)
    files = transcriptions.write_tables(results, rows, args.steps)
    print(f"wrote {files[-1]}")
    return 0 if all(r["hzd"]["success"] for r in rows) else 1
