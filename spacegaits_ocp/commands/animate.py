"""``spacegaits animate RESULT_DIR``: GIFs of a solved gait and of its simulated run.

Writes into ``--out`` (default RESULT_DIR): ``gait.gif``, the optimal stride (the biped's step)
repeated ``--cycles`` times (the biped: twice as many steps, the legs swapping roles), and,
when RESULT_DIR/simulation/ (or ``--simulation DIR``) holds a run of ``spacegaits simulate``,
``simulation.gif``, its first ``--duration`` seconds on the ground it ran on (a terrain's
profile for the quadruped). Body, legs (thick: stance), feet and the ground reaction forces as
arrows; ``--speed`` times real time, 20 frames per second, at most 300 KB each (frames are
thinned, then the resolution lowered, until the file fits).

Exit code 0 when the GIFs are written, 2 for bad input.
"""

from __future__ import annotations

from pathlib import Path

from spacegaits_ocp.commands.arguments import float_above, int_at_least


def register(subparsers) -> None:
    p = subparsers.add_parser("animate", help="GIFs of a solved gait and of its simulated run",
                              description=__doc__.splitlines()[0])
    p.add_argument("result_dir", metavar="RESULT_DIR", help="a directory written by spacegaits solve")
    p.add_argument("--simulation", metavar="DIR", default=None,
                   help="a directory written by spacegaits simulate (default RESULT_DIR/simulation/ if it exists)")
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (default RESULT_DIR)")
    p.add_argument("--cycles", type=int_at_least("--cycles", 1), default=2,
                   help="strides of the optimal gait drawn (default 2; the biped: twice as many steps)")
    p.add_argument("--speed", type=float_above("--speed", 0.0), default=0.25,
                   help="real time per animation time (default 0.25: four times slower)")
    p.add_argument("--duration", type=float_above("--duration", 0.0), default=2.0,
                   help="seconds of the simulated run drawn (default 2)")
    p.set_defaults(run=run)


def run(args) -> int:
    from spacegaits_ocp.records.animation import animate_result

    written = animate_result(Path(args.result_dir), args.out, args.simulation, cycles=args.cycles,
                             speed=args.speed, duration=args.duration)
    for name, path in written.items():
        print(f"{name}: {path} ({path.stat().st_size / 1000:.0f} KB)")
    return 0
