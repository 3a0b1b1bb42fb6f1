"""``spacegaits simulate RESULT_DIR``: hybrid forward simulation of a solved gait.

Reads ``RESULT_DIR/summary.json``'s ``model``.  Quadruped models: the stored
stride (``solution.json``, via :func:`~spacegaits_ocp.records.quadruped.load_result`)
is re-run with its controller (optimal hip torques as feed-forward, PD leg
positioning in flight, and -- unless ``--open-loop`` -- the seed's per-flight
update of the touchdown angles and stance torques, an LQR on the linearised
apex-to-apex map) on the terrain (default: the optimiser's flat rigid
ground) for ``--strides`` strides or until a fall or a slip
(:mod:`spacegaits_ocp.simulate.quadruped.hybrid`).  ``biped``: the
closed-loop virtual-constraint simulation (:func:`~spacegaits_ocp.simulate.biped_closed_loop.simulate_result_dir`).

Writes into ``--out`` (default ``RESULT_DIR/simulation/``): ``simulation.csv``,
``simulation.json`` (``strides_completed``, ``stopped_because``, ``duty_factor``
per foot pair, ``phase_relationship``, ``gait``, ``return_map_eigenvalues`` as
moduli, the optimiser's values beside them, per-stride drift and energy) and
plots (CoM and pitch, footfall diagram, forces).

Exit code 0 when every requested stride was completed, 1 when the run stopped
early (fall, slip, ...; the files are still written), 2 for bad input.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from spacegaits_ocp.commands.arguments import int_at_least
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.shipped import resolve_terrain

SOURCE = "command line"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate", help="hybrid forward simulation of a solved gait with its controller; stability",
        description=__doc__.splitlines()[0])
    p.add_argument("result_dir", metavar="RESULT_DIR", help="a directory written by spacegaits solve")
    p.add_argument("--strides", type=int_at_least("--strides", 1), default=65,
                   help="strides (steps for the biped) to simulate (default 65, the seed's)")
    p.add_argument("--terrain", metavar="TERRAIN", default=None,
                   help="terrain file (TOML), or the name of a shipped terrain (see spacegaits list --terrains); "
                        "default the optimiser's flat rigid ground")
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (default RESULT_DIR/simulation/)")
    p.add_argument("--no-return-map", action="store_true",
                   help="skip the return-map multipliers (about two dozen one-stride runs)")
    p.add_argument("--open-loop", action="store_true",
                   help="feed-forward torques and flight PD only: no stride feedback (the per-apex update of "
                        "touchdown angles and stance torques)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--pd-frequency", type=float, default=None, metavar="OMEGA",
                   help="natural frequency of the flight-leg PD loop [rad/s] (default 40)")
    p.set_defaults(run=run)


def _summary_model(result_dir: Path) -> str:
    if not result_dir.is_dir():
        raise InputError(SOURCE, "RESULT_DIR", str(result_dir), "an existing result directory (spacegaits solve)")
    file = result_dir / "summary.json"
    if not file.is_file():
        raise InputError(str(result_dir), "summary.json", str(file), "a result directory with summary.json "
                                                                     "(written by spacegaits solve)")
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(str(file), "JSON", str(err), "a summary.json written by spacegaits solve") from None
    model = data.get("model") if isinstance(data, dict) else None
    if not isinstance(model, str):
        raise InputError(str(file), "model", model, "'biped', 'quadruped_sagittal' or 'quadruped_coronal'")
    return model


def _progress(text: str) -> None:
    sys.stderr.write(f"spacegaits simulate: {text}\n")


def run(args) -> int:
    result_dir = Path(args.result_dir)
    model = _summary_model(result_dir)
    out = Path(args.out) if args.out else result_dir / "simulation"
    if model == "biped":
        if args.terrain is not None:
            raise InputError(SOURCE, "--terrain", args.terrain, "only for quadruped results (the biped walks "
                                                                "on its own flat ground)")
        from spacegaits_ocp.simulate.biped_closed_loop import simulate_result_dir

        res = simulate_result_dir(result_dir, args.strides, out, _progress)  # the simulation.json dict
        eig = res.get("poincare_eigenvalues") or []
        print(f"{res['steps_completed']}/{args.strides} steps, stopped: {res['stopped_because']}; "
              f"|Poincare eigenvalues| max {eig[0] if eig else 'none (no periodic orbit found)'} -> {out}")
        return 0 if res["steps_completed"] == args.strides else 1
    if not model.startswith("quadruped"):
        raise InputError(str(result_dir / "summary.json"), "model", model,
                         "'biped', 'quadruped_sagittal' or 'quadruped_coronal'")
    terrain = terrain_file = None
    if args.terrain is not None:
        from spacegaits_ocp.terrain.files import load_terrain

        terrain_file = str(resolve_terrain(args.terrain))  # as given, or the shipped file it names
        terrain = load_terrain(terrain_file)
    if args.pd_frequency is not None and not args.pd_frequency > 0:
        raise InputError(SOURCE, "--pd-frequency", args.pd_frequency, "a frequency > 0 rad/s")
    from spacegaits_ocp.models.quadruped_reference import reference_from_record
    from spacegaits_ocp.records.quadruped import load_result
    from spacegaits_ocp.simulate.quadruped.files import write_simulation
    from spacegaits_ocp.simulate.quadruped.run import simulate_reference
    from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings

    record = load_result(result_dir)
    reference = reference_from_record(record)
    settings = SimulationSettings(strides=args.strides, return_map=not args.no_return_map,
                                  stride_feedback=not args.open_loop)
    if args.pd_frequency is not None:
        settings.pd_frequency = float(args.pd_frequency)
    res = simulate_reference(reference, terrain, settings, progress=_progress)
    if not record.success:
        res.notes.insert(0, "the stored gait is not a successful solve (its summary.json says success: false)")
    summary = write_simulation(res, reference, out, extra={"result_dir": str(result_dir),
                                                           "terrain_file": terrain_file,
                                                           "gait_success": bool(record.success)},
                               plots=not args.no_plots)
    df = summary.get("duty_factor") or {}
    opt = summary["optimal"]["duty_factor"]
    rm = summary.get("return_map_eigenvalues")
    df_text = ", ".join(f"{f} {df.get(f) if df.get(f) is None else round(df[f], 4)} (optimal {opt[f]:.4f})"
                        for f in opt)
    print(f"{res.strides_completed}/{res.strides_requested} strides, stopped: {res.stopped_because}"
          f"{' (' + res.stop_detail + ')' if res.stopped_because != 'completed' else ''}; duty factors {df_text}; "
          f"gait {summary.get('gait')}; |return-map multipliers| max "
          f"{'n/a' if not rm else f'{max(rm):.4g}'} -> {out}")
    return 0 if res.survived else 1
