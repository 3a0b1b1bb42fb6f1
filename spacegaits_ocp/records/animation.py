"""The GIFs of a result directory: the optimal gait and a simulated run (``spacegaits animate``).

:func:`animate_result` reads ``RESULT_DIR/summary.json`` (the model), ``trajectory.csv`` (the
optimal stride or step) and, when there is one, a simulation directory of ``spacegaits
simulate`` (``simulation.csv`` and ``simulation.json``: for the quadruped the terrain it ran
on, whose profile is drawn), and writes ``gait.gif`` and ``simulation.gif`` with
:func:`~spacegaits_ocp.plots.animation.write_gif`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.biped import BipedParameters, build_biped
from spacegaits_ocp.models.quadruped_reference import reference_from_record
from spacegaits_ocp.plots.animation import (
    biped_run_scene,
    biped_scene,
    quadruped_run_scene,
    quadruped_scene,
    write_gif,
)
from spacegaits_ocp.plots.biped import read_trajectory_csv
from spacegaits_ocp.problem import MODELS
from spacegaits_ocp.records.quadruped import load_result
from spacegaits_ocp.records.simulation import NOT_SIMULATED
from spacegaits_ocp.simulate.quadruped.run import terrain_profile
from spacegaits_ocp.terrain.files import load_terrain


def _json(path: Path) -> dict:
    if not path.is_file():
        raise InputError(str(path.parent), path.name, str(path), f"a directory holding {path.name}")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(str(path), "JSON", str(err), f"a {path.name} written by spacegaits") from None


def _table(path: Path) -> dict:
    if not path.is_file():
        raise InputError(str(path.parent), path.name, str(path), f"a directory holding {path.name}")
    return read_trajectory_csv(path, required=("t",))


def _ground(result_dir: Path, sim: dict):
    """The terrain profile (xs, ys) a quadruped run used, or None (flat rigid ground)."""
    terrain_file = sim.get("terrain_file")
    if not terrain_file:
        return None
    profile = terrain_profile(reference_from_record(load_result(result_dir)), load_terrain(terrain_file))
    return (profile.xs, profile.ys) if profile.bounded else None


def _biped_kinematics(summary: dict):
    """x (10,) -> the points of the step frame [m], with the result's parameters and k."""
    model = build_biped()
    p = BipedParameters.from_dict(summary["model_parameters"]).vector(float(summary["design"]["k"]))

    def kin(x):
        out = model.kinematics(x=x, p=p)
        return {n: np.array(out[n]).ravel() for n in ("stance_foot", "hip", "swing_foot", "torso")}

    return kin


def animate_result(result_dir, out_dir=None, simulation_dir=None, cycles: int = 2, speed: float = 0.25,
                   duration: float = 2.0) -> dict:
    """Write ``gait.gif`` (the optimal stride ``cycles`` times, ``speed`` x real time) and, when
    ``simulation_dir`` (default ``RESULT_DIR/simulation`` if it exists) holds a run,
    ``simulation.gif`` (its first ``duration`` seconds) into ``out_dir`` (default
    ``result_dir``); returns {name: path}."""
    result_dir = Path(result_dir)
    out = Path(out_dir) if out_dir is not None else result_dir
    summary = _json(result_dir / "summary.json")
    model = summary.get("model")
    if model not in MODELS or model in NOT_SIMULATED:
        raise InputError(str(result_dir / "summary.json"), "model", model,
                         ", ".join(repr(m) for m in MODELS if m not in NOT_SIMULATED) + " (the 3D quadruped is "
                         "not animated yet)")
    traj = _table(result_dir / "trajectory.csv")
    title = f"{summary.get('problem', result_dir.name)}"
    written = {}
    if model == "biped":
        l0 = float(summary["model_parameters"]["leg_length"])
        scene = biped_scene(traj, title + " (optimal)", l0, steps=2 * cycles, speed=speed)
    else:
        l0 = float(summary["design"]["l0"])
        scene = quadruped_scene(traj, title + " (optimal)", l0, strides=cycles, speed=speed)
    written["gait.gif"] = write_gif(scene, out / "gait.gif")
    sim_dir = Path(simulation_dir) if simulation_dir is not None else result_dir / "simulation"
    if simulation_dir is None and not (sim_dir / "simulation.csv").is_file():
        return written
    sim = _json(sim_dir / "simulation.json")
    rows = _table(sim_dir / "simulation.csv")
    if model == "biped":
        scene = biped_run_scene(rows, _biped_kinematics(summary), title + " (closed loop)", l0, speed=speed,
                                duration=duration)
    else:
        where = sim.get("terrain") or "flat rigid ground"
        scene = quadruped_run_scene(rows, traj, f"{title} on {where}", l0, ground=_ground(result_dir, sim),
                                    speed=speed, duration=duration)
    written["simulation.gif"] = write_gif(scene, out / "simulation.gif")
    return written


__all__ = ["animate_result"]
