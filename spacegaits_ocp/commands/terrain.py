"""``spacegaits terrain``: make terrain files (seed 001, sections 3.5.2-3.5.3).

Interactive (the seed's ``mainenv.m``): asks on stdin for a celestial body, a
path type and a ground (and the numbers the path type needs), builds the path,
prints it (``--plot PNG`` draws it) and asks whether to save it.  Every answer
can be given as an option instead (``--body``, ``--path-type``, ``--ground``,
``--slope`` ...); with all of them given, or with ``--yes``, nothing is asked.

Batch (``mainenvlight.m``): ``--batch`` with ranges ``--gravity``, ``--slope``
and ``--stiffness`` (``a``, ``a,b,c`` or ``min:max:step``) writes one file per
combination into ``--out-dir``.

Exit code 0 when the file(s) were written, 1 when the user declined to save,
2 for bad input.
"""

from __future__ import annotations

import sys
from pathlib import Path

from spacegaits_ocp.bodies import body_names, get_body
from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.terrain.files import terrain_from_dict, terrain_toml
from spacegaits_ocp.terrain.generate import (
    GROUND_PRESETS,
    PATH_TYPES,
    batch_specs,
    describe,
    parse_range,
    terrain_spec,
)

SOURCE = "command line"


def register(subparsers) -> None:
    p = subparsers.add_parser("terrain", help="make terrain files: interactive choice or batches",
                              description=__doc__.splitlines()[0])
    p.add_argument("--body", default=None, help="celestial body (see `spacegaits bodies`)")
    p.add_argument("--path-type", default=None, choices=list(PATH_TYPES), help="kind of path")
    p.add_argument("--ground", default=None, choices=list(GROUND_PRESETS), help="ground of every segment")
    p.add_argument("--slope", default=None, help="slope [rad] (path types slope, ramp start, undulating mean, "
                                                "rocks); in --batch a range")
    p.add_argument("--slope-end", type=float, default=None, help="ramp: slope at the end of the path [rad]")
    p.add_argument("--amplitude", type=float, default=None, help="undulating: amplitude [rad] (default 0.05)")
    p.add_argument("--wavelength", type=float, default=None, help="undulating: wavelength [m] (default 5)")
    p.add_argument("--rocks", type=int_at_least("--rocks", 0), default=None,
                   help="rocks: number of random rock spikes (default 20)")
    p.add_argument("--seed", type=int_at_least("--seed", 0), default=0, help="seed of the random rocks")
    p.add_argument("--length", type=float, default=30.0, help="path length [m] (default 30)")
    p.add_argument("--segment-length", type=float, default=0.04, help="segment length [m] (default 0.04)")
    p.add_argument("--name", default=None, help="terrain name (default: the file name)")
    p.add_argument("--out", default=None, metavar="FILE", help="terrain file to write (default terrains/<name>.toml)")
    p.add_argument("--plot", default=None, metavar="PNG", help="draw the path into PNG")
    p.add_argument("--yes", action="store_true", help="ask nothing: defaults for what is not given, save")
    p.add_argument("--batch", action="store_true", help="one file per combination of --gravity, --slope, "
                                                        "--stiffness")
    p.add_argument("--gravity", default=None, help="batch: gravity range [m/s^2]")
    p.add_argument("--stiffness", default=None, help="batch: soil stiffness range K [N/m^n]")
    p.add_argument("--out-dir", default="terrains/batch", help="batch: directory (default terrains/batch)")
    p.set_defaults(run=run)


def _ask(prompt: str, choices: list[str] | None = None, default: str | None = None) -> str:
    """One question on stdin; numbered choices accept the number or the name."""
    if choices:
        sys.stdout.write(prompt + "\n" + "".join(f"  {i + 1}. {c}\n" for i, c in enumerate(choices)))
    sys.stdout.write(f"{'choice' if choices else prompt}" + (f" [{default}]" if default is not None else "") + ": ")
    sys.stdout.flush()
    line = sys.stdin.readline()
    if not line:
        raise InputError("stdin", prompt, None, "an answer (stdin ended; give the options instead)")
    answer = line.strip() or (default or "")
    if choices:
        if answer.isdigit() and 1 <= int(answer) <= len(choices):
            return choices[int(answer) - 1]
        low = {c.lower(): c for c in choices}
        if answer.lower() in low:
            return low[answer.lower()]
        raise InputError("stdin", prompt, answer, "a number 1.." + str(len(choices)) + " or one of "
                         + ", ".join(choices))
    return answer


