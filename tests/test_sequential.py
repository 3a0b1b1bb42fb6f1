"""Sequential design (gait fixed, only k): exact against the solution and the dynamics."""

import numpy as np
import pytest

from spacegaits_ocp.analysis.sequential import (
    LEGS,
    costs_with_stiffness,
    sequential_stiffness,
)

GAMMA = 0.0032


@pytest.fixture(scope="module")
def k0_gait(solved):
    return solved("biped_J1_k0").solution


def test_costs_at_the_solution_stiffness_are_the_solution_costs(k0_gait):
    ours = costs_with_stiffness(k0_gait, k0_gait.stiffness, GAMMA)
    for name in ("J1", "J2", "J3"):
        assert ours[name] == pytest.approx(k0_gait.costs[name], rel=1e-9)


def test_retuned_springs_leave_the_motion_unchanged(k0_gait):
    """u_i(k) = u_i(0) + k q_i gives the same accelerations at every collocation point."""
    sol, k = k0_gait, 3000.0
    d = sol.scheme.degree
    X = sol.Xc
    U0 = np.repeat(sol.U, d, axis=1)
    Uk = U0.copy()
    for i in LEGS:
        Uk[i] += (k - sol.stiffness) * X[i]
    n = X.shape[1]
    ode = sol.model.stance.ode.map(n)
    a0 = np.array(ode(X, U0, np.tile(sol.params.vector(sol.stiffness)[:, None], n)))
    ak = np.array(ode(X, Uk, np.tile(sol.params.vector(k)[:, None], n)))
    np.testing.assert_allclose(ak, a0, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("cost", ["J1", "J2", "J3"])
def test_the_sequential_stiffness_is_the_minimum_over_k(k0_gait, cost):
    res = sequential_stiffness(k0_gait, cost, GAMMA, 0.0, 1e5)
    assert 0.0 <= res.k <= 1e5
    grid = np.r_[np.linspace(0.0, 2e4, 401), res.k + np.linspace(-50, 50, 21)]
    grid = grid[(grid >= 0) & (grid <= 1e5)]
    values = [costs_with_stiffness(k0_gait, k, GAMMA)[cost] for k in grid]
    assert res.costs[cost] <= min(values) + 1e-12 * abs(res.costs[cost])
    assert res.costs[cost] <= res.costs_at_k0[cost] + 1e-15
