"""``spacegaits list``: the shipped problem files (or terrain files), from any directory.

Each row gives the name to pass to ``spacegaits solve`` (or ``simulate --terrain``) and what
the file holds: model, cost and stiffness mode (terrains: kind and body) and its description.
``--dir DIR`` lists a directory of one's own files instead, by path.
"""

from __future__ import annotations

from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp import shipped
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.terrain.files import load_terrain
from spacegaits_ocp.terrain.path import TerrainArea


def register(subparsers) -> None:
    parser = subparsers.add_parser("list", help="list the shipped problem files (or terrain files, or a directory's)",
                                   description=__doc__.splitlines()[0])
    parser.add_argument("--dir", default=None,
                        help="directory of one's own files (default: the shipped ones, named as solve takes them)")
    parser.add_argument("--terrains", action="store_true", help="list terrain files instead of problem files")
    parser.set_defaults(run=run)


def _problem_row(path: Path) -> str:
    prob = problem_file.load(path)
    k_mode = prob["design"]["k_mode"]
    return f"model={prob.model:8s} cost={prob.cost}  k={k_mode:5s}  {prob['']['description']}"


def _terrain_row(path: Path) -> str:
    terrain = load_terrain(path)
    kind = "area" if isinstance(terrain, TerrainArea) else "path"
    ground = terrain.body if terrain.body is not None else f"g={terrain.gravity:g}"
    return f"kind={kind:4s}  body={ground:8s}  {terrain.description}"


def run(args) -> int:
    kind = shipped.TERRAINS if args.terrains else shipped.PROBLEMS
    row = _terrain_row if args.terrains else _problem_row
    if args.dir is None:
        files, where = kind.files(), f"the package ({kind.directory})"
        labels = [p.stem for p in files]
    else:
        if not Path(args.dir).is_dir():
            raise InputError("command line", "--dir", args.dir, f"an existing directory of {kind.label} files")
        files, where = sorted(Path(args.dir).glob("*.toml")), f"{args.dir}/"
        labels = [str(p) for p in files]
    width = max((len(label) for label in labels), default=0)
    for path, label in zip(files, labels, strict=True):
        print(f"{label:{width}s}  {row(path)}")
    if not files:
        print(f"no {kind.label} files in {where}")
    return 0
