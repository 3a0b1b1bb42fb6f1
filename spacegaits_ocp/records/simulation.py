"""A solved gait's result directory in its forward simulation: what ``spacegaits simulate`` runs.

:func:`simulate_result` reads ``RESULT_DIR/summary.json``'s ``model`` and runs the biped's
closed-loop virtual-constraint simulation
(:func:`~spacegaits_ocp.simulate.biped_closed_loop.simulate_result_dir`) or the quadruped's
hybrid simulation (:func:`~spacegaits_ocp.simulate.quadruped.run.simulate_reference`) on a terrain
file (a shipped name or a path; optionally its random rocks redrawn with another seed and on
another celestial body, :func:`~spacegaits_ocp.terrain.files.terrain_variant`), writes
``simulation.json`` (and ``simulation.csv``, plots) into ``out`` and returns the
``simulation.json`` content.  The command line (:mod:`spacegaits_ocp.commands.simulate`) and
the studies (:mod:`spacegaits_ocp.experiments.studies.robustness`) share it.
"""

from __future__ import annotations

import json
from pathlib import Path

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.problem import MODELS
from spacegaits_ocp.shipped import resolve_terrain

SOURCE = "command line"


#: Models of problem files whose results have no simulator yet.
NOT_SIMULATED = ("quadruped_3d",)


def result_model(result_dir: Path) -> str:
    """``summary.json``'s ``model`` of a result directory (InputError when it is not one)."""
    result_dir = Path(result_dir)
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
    if model not in MODELS or model in NOT_SIMULATED:
        raise InputError(str(file), "model", model, "'biped', 'quadruped_sagittal' or 'quadruped_coronal' (the 3D "
                         "quadruped is not simulated yet)")
    return model


def simulate_result(result_dir, out=None, strides: int = 65, terrain: str | None = None,
                    terrain_seed: int | None = None, terrain_body: str | None = None, return_map: bool = True,
                    open_loop: bool = False, plots: bool = True, pd_frequency: float | None = None,
                    progress=None) -> dict:
    """Simulate a solved gait (``spacegaits simulate RESULT_DIR``); returns simulation.json's dict.

    Parameters
    ----------
    result_dir : path
        A directory written by ``spacegaits solve``.
    out : path, optional
        Output directory (default ``RESULT_DIR/simulation/``).
    strides : int
        Strides (the biped: steps) to simulate.
    terrain : str, optional
        A terrain file or a shipped terrain's name (quadruped only); default the optimiser's flat
        rigid ground.
    terrain_seed, terrain_body : optional
        Redraw the terrain's random rocks with this seed; put the terrain on this body (its
        gravity replaces the file's).  Both need ``terrain``.
    return_map, open_loop, plots, pd_frequency :
        As the options ``--no-return-map``, ``--open-loop``, ``--no-plots``, ``--pd-frequency``
        (quadruped; the biped's simulation always computes its Poincare map and plots).
    progress : callable, optional
        Receives one line per stage.
    """
    result_dir = Path(result_dir)
    model = result_model(result_dir)
    out = Path(out) if out is not None else result_dir / "simulation"
    for value, option in ((terrain_seed, "--terrain-seed"), (terrain_body, "--terrain-body")):
        if value is not None and terrain is None:
            raise InputError(SOURCE, option, value, "only with --terrain (it changes the terrain file)")
    if model == "biped":
        if terrain is not None:
            raise InputError(SOURCE, "--terrain", terrain, "only for quadruped results (the biped walks "
                                                           "on its own flat ground)")
        from spacegaits_ocp.simulate.biped_closed_loop import simulate_result_dir

        return simulate_result_dir(result_dir, strides, out, progress)
    terrain_obj = terrain_file = None
    if terrain is not None:
        from spacegaits_ocp.terrain.files import load_terrain

        terrain_file = str(resolve_terrain(terrain))  # as given, or the shipped file it names
        terrain_obj = load_terrain(terrain_file, seed=terrain_seed, body=terrain_body)
    if pd_frequency is not None and not pd_frequency > 0:
        raise InputError(SOURCE, "--pd-frequency", pd_frequency, "a frequency > 0 rad/s")
    from spacegaits_ocp.models.quadruped_reference import reference_from_record
    from spacegaits_ocp.records.quadruped import load_result
    from spacegaits_ocp.simulate.quadruped.files import write_simulation
    from spacegaits_ocp.simulate.quadruped.run import simulate_reference
    from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings

    record = load_result(result_dir)
    reference = reference_from_record(record)
    settings = SimulationSettings(strides=strides, return_map=return_map, stride_feedback=not open_loop)
    if pd_frequency is not None:
        settings.pd_frequency = float(pd_frequency)
    res = simulate_reference(reference, terrain_obj, settings, progress=progress)
    if not record.success:
        res.notes.insert(0, "the stored gait is not a successful solve (its summary.json says success: false)")
    return write_simulation(res, reference, out, extra={"result_dir": str(result_dir), "terrain_file": terrain_file,
                                                        "terrain_seed": terrain_seed,
                                                        "terrain_body": terrain_body,
                                                        "gait_success": bool(record.success)},
                            plots=plots)


__all__ = ["result_model", "simulate_result"]
