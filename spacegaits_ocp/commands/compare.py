"""``spacegaits compare PROBLEM.toml [PROBLEM.toml ...]``: the seed's Table II for a problem.

Each cost at k = 0 and with k free; every optimum evaluated on every cost; ratios;
k_opt.  With one file, every case is that file with the cost and the k mode changed; with
several (one robot), each file is the case it states (its cost; k = 0 or k free) as it stands,
and a case no file states is the first file changed.  Writes DIR (default ``results/<model>/``): ``comparison.csv``,
``comparison.md``, ``comparison.png`` and one result directory per case (two figures each;
``--plots all`` for every one).
Exit code 0 when every case succeeded and passed its checks, 1 otherwise.
"""

from __future__ import annotations

import os
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.commands.solve import add_solver_arguments
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.shipped import resolve_problem

COSTS = ("J1", "J2", "J3")
STIFFNESS = ("zero", "free")


def _list(text: str, allowed: tuple[str, ...], option: str) -> tuple[str, ...]:
    items = tuple(s.strip() for s in text.split(",") if s.strip())
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise InputError("command line", option, text, "a comma-separated list of " + ", ".join(allowed))
    return items


def register(subparsers) -> None:
    parser = subparsers.add_parser("compare", help="Table II: each cost at k = 0 and k free",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("problem", metavar="PROBLEM", nargs="+",
                        help="a problem file, or the name of a shipped problem (see spacegaits list); several: "
                             "each is the case it states (its cost, k = 0 or k free)")
    parser.add_argument("--costs", default="J1,J2,J3", help="costs to optimise (default J1,J2,J3)")
    parser.add_argument("--stiffness", default="zero,free", help="stiffness cases (default zero,free)")
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default results/<model>/)")
    add_solver_arguments(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    costs = _list(args.costs, COSTS, "--costs")
    stiffness = _list(args.stiffness, STIFFNESS, "--stiffness")
    problems = [problem_file.load(resolve_problem(arg)) for arg in args.problem]
    base = problems[0]
    if base.model != "biped":  # the quadruped's Table 4: spacegaits table4
        raise InputError(args.problem[0], "model", base.model, "'biped' (compare runs the biped's k = 0 / k free "
                         "table; for the quadruped's Table 4 run spacegaits table4)")
    # imported here: keeps `spacegaits --help` and the other sub-commands from loading the experiments
    from spacegaits_ocp.experiments.compare import case_files, run_comparison
    from spacegaits_ocp.solve import default_progress

    files = case_files(problems) if len(problems) > 1 else {}

    out = Path(args.out) if args.out else Path("results") / base.model
    cases = run_comparison(base, out, costs=costs, stiffness=stiffness, starts=args.starts,
                           workers=args.workers, seed=args.seed, plots=args.plots,
                           progress=default_progress, files=files)
    for c in cases:
        r = c.row
        print(f"{c.cost} k {c.stiffness}: {'ok' if r['success'] else 'FAILED'}; J1 = {r['J1']:.5g}, "
              f"J2 = {r['J2']:.5g}, J3 = {r['J3']:.5g}, k = {r['k']:.1f} N/m")
    print(f"comparison in {out}/comparison.md")
    return 0 if all(c.row["success"] for c in cases) else 1
