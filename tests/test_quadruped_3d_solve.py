"""Every shipped 3D quadruped problem solved through the shared driver and written as a result
directory; the files are checked against the physics.

Each problem is solved once per session (``spacegaits solve``'s path: :func:`solve_and_write`);
one of them keeps its two figures.  The checks: IPOPT and every check of the back end pass, the
Hildebrand class of the optimum is the gait of its contact sequence, the written solution.json chains its phases through the model's own transition maps, ``spacegaits classify
RESULT_DIR`` names the same gait, and the 3D bound costs no more than its sagittal equivalent
mapped onto the 3D robot.  The 3D interval kernels take minutes to compile (or the SX virtual
machine minutes to solve with), so the solves are ``slow``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from quadruped3d_results import assert_bound_figures_and_record, read_trajectory

from spacegaits_ocp import cli
from spacegaits_ocp.problem import load
from spacegaits_ocp.records import solve_and_write

ROOT = Path(__file__).parent.parent
SHIPPED_3D = sorted((ROOT / "problems").glob("quadruped3d_*.toml"))
PLOTTED = "quadruped3d_earth_bound"
#: The Hildebrand class of each shipped sequence's optimum.
GAIT_OF_SEQUENCE = {"bound": "bound", "pronk": "pronk"}

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """``solved(name) -> (result, summary, result_dir)``, each shipped 3D problem solved once."""
    cache: dict = {}
    base = tmp_path_factory.mktemp("quadruped3d")

    def get(name: str):
        if name not in cache:
            out = base / name
            result, summary = solve_and_write(load(ROOT / "problems" / f"{name}.toml"), out,
                                              plots="default" if name == PLOTTED else "none", progress=None)
            cache[name] = (result, summary, out)
        return cache[name]

    return get




@pytest.mark.parametrize("name", [p.stem for p in SHIPPED_3D])
def test_shipped_3d_problem_converges_passes_every_check_and_is_its_gait(solved, name):
    result, s, _ = solved(name)
    assert result.success, s["reason"]
    assert s["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    for check in s["checks"].values():
        assert check["passed"], check
    h = s["hildebrand"]
    gait = load(ROOT / "problems" / f"{name}.toml")["gait"]["sequence"]
    assert h["gait"] == GAIT_OF_SEQUENCE[gait], h
    assert set(h["duty_factor"]) == {"LH", "LF", "RH", "RF"}
    for v in h["duty_factor"].values():
        assert 0.0 < v < 1.0
    # the bound's and the pronk's left and right legs land together: a pair shares its duty factor
    assert h["duty_factor"]["LH"] == pytest.approx(h["duty_factor"]["RH"], abs=1e-3)
    assert s["gait"]["speed"] == pytest.approx(1.0)


def test_3d_result_directory_columns_figures_and_solution_round_trip(solved):
    _, s, out = solved(PLOTTED)
    tab = read_trajectory(out)
    for col in ("x", "y", "z", "roll", "pitch", "yaw", "yaw_dot", "gamma_LH", "delta_RF_dot", "contact_LF",
                "tau_LH_fa", "tau_RF_side", "leg_force_RH", "grf_LF_z", "foot_RF_y", "hip_LH_z", "com_z"):
        assert col in tab
    assert {c["name"] for c in s["trajectory_columns"]} == set(tab)
    # the contact flags are the phase names' feet
    for leg in ("LH", "LF", "RH", "RF"):
        in_name = np.array([leg in str(p).split("_") for p in tab["phase"]])
        np.testing.assert_array_equal(tab[f"contact_{leg}"] > 0.5, in_name)
    assert tab["t"][-1] == pytest.approx(s["gait"]["stride_time"])
    assert_bound_figures_and_record(out, s)


def test_classify_names_the_3d_result_as_its_summary_does(solved, capsys):
    _, s, out = solved(PLOTTED)
    assert cli.main(["classify", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["gait"] == s["hildebrand"]["gait"] == "bound"
    for leg, v in s["hildebrand"]["duty_factor"].items():
        assert printed["duty_factor"][leg] == pytest.approx(v, abs=2e-3)


def test_3d_bound_costs_no_more_than_its_sagittal_equivalent(solved):
    """The sagittal optimum of the equivalent robot, mapped onto the 3D one, is a feasible 3D
    stride with half its J1 (two motors share a VLeg's torque): the 3D optimum is not above it."""
    from spacegaits_ocp.transcription.quadruped.sagittal_start import sagittal_equivalent

    result, s, _ = solved("quadruped3d_moon_bound")
    planar = sagittal_equivalent(result.solution.ocp)
    res2 = planar.solve()
    assert res2.success, res2.status
    assert s["costs"]["J1"] <= 0.5 * res2.costs["J1"] * (1 + 1e-6)
