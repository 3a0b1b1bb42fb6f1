"""``spacegaits classify MOTION.csv``: Hildebrand duty factors, phase relationship, gait class.

Prints the JSON of :meth:`HildebrandResult.to_dict` to stdout (fractions of a stride in
``[0, 1)``, times in s).  With ``--plots DIR`` also writes ``DIR/footfall.png`` and
``DIR/hildebrand.png``.  Exit code 0 when a steady state was found and the gait classified,
1 when not (the JSON is still printed, see its ``notes``), 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from spacegaits_ocp.analysis.hildebrand import (
    DEFAULT_TOLERANCE,
    UNDETERMINED,
    classify,
    read_motion_csv,
    tile_periodic,
)
from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.errors import InputError


def _tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(
            f"--tolerance = {text!r} is not allowed: a positive number of metres"
        )
    return value


#: Periods a result directory's stride is repeated for the classification.
RESULT_PERIODS = 4


def format_json(obj: dict) -> str:
    """One top-level key per line, each value compact (long per-stride lists stay readable)."""
    lines = [f"  {json.dumps(k)}: {json.dumps(v, separators=(', ', ': '))}" for k, v in obj.items()]
    return "{\n" + ",\n".join(lines) + "\n}"


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "classify",
        help="Hildebrand duty factors, phase relationship and gait class of a motion CSV",
        description=(
            "Hildebrand gait analysis of MOTION.csv (columns t, optional y = CoM height in m, "
            "and contact_<foot> 0/1 columns for hind,fore | left,right | LH,LF,RH,RF, or a "
            "phase column 1-4; other columns are ignored). Prints JSON: duty_factor per foot, "
            "phase_relationship (fraction of a stride), gait, steady_from (s); for four feet "
            "also lead_hind, lead_fore, pair_lags and fore_hind_lag (asymmetrical gaits), ..."
        ),
    )
    parser.add_argument("motion", metavar="MOTION.csv", help="the motion to classify, or a quadruped result "
                        "directory of spacegaits solve (its trajectory.csv holds one period: classified repeated "
                        f"--periodic N times, default {RESULT_PERIODS}, the whole record steady)")
    parser.add_argument(
        "--tolerance", type=_tolerance, default=DEFAULT_TOLERANCE, metavar="TOL",
        help=f"steady-state tolerance on the CoM height extrema, m (default {DEFAULT_TOLERANCE})",
    )
    parser.add_argument(
        "--plots", metavar="DIR", default=None,
        help="write footfall.png and hildebrand.png into DIR",
    )
    parser.add_argument(
        "--periodic", type=int_at_least("--periodic", 2, "an integer number of periods"), default=None, metavar="N",
        help="the file holds one period of a periodic gait (last row = copy of the first): "
        "classify it repeated N times",
    )
    parser.set_defaults(run=run)


def run(args) -> int:
    stride = Path(args.motion).is_dir()
    record = read_motion_csv(Path(args.motion) / "trajectory.csv" if stride else args.motion)
    t, contacts, y = record
    if stride:  # one period of a solved stride: steady by construction (in 3D, y is not the height)
        t, contacts, y = tile_periodic(t, contacts, None, args.periodic or RESULT_PERIODS)
    elif args.periodic:
        t, contacts, y = tile_periodic(t, contacts, y, args.periodic)
    result = classify(t, contacts, y, tolerance=args.tolerance, source=record.source)
    out = result.to_dict()
    out["motion"] = str(args.motion)

    if args.plots is not None:
        plot_dir = Path(args.plots)
        try:
            plot_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise InputError("command line", "--plots", args.plots,
                             f"a directory that can be created ({err.strerror})") from None
        from spacegaits_ocp.plots.hildebrand import plot_footfall, plot_hildebrand_graph

        name = Path(args.motion).stem
        files = {"footfall": str(plot_dir / "footfall.png")}
        plot_footfall(result, files["footfall"], title=f"{name}: {result.label}")
        point = result.point(label=name)
        files["hildebrand"] = str(plot_dir / "hildebrand.png")
        plot_hildebrand_graph([point] if point else [], files["hildebrand"],
                              title=f"Hildebrand graph: {name}",
                              show_symmetrical=result.foot_set == "quadruped")
        out["plots"] = files

    sys.stdout.write(format_json(out) + "\n")
    return 0 if (result.steady_state_found and result.gait != UNDETERMINED) else 1
