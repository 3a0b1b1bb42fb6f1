"""``spacegaits animate``: GIFs of a solved gait and of a simulated run, at most 300 KB, drawn from
the same geometry as the solver's tables."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from spacegaits_ocp import cli
from spacegaits_ocp.plots.animation import MAX_BYTES, biped_run_scene, quadruped_run_scene, write_gif
from spacegaits_ocp.plots.biped import read_trajectory_csv
from spacegaits_ocp.problem import load
from spacegaits_ocp.records import solve_and_write
from spacegaits_ocp.records.animation import _biped_kinematics, _json
from spacegaits_ocp.shipped import problem_path


@pytest.fixture(scope="module")
def bound(tmp_path_factory):
    """The Earth bound (fixed design), solved, and a 2-stride rigid-ground simulation of it."""
    out = tmp_path_factory.mktemp("bound")
    result, _ = solve_and_write(load(problem_path("quadruped_earth_bound_fixed")), out, plots=False, progress=None)
    assert result.success
    assert cli.main(["simulate", str(out), "--strides", "2", "--no-return-map", "--no-plots", "--open-loop"]) == 0
    return out


@pytest.fixture(scope="module")
def step(tmp_path_factory):
    """A coarse biped J1 step at k = 0."""
    out = tmp_path_factory.mktemp("step")
    prob = load(problem_path("biped_J1_k0")).with_changes(
        {"transcription.intervals": 12, "transcription.presolve": 0, "transcription.degree": 3, "solver.starts": 1})
    solve_and_write(prob, out, plots=False, progress=None)
    return out


def _frames(path) -> list[np.ndarray]:
    im = Image.open(path)
    out = []
    for i in range(im.n_frames):
        im.seek(i)
        out.append(np.asarray(im.convert("L"), dtype=float))
    return out


def test_the_bound_and_its_run_are_animated_within_the_size_limit(bound, tmp_path, capsys):
    assert cli.main(["animate", str(bound), "--out", str(tmp_path)]) == 0
    for name in ("gait.gif", "simulation.gif"):
        path = tmp_path / name
        assert 0 < path.stat().st_size <= MAX_BYTES, name
        frames = _frames(path)
        assert len(frames) >= 20, name
        # the robot moves: frames a quarter of the way apart differ (half-way, the second stride
        # starts: the camera follows the body, so that frame can equal the first)
        assert np.mean(np.abs(frames[0] - frames[len(frames) // 4])) > 0.1, name
    assert "simulation.gif" in capsys.readouterr().out


def test_the_run_scene_places_the_hips_as_the_solver_does(bound):
    """The solver's own table played as a 'run': the hips placed from the body pose and the
    stride's offsets are the solver's hip columns, and the feet are its feet."""
    traj = read_trajectory_csv(bound / "trajectory.csv", required=("t",))
    summary = _json(bound / "summary.json")
    scene = quadruped_run_scene(traj, traj, "check", summary["design"]["l0"], speed=1.0)
    t = np.asarray(traj["t"])
    for fr in scene.frames:
        k = int(np.argmin(np.abs(t - fr.t)))
        (hx, hy) = fr.segments[0][:2]
        assert hx == pytest.approx([traj["hip_rear_x"][k], traj["hip_front_x"][k]], abs=1e-9)
        assert hy == pytest.approx([traj["hip_rear_y"][k], traj["hip_front_y"][k]], abs=1e-9)
        assert fr.segments[1][0][1] == pytest.approx(traj["foot_rear_x"][k], abs=1e-12)


def test_the_biped_run_scene_is_the_model_kinematics_of_the_step(step):
    """The step's joint angles through the model's kinematics give the solver's hip, torso and
    swing-foot columns (one step, stance foot at the origin)."""
    traj = read_trajectory_csv(step / "trajectory.csv", required=("t",))
    summary = _json(step / "summary.json")
    rows = {"step": np.zeros(len(traj["t"]), int), "t": traj["t"],
            **{f"q{i}": traj[f"q{i}"] for i in range(1, 6)}, **{f"dq{i}": traj[f"dq{i}"] for i in range(1, 6)}}
    scene = biped_run_scene(rows, _biped_kinematics(summary), "check", 1.0, speed=1.0)
    t = np.asarray(traj["t"])
    for fr in scene.frames:
        k = int(np.argmin(np.abs(t - fr.t)))
        stance, swing, torso = fr.segments
        assert stance[0][1] == pytest.approx(traj["hip_x"][k], abs=1e-9)
        assert stance[1][1] == pytest.approx(traj["hip_y"][k], abs=1e-9)
        assert swing[0][1] == pytest.approx(traj["swing_foot_x"][k], abs=1e-9)
        assert torso[1][1] == pytest.approx(traj["torso_y"][k], abs=1e-9)


def test_the_biped_gait_gif_and_a_smaller_limit(step, tmp_path):
    assert cli.main(["animate", str(step), "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "simulation.gif").exists()  # no simulation directory
    assert (tmp_path / "gait.gif").stat().st_size <= MAX_BYTES
    # a tighter limit thins the frames and lowers the resolution until it fits
    traj = read_trajectory_csv(step / "trajectory.csv", required=("t",))
    rows = {"step": np.zeros(len(traj["t"]), int), "t": traj["t"],
            **{f"q{i}": traj[f"q{i}"] for i in range(1, 6)}, **{f"dq{i}": traj[f"dq{i}"] for i in range(1, 6)}}
    scene = biped_run_scene(rows, _biped_kinematics(_json(step / "summary.json")), "small", 1.0, speed=0.5)
    path = write_gif(scene, tmp_path / "small.gif", max_bytes=25_000)
    assert path.stat().st_size <= 25_000


def test_a_missing_result_directory_is_an_input_error(tmp_path, capsys):
    assert cli.main(["animate", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert "summary.json" in err and "Traceback" not in err
