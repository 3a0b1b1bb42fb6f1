"""Tests of the biped PNG plots (spacegaits_ocp/plots/biped.py).

The trajectory is synthetic but kinematically consistent: positions are
computed from q with the spec's geometry (l0 = 1 m, L_T = 0.5 m, the six point
masses of Table I), the CoM from the masses, and the GRF as M (com_dd + g e_y).
"""

from __future__ import annotations

import csv
import json

import matplotlib.image as mpimg
import numpy as np
import pytest

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.plots import biped
from spacegaits_ocp.records import biped as records_biped

L0 = 1.0          # rest leg length [m]
LT = 0.5          # hip -> torso mass distance [m]
G = 9.81          # gravity [m/s^2]
K = 4500.0        # leg stiffness [N/m]
MASSES = {"m1": 1.0, "m2": 4.0, "m3": 15.0, "m4": 4.0, "m5": 1.0, "m6": 10.0}  # [kg]
M_TOTAL = sum(MASSES.values())
STEP_TIME = 0.7   # [s]


def _summary() -> dict:
    return {
        "problem": "synthetic_biped",
        "cost": "J1",
        "design": {"k": K},
        "gait": {"step_length": 0.58, "step_time": STEP_TIME, "speed": 0.58 / STEP_TIME},
        "costs": {"J1": 0.35, "J2": 0.06, "J3": 0.061},
        "model_parameters": {"total_mass": M_TOTAL, "gravity": G, "leg_length": L0,
                             "torso_length": LT, **MASSES},
    }


def _trajectory(n: int = 81) -> dict[str, np.ndarray]:
    """One synthetic step; every column of biped.TRAJECTORY_COLUMNS."""
    t = np.linspace(0.0, STEP_TIME, n)
    s = t / STEP_TIME
    w = np.pi / STEP_TIME
    theta, dtheta = -0.29 + 0.58 * s, np.full(n, 0.58 / STEP_TIME)        # q5, stance leg abs.
    phi, dphi = 0.05 * np.sin(2 * w * t), 0.1 * w * np.cos(2 * w * t)     # torso abs. angle
    thw, dthw = 0.29 - 0.58 * s, np.full(n, -0.58 / STEP_TIME)            # swing leg abs.
    q3, dq3 = -0.06 * np.sin(w * t), -0.06 * w * np.cos(w * t)            # stance deflection
    q4, dq4 = 0.02 * np.sin(2 * w * t), 0.04 * w * np.cos(2 * w * t)      # swing deflection
    q = {"q1": theta - phi, "q2": thw - phi, "q3": q3, "q4": q4, "q5": theta}
    dq = {"dq1": dtheta - dphi, "dq2": dthw - dphi, "dq3": dq3, "dq4": dq4, "dq5": dtheta}

    def vec(angle):
        return np.stack([np.sin(angle), np.cos(angle)], axis=1)

    hip = (L0 + q3)[:, None] * vec(theta)
    torso = hip + LT * vec(phi)
    foot = hip - (L0 + q4)[:, None] * vec(thw)
    points = [np.zeros_like(hip), hip / 2, hip, (hip + foot) / 2, foot, torso]
    com = sum(m * p for m, p in zip(MASSES.values(), points)) / M_TOTAL
    com_dd = np.gradient(np.gradient(com, t, axis=0), t, axis=0)
    grf = M_TOTAL * (com_dd + np.array([0.0, G]))

    u = {"u1": 5.0 * np.sin(w * t), "u2": -3.0 * np.cos(w * t),
         "u3": 40.0 * np.sin(2 * w * t), "u4": 10.0 * np.cos(w * t)}
    traj = {"t": t, "phase": np.array(["single_support"] * n), **q, **dq, **u,
            "spring_stance": -K * q3, "spring_swing": -K * q4,
            "leg_force_stance": u["u3"] - K * q3, "leg_force_swing": u["u4"] - K * q4,
            "grf_x": grf[:, 0], "grf_y": grf[:, 1],
            "swing_foot_x": foot[:, 0], "swing_foot_y": foot[:, 1],
            "hip_x": hip[:, 0], "hip_y": hip[:, 1], "torso_x": torso[:, 0],
            "torso_y": torso[:, 1], "com_x": com[:, 0], "com_y": com[:, 1]}
    for i, qd in zip(range(1, 5), ("dq1", "dq2", "dq3", "dq4")):
        traj[f"power{i}"] = u[f"u{i}"] * dq[qd]
    return traj


