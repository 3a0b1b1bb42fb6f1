"""``spacegaits contact``: the falling-mass impact experiment (seed 001 Fig. 9, 11).

Writes into ``--out`` (default ``results/contact/``):

* ``impact.csv``        -- columns ``t`` [s since touchdown], ``depth`` [m],
  ``velocity`` [m/s] (both positive into the ground), ``force`` [N];
* ``contact.json``      -- inputs, ``impact_velocity``, ``exit_velocity``,
  ``restitution``, ``max_depth``, ``final_depth``, ``energy_dissipated``,
  ``contact_work``, checks and ``success``;
* ``force_depth.png``, ``velocity_time.png``.

Exit code 0 when the energy check passes, 1 when it fails (files still
written), 2 for bad options (nothing written).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from spacegaits_ocp.bodies import G_EARTH, get_body
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.contact import LAW_NAMES, Soil, contact_law
from spacegaits_ocp.simulate.impact import SEED_DROP, DropExperiment, simulate_impact

SOURCE = "command line"

#: Column names of ``impact.csv`` (exact).
IMPACT_COLUMNS: tuple[str, ...] = ("t", "depth", "velocity", "force")

#: Relative tolerance of the energy check: |energy lost - contact work| / energy available.
ENERGY_TOLERANCE = 1e-6

#: Field of Soil / DropExperiment -> command-line option, for error messages.
_OPTION = {"K": "--K", "B": "--B", "n": "--n", "lambda_c": "--lambda-c", "lambda_r": "--lambda-r",
           "mass": "--mass", "height": "--height", "gravity": "--gravity"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "contact", help="falling-mass impact experiment on a compliant ground",
        description="Drop a mass on a Kelvin-Voigt, Hunt-Crossley or shape-deformation ground "
                    "(seed Fig. 9, 11) and write impact.csv, contact.json and plots.")
    p.add_argument("--law", choices=LAW_NAMES, default="hunt-crossley",
                   help="contact law (default hunt-crossley)")
    p.add_argument("--K", type=float, default=SEED_DROP.K,
                   help=f"ground stiffness, > 0 [N/m^n] (default {SEED_DROP.K:g})")
    p.add_argument("--B", type=float, default=None,
                   help="ground damping, >= 0 [N s/m^(n+1)] "
                        f"(default {SEED_DROP.damping_per_stiffness:g} * K, the seed's 1.5*0.5*K)")
    p.add_argument("--n", type=float, default=None,
                   help=f"depth exponent, > 0 (default {SEED_DROP.n:g}; not for kelvin-voigt)")
    p.add_argument("--lambda-c", type=float, default=None, dest="lambda_c",
                   help="shape-deformation ratio in compression, > 0 (default 1; shape-deformation only)")
    p.add_argument("--lambda-r", type=float, default=None, dest="lambda_r",
                   help="shape-deformation ratio in restitution, >= lambda-c (default: lambda-c; "
                        "shape-deformation only)")
    p.add_argument("--mass", type=float, default=SEED_DROP.mass,
                   help=f"falling mass, > 0 [kg] (default {SEED_DROP.mass:g})")
    p.add_argument("--height", type=float, default=SEED_DROP.height,
                   help=f"drop height above the ground, >= 0 [m] (default {SEED_DROP.height:g})")
    grav = p.add_mutually_exclusive_group()
    grav.add_argument("--gravity", type=float, default=None,
                      help=f"gravitational acceleration, > 0 [m/s^2] (default {G_EARTH})")
    grav.add_argument("--body", default=None,
                      help="take the gravity of a celestial body (see `spacegaits bodies`)")
    p.add_argument("--no-gravity-in-contact", action="store_true",
                   help="switch gravity off during contact (the analytic check of contact.md)")
    p.add_argument("--clip", action="store_true",
                   help="clip the force to >= 0: contact ends where it reaches 0 "
                        "(default: report pulling force, contact until depth 0)")
    p.add_argument("--out", default="results/contact/",
                   help="output directory (default results/contact/)")
    p.set_defaults(run=run)


def _remap(err: InputError) -> InputError:
    return InputError(SOURCE, _OPTION.get(err.key, err.key), err.value, err.allowed)


def _inputs(args):
    """Validated (soil, experiment, law) from the options; raises InputError."""
    if args.law != "shape-deformation":
        for opt, val in (("--lambda-c", args.lambda_c), ("--lambda-r", args.lambda_r)):
            if val is not None:
                raise InputError(SOURCE, opt, val, "only with --law shape-deformation")
    if args.law == "kelvin-voigt" and args.n is not None:
        raise InputError(SOURCE, "--n", args.n, "only with --law hunt-crossley or shape-deformation "
                                                "(kelvin-voigt is linear)")
    if args.lambda_c is not None and args.lambda_r is not None and not args.lambda_r >= args.lambda_c:
        raise InputError(SOURCE, "--lambda-r", args.lambda_r,
                         f"a ratio >= --lambda-c = {args.lambda_c!r} (seed eq. 17)")
    if not (math.isfinite(args.K) and args.K > 0):
        raise InputError(SOURCE, "--K", args.K, "a stiffness > 0 [N/m^n]")
    if args.body is not None:
        gravity = get_body(args.body, SOURCE, "--body").g
    else:
        gravity = G_EARTH if args.gravity is None else args.gravity
        if not (math.isfinite(gravity) and gravity > 0):
            raise InputError(SOURCE, "--gravity", gravity, "an acceleration > 0 [m/s^2]")
    try:
        soil = Soil(K=args.K,
                    B=SEED_DROP.damping_per_stiffness * args.K if args.B is None else args.B,
                    n=1.0 if args.law == "kelvin-voigt" else (SEED_DROP.n if args.n is None else args.n),
                    lambda_c=1.0 if args.lambda_c is None else args.lambda_c,
                    lambda_r=(1.0 if args.lambda_c is None else args.lambda_c)
                    if args.lambda_r is None else args.lambda_r)
        experiment = DropExperiment(mass=args.mass, height=args.height, gravity=gravity,
                                    gravity_in_contact=not args.no_gravity_in_contact)
    except InputError as err:
        raise _remap(err) from None
    return soil, experiment, contact_law(args.law, clip=args.clip)


def write_impact_csv(result, path: Path) -> None:
    """``impact.csv`` with the columns :data:`IMPACT_COLUMNS`."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(IMPACT_COLUMNS)
        for row in zip(result.t, result.depth, result.velocity, result.force):
            w.writerow([f"{v:.12g}" for v in row])