def _number(text, key: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise InputError(SOURCE, key, text, "a number") from None


def _check_lengths(args) -> None:
    if not 0.001 <= args.segment_length <= 10:
        raise InputError(SOURCE, "--segment-length", args.segment_length, "0.001 .. 10 m")
    if not args.length > 2 * args.segment_length:
        raise InputError(SOURCE, "--length", args.length, f"> 2 segments ({2 * args.segment_length:g} m)")


def _plot(terrain, path: str) -> None:
    from spacegaits_ocp.plots.style import new_figure, save_figure

    X, Y = terrain.vertices()
    fig, axes = new_figure(1, 1, width=9.0, height=3.0)
    ax = axes[0, 0]
    ax.plot(X, Y, "k-", lw=1)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title(describe(terrain), fontsize=8)
    save_figure(fig, path)


def run(args) -> int:
    _check_lengths(args)
    if args.batch:
        return _run_batch(args)
    interactive = not args.yes
    body = args.body
    if body is None and interactive:
        body = _ask("celestial body", body_names(), "Earth")
    body = get_body(body or "Earth", SOURCE, "--body").name
    path_type = args.path_type or (_ask("path type", list(PATH_TYPES), "flat") if interactive else "flat")
    ground = args.ground or (_ask("ground", list(GROUND_PRESETS), "rigid") if interactive else "rigid")
    slope = 0.0
    if path_type != "flat":
        text = args.slope if args.slope is not None else (_ask("slope [rad]", None, "0.1") if interactive
                                                          else "0.0")
        slope = _number(text, "--slope")
    kw = {}
    if path_type == "ramp":
        end = args.slope_end
        if end is None:
            end = _number(_ask("slope at the end [rad]", None, str(slope)) if interactive else slope, "--slope-end")
        kw["slope_end"] = end
    if path_type == "undulating":
        kw["amplitude"] = args.amplitude if args.amplitude is not None else (
            _number(_ask("amplitude [rad]", None, "0.05"), "--amplitude") if interactive else 0.05)
        kw["wavelength"] = args.wavelength if args.wavelength is not None else (
            _number(_ask("wavelength [m]", None, "5"), "--wavelength") if interactive else 5.0)
    if path_type == "rocks":
        kw["rocks"] = args.rocks if args.rocks is not None else (
            int(_number(_ask("number of rocks", None, "20"), "--rocks")) if interactive else 20)
        kw["seed"] = args.seed
    name = args.name or (Path(args.out).stem if args.out else f"{body.lower()}_{path_type}_{ground}")
    spec = terrain_spec(body, path_type, ground, slope=slope, length=args.length,
                        segment_length=args.segment_length, name=name, **kw)
    terrain = terrain_from_dict(spec, source=SOURCE, default_name=name)
    print(describe(terrain))
    if args.plot:
        _plot(terrain, args.plot)
        print(f"plot: {args.plot}")
    out = Path(args.out) if args.out else Path("terrains") / f"{name}.toml"
    all_given = all(v is not None for v in (args.body, args.path_type, args.ground))
    if interactive and not all_given:
        answer = _ask(f"save to {out}? (y/n)", None, "y").lower()
        if answer not in ("y", "yes"):
            print("not saved")
            return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# spacegaits terrain file, written by spacegaits terrain\n{terrain_toml(spec)}", encoding="utf-8")
    print(f"written {out}")
    return 0


def _run_batch(args) -> int:
    if args.gravity is None and args.body is None:
        raise InputError(SOURCE, "--gravity", None, "a range of gravities (or --body) with --batch")
    gravities = parse_range(args.gravity, "--gravity", " [m/s^2]") if args.gravity is not None \
        else [get_body(args.body, SOURCE, "--body").g]
    slopes = parse_range(args.slope, "--slope", " [rad]") if args.slope is not None else [0.0]
    ground = args.ground or "regolith"
    stiff = parse_range(args.stiffness, "--stiffness", " [N/m^n]") if args.stiffness is not None else [None]
    specs = batch_specs(gravities, slopes, stiff, ground=ground, length=args.length,
                        segment_length=args.segment_length)
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for stem, spec in specs:
        terrain_from_dict(spec, source=f"batch {stem}", default_name=stem)
        (out_dir / f"{stem}.toml").write_text(
            f"# spacegaits terrain file, written by spacegaits terrain --batch\n{terrain_toml(spec)}",
            encoding="utf-8")
    print(f"written {len(specs)} terrain files into {out_dir}")
    return 0
