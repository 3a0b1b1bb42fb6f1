"""The 3D result directory, written for a known 3D stride without a 3D solve.

The sagittal optimum of the equivalent robot, mapped onto the 3D one, is a stride that satisfies
every constraint of the 3D NLP (tests/test_quadruped_3d_gait.py); written as a result directory
(the path ``spacegaits solve`` takes after IPOPT), its files must describe that stride: the
four feet's contacts are the phase names', each pair of legs carries what its VLeg does in the
sagittal records, the Hildebrand class is a bound, ``spacegaits classify RESULT_DIR`` agrees, and solution.json chains
its phases through the model's transition maps.  A coarse mesh and the SX virtual machine keep it
fast (no 3D kernel is compiled and no 3D IPOPT solver built).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from quadruped3d_results import assert_bound_figures_and_record, read_trajectory

from spacegaits_ocp import cli
from spacegaits_ocp.problem import load
from spacegaits_ocp.records import write_result
from spacegaits_ocp.solve import backend_for
from spacegaits_ocp.solve.backends.quadruped import trajectory_table
from spacegaits_ocp.solve.result import SolveResult
from spacegaits_ocp.transcription.nlp import NLPResult
from spacegaits_ocp.transcription.quadruped.guess import guess_from_sagittal
from spacegaits_ocp.transcription.quadruped.sagittal_start import sagittal_equivalent
from spacegaits_ocp.transcription.solution import SolverInfo

ROOT = Path(__file__).parent.parent
LEGS = ("LH", "LF", "RH", "RF")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """(result directory, summary, the OCP, the sagittal optimum) of the mapped moon bound."""
    prob = load(ROOT / "problems" / "quadruped3d_moon_bound.toml").with_changes(
        {"transcription.intervals": 3, "solver.compile": "never"})
    backend = backend_for(prob)
    ocp = backend.build(prob)
    planar_ocp = sagittal_equivalent(ocp)
    planar = planar_ocp.solve()
    assert planar.success, planar.status
    w = guess_from_sagittal(ocp, planar_ocp, planar)
    nres = NLPResult(w=w, lam_w=np.zeros_like(w), lam_g=np.zeros(0), g=np.zeros(0), f=float("nan"),
                     status="mapped sagittal optimum", success=True, iterations=0, wall_time=0.0,
                     time_function_eval=0.0, max_violation=0.0, blocks=ocp.nlp.blocks)
    sol = backend.extract(ocp, nres, SolverInfo("mapped sagittal optimum", True, 0, 0.0, 0.0))
    report = backend.check(prob, sol)
    # no IPOPT result: no multipliers for summary.json's active constraints
    rep = SolveResult(problem=prob, backend=backend.name, solution=sol, checks=report, success=True, reason="")
    out = tmp_path_factory.mktemp("q3d") / "bound"
    summary = write_result(rep, out, plots="default")
    return out, summary, ocp, (planar_ocp, planar)




def test_contacts_forces_and_costs_of_the_written_stride(written):
    out, s, ocp, (planar_ocp, planar) = written
    tab = read_trajectory(out)
    assert {c["name"] for c in s["trajectory_columns"]} == set(tab)
    for leg in LEGS:
        in_name = np.array([leg in str(p).split("_") for p in tab["phase"]])
        np.testing.assert_array_equal(tab[f"contact_{leg}"] > 0.5, in_name)
        # an airborne leg carries no force
        assert np.all(tab[f"grf_{leg}_z"][~in_name] == 0.0)
    # left-right symmetric: each left leg's forces and torques are its right partner's, y mirrored
    for left, right in (("LH", "RH"), ("LF", "RF")):
        np.testing.assert_allclose(tab[f"grf_{left}_z"], tab[f"grf_{right}_z"], atol=1e-9)
        np.testing.assert_allclose(tab[f"foot_{left}_y"], -tab[f"foot_{right}_y"], atol=1e-9)
        np.testing.assert_allclose(tab[f"tau_{left}_fa"], tab[f"tau_{right}_fa"], atol=1e-12)
    assert np.max(np.abs(tab["y"])) < 1e-12 and np.max(np.abs(tab["roll"])) < 1e-12
    # the records of the sagittal optimum on the same mesh: each VLeg's force, torque and the body
    # are its pair's
    p_tab = trajectory_table(planar_ocp, planar)
    np.testing.assert_allclose(tab["t"], p_tab["t"], atol=1e-12)
    for a, b in (("x", "x"), ("z", "y"), ("pitch", "theta"), ("x_dot", "x_dot"), ("pitch_dot", "theta_dot")):
        np.testing.assert_allclose(tab[a], p_tab[b], atol=1e-9)
    for vleg, (left, right) in (("rear", ("LH", "RH")), ("front", ("LF", "RF"))):
        for a, b in (("x", "x"), ("z", "y")):
            np.testing.assert_allclose(tab[f"grf_{left}_{a}"] + tab[f"grf_{right}_{a}"], p_tab[f"grf_{vleg}_{b}"],
                                       atol=1e-6 * ocp.weight)
        np.testing.assert_allclose(tab[f"tau_{left}_fa"] + tab[f"tau_{right}_fa"], p_tab[f"tau_{vleg}"], atol=1e-12)
        np.testing.assert_allclose(tab[f"gamma_{left}"], p_tab[f"gamma_{vleg}"], atol=1e-9)
        np.testing.assert_allclose(tab[f"leg_force_{left}"] + tab[f"leg_force_{right}"], p_tab[f"leg_force_{vleg}"],
                                   atol=1e-6 * ocp.weight)
    # two motors share a VLeg's torque: J1 halves, the seed cost and J2 stay
    assert s["costs"]["J1"] == pytest.approx(0.5 * planar.costs["J1"], rel=1e-9)
    assert s["costs"]["J2"] == pytest.approx(planar.costs["J2"], rel=1e-9)


def test_hildebrand_class_and_classify_of_the_result_directory(written, capsys):
    out, s, _, _ = written
    h = s["hildebrand"]
    assert h["gait"] == "bound" and h["foot_set"] == "quadruped"
    assert h["duty_factor"]["LH"] == pytest.approx(h["duty_factor"]["RH"]) and h["pair_lags"]["hind"] == 0.0
    assert cli.main(["classify", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["gait"] == "bound"
    for leg in LEGS:
        assert printed["duty_factor"][leg] == pytest.approx(h["duty_factor"][leg], abs=2e-3)


def test_figures_and_solution_json(written):
    out, s, _, _ = written
    assert_bound_figures_and_record(out, s)


@pytest.mark.parametrize("command", ["simulate", "animate"])
def test_simulate_and_animate_refuse_a_3d_result_with_exit_2(written, capsys, command):
    out = written[0]
    assert cli.main([command, str(out)]) == 2
    err = capsys.readouterr().err
    assert "quadruped_3d" in err and "not" in err and "Traceback" not in err
