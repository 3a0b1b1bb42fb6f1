"""The transcription on problems with known solutions, over schemes, degrees and meshes."""

from collections import OrderedDict

import casadi as ca
import numpy as np
import pytest
from known_problems import min_time_bang_bang, rest_to_rest

from spacegaits_ocp.models.quadruped_sagittal import sagittal_model
from spacegaits_ocp.transcription import collocation, kernels
from spacegaits_ocp.transcription.collocation import CollocationScheme, PhaseGrid

SCHEMES = ["radau", "legendre"]
DEGREES = [1, 2, 3, 4, 5]


def exact_for(scheme: str, degree: int) -> bool:
    """Position is quadratic in t on an interval with constant force: collocation
    reproduces it for degree >= 2, and for the midpoint rule (Legendre 1)."""
    return degree >= 2 or scheme == "legendre"


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("degree", DEGREES)
def test_scheme_coefficients_are_exact_for_polynomials(scheme, degree):
    s = CollocationScheme.make(scheme, degree)
    # Derivative and end value of a degree-d polynomial are exact; quadrature of degree 2d-1 (Legendre)
    # or 2d-2 (Radau) is exact.
    rng = np.random.default_rng(degree)
    c = rng.normal(size=degree + 1)
    poly = np.poly1d(c)
    vals = poly(s.tau)
    np.testing.assert_allclose(vals @ s.C[:, 1:], np.polyder(poly)(s.tau[1:]), atol=1e-10)
    np.testing.assert_allclose(vals @ s.D, poly(1.0), atol=1e-12)
    qdeg = 2 * degree - 1 if scheme == "legendre" else 2 * degree - 2
    q = np.poly1d(rng.normal(size=qdeg + 1))
    np.testing.assert_allclose(s.B[1:] @ q(s.tau[1:]), np.polyint(q)(1.0), rtol=1e-10, atol=1e-12)
    assert s.B[0] == 0.0
    assert abs(s.basis(np.array([0.37])) @ vals - poly(0.37)) < 1e-10


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("degree", DEGREES)
@pytest.mark.parametrize("N", [6, 15])
def test_rest_to_rest_minimum_effort(scheme, degree, N):
    sol = rest_to_rest(scheme, degree, N)
    if exact_for(scheme, degree):
        assert sol.objective == pytest.approx(sol.exact, rel=1e-7)
    else:
        # Implicit Euler: first order, converging to the discrete optimum.
        assert abs(sol.objective - sol.exact) / sol.exact < 3.0 / N
    # The optimal force is affine in time (sampled at interval midpoints).
    U = sol.U.ravel()
    slope = np.diff(U)
    assert np.ptp(slope) < 1e-5 * np.max(np.abs(U)) or not exact_for(scheme, degree)


def test_rest_to_rest_converges_to_the_continuous_optimum():
    errs = [abs(rest_to_rest("radau", 3, N).objective - 48.0) for N in (5, 10, 20)]
    # 12 m^2 D^2 / T^3 = 48 for m = 2: error ~ 48 / N^2.
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 48.0 / 20**2 * 1.01


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("degree", [2, 3, 5])
@pytest.mark.parametrize("N", [4, 10])
def test_minimum_time_bang_bang(scheme, degree, N):
    sol = min_time_bang_bang(scheme, degree, N)
    assert sol.duration == pytest.approx(sol.exact_duration, rel=1e-6)
    U = sol.U.ravel()
    np.testing.assert_allclose(U[: N // 2], 1.0, atol=1e-5)
    np.testing.assert_allclose(U[N // 2 :], -1.0, atol=1e-5)


@pytest.fixture
def composed(monkeypatch):
    """Every interval Function composed of point Functions, however small."""
    monkeypatch.setattr(collocation, "COMPOSED_INSTRUCTIONS", 0)
    monkeypatch.setattr(collocation, "_KERNELS", OrderedDict())


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("degree", [2, 5])
@pytest.mark.parametrize("compile", [False, True])
def test_composed_intervals_solve_rest_to_rest(composed, scheme, degree, compile, tmp_path, monkeypatch):
    monkeypatch.setenv(kernels.CACHE_ENV, str(tmp_path))
    sol = rest_to_rest(scheme, degree, 6, compile=compile)
    assert sol.objective == pytest.approx(sol.exact, rel=1e-7)
    assert [type(library) for _, library in collocation._KERNELS.values()] == [kernels.Composition]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_composed_intervals_solve_minimum_time(composed, scheme):
    sol = min_time_bang_bang(scheme, 3, 4)
    assert [type(library) for _, library in collocation._KERNELS.values()] == [kernels.Composition]
    assert sol.duration == pytest.approx(sol.exact_duration, rel=1e-6)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("time_scaled", [False, True])
def test_composed_interval_equals_the_sx_interval(scheme, time_scaled):
    """Values, constraint Jacobian and Lagrangian Hessian (with its gradient) of a quadruped stance
    interval, composed of point Functions and as one SX Function, at a random point (the composed
    one may hold a few more structural nonzeros: the ends' h = 1 is a number, not a symbol)."""
    phase = sagittal_model().phase("rear_stance")
    x, xdot, u, p = (ca.SX.sym(n, phase.outputs.sparsity_in(i)) for i, n in enumerate(("x", "xdot", "u", "p")))
    out = phase.outputs(x=x, xdot=xdot, u=u, p=p)
    path = ca.Function("path", [x, xdot, u, p], [ca.vertcat(out["leg_force_rear"], out["friction_margin_rear"])],
                       ["x", "xdot", "u", "p"], ["g"])
    integrand = ca.Function("power", [x, xdot, u, p], [ca.vertcat(out["hip_power_rear"], u[0] ** 2)],
                            ["x", "xdot", "u", "p"], ["l"])
    p_constant = np.full(phase.np, np.nan)
    p_constant[0] = 9.0
    sch = CollocationScheme.make(scheme, 3)
    F = PhaseGrid.interval_function(phase, sch, path, integrand, p_constant, time_scaled=time_scaled)
    comp = PhaseGrid.composition(phase, sch, PhaseGrid.point_function(phase, path, integrand, p_constant,
                                                                      time_scaled=time_scaled))
    G = PhaseGrid.composed_interval_function(phase, sch, comp)
    rng = np.random.default_rng(3)
    args = [0.3 * rng.standard_normal(F.size_in(i)) + (0.4 if F.name_in(i) == "h" else 0.0) for i in range(F.n_in())]
    ybar = [rng.standard_normal(F.size_out(j)) for j in range(F.n_out())]
    pairs = [(F(*args), G(*args)),
             ([kernels.constraint_jacobian_kernel(F)(*args)], [kernels.constraint_jacobian_kernel(G, comp)(*args)]),
             (kernels.lagrangian_hessian_kernel(F, None, gradient=True)(*args, *ybar),
              kernels.lagrangian_hessian_kernel(G, comp, gradient=True)(*args, *ybar))]
    for expected, got in pairs:
        for a, b in zip(expected, got):
            a, b = np.array(a), np.array(b)
            np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-10 * max(1.0, np.max(np.abs(a), initial=0.0)))
