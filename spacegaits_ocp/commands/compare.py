"""``spacegaits compare PROBLEM.toml``: the seed's Table II for a problem.

Each cost at k = 0 and with k free; every optimum evaluated on every cost; ratios;
k_opt.  Writes DIR (default ``results/<model>/``): ``comparison.csv``,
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
    parser.add_argument("problem", metavar="PROBLEM",
                        help="a problem file, or the name of a shipped problem (see spacegaits list)")
    parser.add_argument("--costs", default="J1,J2,J3", help="costs to optimise (default J1,J2,J3)")
    parser.add_argument("--stiffness", default="zero,free", help="stiffness cases (default zero,free)")
    parser.add_argument("--out", metavar="DIR", default=None, help="output directory (default results/<model>/)")
    add_solver_arguments(parser)
    parser.set_defaults(run=run)


def run(args) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    costs = _list(args.costs, COSTS, "--costs")
    stiffness = _list(args.stiffness, STIFFNESS, "--stiffness")
    base = problem_file.load(resolve_problem(args.problem))
    if base.model != "biped":  # the quadruped's Table 4: spacegaits table4
        raise InputError(args.problem, "model", base.model, "'biped' (compare runs the biped's k = 0 / k free "
                         "table; for the quadruped's Table 4 run spacegaits table4)")
    # imported here: keeps `spacegaits --help` and the other sub-commands from loading the experiments
    from spacegaits_ocp.experiments.compare import run_comparison
    from spacegaits_ocp.solve import default_progress

    out = Path(args.out) if args.out else Path("results") / base.model
    cases = run_comparison(base, out, costs=costs, stiffness=stiffness, starts=args.starts,
                           workers=args.workers, seed=args.seed, plots=args.plots,
                           progress=default_progress)
    for c in cases:
        r = c.row
        print(f"{c.cost} k {c.stiffness}: {'ok' if r['success'] else 'FAILED'}; J1 = {r['J1']:.5g}, "
              f"J2 = {r['J2']:.5g}, J3 = {r['J3']:.5g}, k = {r['k']:.1f} N/m")
    print(f"comparison in {out}/comparison.md")
    return 0 if all(c.row["success"] for c in cases) else 1