def _write_csv(traj: dict[str, np.ndarray], path, columns=None) -> None:
    columns = list(biped.TRAJECTORY_COLUMNS) if columns is None else columns
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for i in range(len(traj["t"])):
            writer.writerow([traj[c][i] if c == "phase" else repr(float(traj[c][i]))
                             for c in columns])


def _assert_png(path, min_bytes: int = 6_000) -> None:
    """A PNG with content: larger than two empty panels (about 4.7 kB with the 256-colour palette
    of save_figure), more than 200 x 200 pixels, a fair number of them dark."""
    assert path.is_file()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > min_bytes
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    # not a blank canvas: a fair number of non-white pixels
    dark = np.mean(img[..., :3], axis=2) < 0.9
    assert dark.mean() > 0.005


def test_synthetic_trajectory_is_consistent():
    traj = _trajectory()
    res = biped.kinematic_residual(traj, _summary())
    assert res.max < 1e-12
    # vertical GRF averages the weight over a step whose CoM returns near its start height
    assert abs(np.mean(traj["grf_y"]) / (M_TOTAL * G) - 1.0) < 0.05


def test_kinematic_residual_flags_mislabelled_columns():
    traj = _trajectory()
    swapped = dict(traj, swing_foot_x=traj["hip_x"], swing_foot_y=traj["hip_y"])
    res = biped.kinematic_residual(swapped, _summary())
    assert res.swing_foot > 0.9          # a leg length away
    assert res.hip < 1e-12 and res.torso < 1e-12


def test_csv_round_trip(tmp_path):
    traj = _trajectory()
    path = tmp_path / "trajectory.csv"
    _write_csv(traj, path)
    back = biped.read_trajectory_csv(path)
    assert list(back) == list(biped.TRAJECTORY_COLUMNS)
    assert back["phase"].dtype.kind == "U"
    assert set(back["phase"]) == {"single_support"}
    for c in biped.TRAJECTORY_COLUMNS:
        if c != "phase":
            assert back[c].dtype == float
            np.testing.assert_array_equal(back[c], traj[c])


def test_result_directories_keep_two_figures_by_default():
    """records' figure names are the plot modules' (biped and quadruped); ``plots`` selects them."""
    from spacegaits_ocp.plots.quadruped import QUADRUPED_PLOT_FILES
    from spacegaits_ocp.records import quadruped as records_quadruped
    from spacegaits_ocp.records.common import plot_names

    for rec, every in ((records_biped, biped.BIPED_PLOT_FILES), (records_quadruped, QUADRUPED_PLOT_FILES)):
        assert rec.ALL_PLOTS == every and len(rec.DEFAULT_PLOTS) == 2 and set(rec.DEFAULT_PLOTS) <= set(every)
    assert records_biped.DEFAULT_PLOTS == ("stick_figure.png", "leg_forces.png")
    pick = {p: plot_names(p, ("a",), ("a", "b")) for p in (True, "default", "all", False, "none")}
    assert pick == {True: ("a",), "default": ("a",), "all": ("a", "b"), False: (), "none": ()}
    with pytest.raises(ValueError, match="plots"):
        plot_names("some", ("a",), ("a", "b"))


def test_write_all_plots(tmp_path):
    path = tmp_path / "trajectory.csv"
    _write_csv(_trajectory(), path)
    traj = biped.read_trajectory_csv(path)
    out = biped.write_biped_plots(traj, _summary(), tmp_path / "plots")
    assert [p.name for p in out] == list(biped.BIPED_PLOT_FILES)
    for p in out:
        _assert_png(p)
    # a selection, in BIPED_PLOT_FILES order; the records' names are the plot module's
    assert [p.name for p in biped.write_biped_plots(traj, _summary(), tmp_path / "two",
                                                    ("leg_forces.png", "stick_figure.png"))] == \
        ["stick_figure.png", "leg_forces.png"]
    with pytest.raises(ValueError, match="unknown biped plots"):
        biped.write_biped_plots(traj, _summary(), tmp_path / "bad", ("knees.png",))
    # no pyplot figure left open (figures are built on matplotlib.figure.Figure)
    import matplotlib.pyplot as plt
    assert plt.get_fignums() == []