def run(args) -> int:
    soil, experiment, law = _inputs(args)
    out = Path(args.out)
    try:
        result = simulate_impact(soil, law, experiment)
    except RuntimeError as err:
        out.mkdir(parents=True, exist_ok=True)
        with open(out / "contact.json", "w") as fh:
            json.dump({"law": law.name, "success": False, "status": str(err)}, fh, indent=2)
        print(f"spacegaits contact: {err}")
        return 1

    energy_scale = (0.5 * experiment.mass * result.impact_velocity ** 2
                    + experiment.mass * experiment.contact_gravity * result.max_depth)
    rel_err = result.energy_balance_error / energy_scale
    checks = {"energy_balance": {
        "value": rel_err, "tolerance": ENERGY_TOLERANCE, "passed": bool(rel_err <= ENERGY_TOLERANCE),
        "what": "|energy_dissipated - contact_work| / (m v_in^2 / 2 + m g max_depth)"}}
    success = all(c["passed"] for c in checks.values())

    summary = {
        "law": law.name,
        "inputs": {
            "K": soil.K, "B": soil.B, "n": soil.n if law.name != "kelvin-voigt" else None,
            "lambda_c": soil.lambda_c, "lambda_r": soil.lambda_r,
            "mass": experiment.mass, "height": experiment.height, "gravity": experiment.gravity,
            "body": args.body, "gravity_in_contact": experiment.gravity_in_contact,
            "clip": law.clip,
        },
        **result.summary(),
        "success": success,
        "status": ("contact ended" if result.exited else "the mass settled in the ground "
                   "(no exit within the integrated time)") + ("" if success else "; energy check failed"),
        "checks": checks,
    }
    out.mkdir(parents=True, exist_ok=True)
    write_impact_csv(result, out / "impact.csv")
    with open(out / "contact.json", "w") as fh:
        json.dump(summary, fh, indent=2)
        fh.write("\n")
    from spacegaits_ocp.plots.contact import write_contact_plots  # matplotlib only here

    write_contact_plots(result, out)
    exit_text = (f"exit {result.exit_velocity:.6g} m/s" if result.exited
                 else "the mass settled in the ground")
    print(f"{law.name}: impact {result.impact_velocity:.6g} m/s, "
          f"{exit_text}, restitution {result.restitution:.6g}, "
          f"max depth {1e3 * result.max_depth:.6g} mm, final depth {1e3 * result.final_depth:.6g} mm, "
          f"dissipated {result.energy_dissipated:.6g} J -> {out}")
    return 0 if success else 1
