"""Closed-loop hybrid simulation of the biped: Poincare analysis on cases with known answers."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.biped_controller import VirtualConstraints, fit_virtual_constraints
from spacegaits_ocp.models.biped_hzd import bezier_values
from spacegaits_ocp.problem import load
from spacegaits_ocp.simulate.biped_closed_loop import (
    ClosedLoop,
    Walker,
    newton_fixed_point,
    numerical_jacobian,
    simulate_result_dir,
)

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def hzd_result(tmp_path_factory):
    """An HZD result directory (biped_hzd_J1_k0, one start) and its report."""
    from spacegaits_ocp.records import solve_and_write

    out = tmp_path_factory.mktemp("hzd_J1_k0")
    rep, _ = solve_and_write(load(ROOT / "problems" / "biped_hzd_J1_k0.toml"), out, plots=False, starts=1,
                             progress=None)
    assert rep.success, rep.reason
    return out, rep


def test_jacobian_and_fixed_point_of_a_known_map():
    """x -> x* + A (x - x*) + quadratic terms: the fixed point is x*, the Jacobian there A."""
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4)) * 0.3
    xs = rng.normal(size=4)

    def f(x):
        d = x - xs
        return xs + A @ d + 0.5 * d**2

    fp = newton_fixed_point(f, xs + 0.05, h=1e-6, tol=1e-12)
    assert fp.found
    np.testing.assert_allclose(fp.x, xs, atol=1e-10)
    np.testing.assert_allclose(fp.jacobian, A, atol=1e-8)
    np.testing.assert_allclose(np.sort(np.abs(np.linalg.eigvals(numerical_jacobian(f, xs, 1e-6)))),
                               np.sort(np.abs(np.linalg.eigvals(A))), atol=1e-8)


def test_spline_fit_of_a_sampled_step():
    """The spline through samples of smooth constraints reproduces them and their slope
    between the samples."""
    a = np.array([[-0.3, -0.2, 0.0, 0.1, 0.25], [0.25, 0.4, 0.1, -0.2, -0.35],
                  [0.0, -0.02, -0.03, -0.01, 0.0], [0.0, -0.05, -0.08, -0.04, 0.0]])
    s = np.linspace(0, 1, 80)
    theta = -0.3 + 0.6 * s
    thd = 1.0 + 0.3 * s
    # dq_b/dt = dq_b/ds / 0.6 * theta_dot; a Bezier derivative has coefficients M (a_{k+1} - a_k).
    dq_ds = bezier_values(4 * np.diff(a, axis=1), s)
    X = np.vstack([bezier_values(a, s), theta, dq_ds / 0.6 * thd, thd])
    vc = fit_virtual_constraints(X)
    assert vc.theta_plus == pytest.approx(-0.3) and vc.theta_minus == pytest.approx(0.3)
    sm = np.linspace(0, 1, 333)
    np.testing.assert_allclose(vc.spline(-0.3 + 0.6 * sm).T, bezier_values(a, sm), atol=1e-6)
    np.testing.assert_allclose(vc.spline(-0.3, 1), dq_ds[:, 0] / 0.6, atol=1e-6)
    assert vc.fit_error < 1e-9


def test_hzd_orbit_zeta_map_is_the_analytic_one(hzd_result):
    """Known answer: on the constraint surface the step-to-step map of zeta- = sigma-^2 / 2 is
    affine with slope delta_zero^2; two simulated steps from a perturbed theta_dot+ give it."""
    _, rep = hzd_result
    sol = rep.solution
    vc = VirtualConstraints(a=sol.a, theta_plus=sol.theta_plus, theta_minus=sol.theta_minus, source="hzd")
    loop = ClosedLoop(sol.model, sol.hzd, vc, sol.p, sol.step_length)
    walker = Walker(loop, sol.params, sol.step_time, np.array([300, 300, 1500, 1500.0]))

    def zeta_minus(x0):
        chk = walker.step(x0, samples=10)
        assert not chk.failure, chk.failure
        sigma = float(sol.model.angular_momentum(chk.step.x_end, np.zeros(2), sol.p))
        return 0.5 * sigma**2, chk.x_plus

    z_star, x_next = zeta_minus(sol.X[:, 0])
    np.testing.assert_allclose(x_next, sol.X[:, 0], atol=1e-7)  # the orbit is periodic
    x0 = np.array(sol.hzd.manifold(sol.a, sol.theta_plus, sol.theta_minus, sol.theta_plus,
                                   1.03 * sol.X[9, 0], 0.0, sol.p)[0]).ravel()
    z1, x1 = zeta_minus(x0)
    z2, _ = zeta_minus(x1)
    assert (z2 - z_star) / (z1 - z_star) == pytest.approx(sol.delta_zero_sq, abs=1e-6)


def test_a_singular_decoupling_matrix_ends_the_step_with_a_reason(hzd_result, monkeypatch):
    """A feedback whose decoupling matrix LgLf is singular (numpy's LinAlgError in the right-hand
    side) ends the step as "singular", and the walker names it, instead of a traceback."""
    _, rep = hzd_result
    sol = rep.solution
    vc = VirtualConstraints(a=sol.a, theta_plus=sol.theta_plus, theta_minus=sol.theta_minus, source="hzd")
    loop = ClosedLoop(sol.model, sol.hzd, vc, sol.p, sol.step_length)

    def singular(_x):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(loop.controller, "closed_loop", singular)
    st = loop.step(sol.X[:, 0], sol.step_time)
    assert st.ended == "singular" and not st.touchdown and st.duration == 0.0
    np.testing.assert_array_equal(st.x_end, sol.X[:, 0])
    chk = Walker(loop, sol.params, sol.step_time, np.array([300, 300, 1500, 1500.0])).step(sol.X[:, 0])
    assert "decoupling matrix" in chk.failure


def test_simulate_hzd_result_poincare_matches_delta_zero_sq(hzd_result, tmp_path):
    out_dir, rep = hzd_result
    res = simulate_result_dir(out_dir, steps=6, out=tmp_path)
    assert res["steps_completed"] == 6 and res["stopped_because"] == "completed"
    assert res["fixed_point"]["found"]
    assert abs(res["delta_zero_sq_simulated"] - rep.solution.delta_zero_sq) < 1e-3
    eig = res["poincare_eigenvalues"]
    assert eig == sorted(eig, reverse=True)
    assert eig[0] == pytest.approx(rep.solution.delta_zero_sq, abs=1e-3)  # the output dynamics decay
    assert eig[-1] < 1e-4  # the flow direction
    d = res["distance_to_orbit_per_step"]
    assert all(b < a for a, b in itertools.pairwise(d))  # the perturbation shrinks every step
    assert res["contraction_per_step"] == pytest.approx(rep.solution.delta_zero_sq, abs=0.02)
    saved = json.loads((tmp_path / "simulation.json").read_text())
    for key in ("steps_completed", "stopped_because", "poincare_eigenvalues", "delta_zero_sq_simulated"):
        assert key in saved
    for name in ("simulation.csv", "phase_portrait.png", "joints_simulated.png", "convergence.png"):
        assert (tmp_path / name).is_file()


def test_simulate_rejects_a_directory_without_results(tmp_path):
    with pytest.raises(InputError, match="summary.json"):
        simulate_result_dir(tmp_path)


def test_spline_fit_of_an_hzd_step_finds_its_orbit(hzd_result, tmp_path):
    """Known answer for the free-collocation path: the HZD step's trajectory.csv treated as a
    free result (virtual constraints by the spline fit) has the HZD orbit, and its Poincare
    eigenvalue is delta_zero^2."""
    out_dir, rep = hzd_result
    free = tmp_path / "as_free"
    free.mkdir()
    summary = json.loads((out_dir / "summary.json").read_text())
    summary["transcription"] = {"method": "collocation"}
    (free / "summary.json").write_text(json.dumps(summary))
    (free / "trajectory.csv").write_text((out_dir / "trajectory.csv").read_text())
    res = simulate_result_dir(free, steps=2, out=tmp_path / "sim")
    assert res["virtual_constraints"]["source"] == "fit"
    assert res["fixed_point"]["found"]
    assert res["fixed_point"]["distance_to_solved_gait"] < 1e-5  # measured 6e-7
    # The spline through every third sample is not exactly the Bezier surface: 5e-4 measured.
    assert res["poincare_eigenvalues"][0] == pytest.approx(rep.solution.delta_zero_sq, abs=2e-3)