def test_comparison_plot(tmp_path):
    rows = [
        {"cost": "J1", "stiffness": "zero", "J1": 209.27, "J2": 0.11, "J3": 1.30, "k": 0.0},
        {"cost": "J1", "stiffness": "free", "J1": 7.587, "J2": 0.1364, "J3": 0.16, "k": 4500.0},
        {"cost": "J2", "stiffness": "zero", "J1": 20.0, "J2": 0.0726, "J3": 0.14, "k": 0.0},
        {"cost": "J2", "stiffness": "free", "J1": 17.17, "J2": 0.0578, "J3": 0.11, "k": 3.0e4},
        {"cost": "J3", "stiffness": "zero", "J1": 200.0, "J2": 0.08, "J3": 1.2976, "k": 0.0},
        {"cost": "J3", "stiffness": "free", "J1": 16.81, "J2": 0.0899, "J3": 0.1437, "k": 9e3},
    ]
    _assert_png(biped.plot_comparison(rows, tmp_path / "comparison.png"))
    # a zero cost (passive gait) switches to a linear axis instead of failing
    rows[1] = dict(rows[1], J1=0.0)
    _assert_png(biped.plot_comparison(rows[:2], tmp_path / "comparison_lin.png"))


@pytest.mark.parametrize("bad, key", [
    ({"stiffness": "stiff"}, "row 0.stiffness"),
    ({"cost": "J4"}, "row 0.cost"),
    ({"J2": None}, "row 0.J2"),
    ({"k": -1.0}, "row 0.k"),
])
def test_comparison_bad_rows(tmp_path, bad, key):
    row = {"cost": "J1", "stiffness": "zero", "J1": 1.0, "J2": 0.1, "J3": 0.2, "k": 0.0}
    with pytest.raises(InputError) as err:
        biped.plot_comparison([dict(row, **bad)], tmp_path / "x.png")
    assert err.value.key == key
    assert not (tmp_path / "x.png").exists()


def test_comparison_duplicate_row(tmp_path):
    row = {"cost": "J1", "stiffness": "zero", "J1": 1.0, "J2": 0.1, "J3": 0.2, "k": 0.0}
    with pytest.raises(InputError):
        biped.plot_comparison([row, dict(row)], tmp_path / "x.png")


def test_read_errors(tmp_path):
    traj = _trajectory(5)
    cols = [c for c in biped.TRAJECTORY_COLUMNS if c != "grf_y"]
    path = tmp_path / "missing.csv"
    _write_csv(traj, path, cols)
    with pytest.raises(InputError) as err:
        biped.read_trajectory_csv(path)
    assert err.value.key == "grf_y" and err.value.source == str(path)

    text = (tmp_path / "ok.csv")
    _write_csv(traj, text)
    lines = text.read_text().splitlines()
    cells = lines[2].split(",")
    cells[biped.TRAJECTORY_COLUMNS.index("q3")] = "nan?"
    lines[2] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        biped.read_trajectory_csv(bad)
    assert err.value.key == "q3 (row 3)" and err.value.value == "nan?"

    with pytest.raises(InputError) as err:
        biped.read_trajectory_csv(tmp_path / "nope.csv")
    assert err.value.key == "file"

    backwards = dict(traj, t=traj["t"][::-1].copy())
    path = tmp_path / "backwards.csv"
    _write_csv(backwards, path)
    with pytest.raises(InputError) as err:
        biped.read_trajectory_csv(path)
    assert err.value.key == "t"


def test_grf_needs_weight(tmp_path):
    summary = _summary()
    del summary["model_parameters"]["total_mass"]
    with pytest.raises(InputError) as err:
        biped.plot_grf(_trajectory(), summary, tmp_path / "grf.png")
    assert err.value.key == "model_parameters.total_mass"
    assert err.value.source == "summary.json"


def test_summary_json_round_trip_titles(tmp_path):
    # plots accept the summary exactly as json.load returns it
    summary = json.loads(json.dumps(_summary()))
    p = biped.plot_com(_trajectory(), summary, tmp_path / "com.png")
    _assert_png(p)
