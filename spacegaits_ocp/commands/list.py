"""``spacegaits list``: the shipped problem files, with model, cost and stiffness mode."""

from __future__ import annotations

from pathlib import Path

from spacegaits_ocp import problem as problem_file

PROBLEM_DIR = Path("problems")


def register(subparsers) -> None:
    parser = subparsers.add_parser("list", help="list the problem files in problems/")
    parser.add_argument("--dir", default=str(PROBLEM_DIR), help="directory of problem files (default problems/)")
    parser.set_defaults(run=run)


def run(args) -> int:
    files = sorted(Path(args.dir).glob("*.toml"))
    for path in files:
        prob = problem_file.load(path)
        k_mode = prob["design"]["k_mode"]
        print(f"{path!s:42s} model={prob.model:8s} cost={prob.cost}  k={k_mode:5s}  "
              f"{prob['']['description']}")
    if not files:
        print(f"no problem files in {args.dir}/")
    return 0
