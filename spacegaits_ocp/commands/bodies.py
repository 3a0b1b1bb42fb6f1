"""``spacegaits bodies``: print the celestial bodies and their gravity (seed Table 2)."""

from __future__ import annotations

import json
from dataclasses import asdict

from spacegaits_ocp.bodies import BODIES, G_EARTH, format_table


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "bodies", help="celestial bodies: gravity and escape velocity",
        description="Print the celestial bodies of the seed's Table 2 "
                    f"(g_Earth = {G_EARTH} m/s^2, escape velocity in m/s).")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.set_defaults(run=run)


def run(args) -> int:
    if args.json:
        data = [dict(asdict(b), g=b.g) for b in BODIES]
        print(json.dumps({"g_earth": G_EARTH, "bodies": data}, indent=2))
    else:
        print(format_table())
    return 0
