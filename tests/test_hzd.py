"""HZD transcription of the biped: Bezier impact invariance, zero dynamics against the full
dynamics, quadrature, and every shipped HZD problem solved with 0 < delta_zero^2 < 1."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_no_regression, local_problem
from scipy.integrate import quad, solve_ivp

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.biped import BipedParameters, build_biped
from spacegaits_ocp.models.biped_controller import gains
from spacegaits_ocp.models.biped_hzd import (
    bezier_values,
    build_biped_hzd,
    fit_bezier_clamped,
)
from spacegaits_ocp.problem import load
from spacegaits_ocp.transcription.hzd import (
    chebyshev_lobatto,
    local_interpolation_matrix,
)

ROOT = Path(__file__).resolve().parent.parent
HZD_PROBLEMS = ["biped_hzd_J1_k0", "biped_hzd_J1_kfree", "biped_hzd_J2_k0", "biped_hzd_J2_kfree",
                "biped_hzd_J3_k0", "biped_hzd_J3_kfree"]
#: The seed's Table II reading (clearance off: the closed-loop check without a scuff event).
SEED_PROBLEMS = [f"biped_hzd_seed_{c}_{k}" for c in ("J1", "J2", "J3") for k in ("k0", "kfree")]
_SOLVED: dict = {}


@pytest.fixture(scope="module")
def model():
    return build_biped()


@pytest.fixture(scope="module")
def hzd(model):
    return build_biped_hzd(model, 4)


def solved_hzd(name: str):
    """SolveResult of a shipped HZD problem (the file's starts, the local multistart for a free k),
    cached for the module."""
    from spacegaits_ocp.solve import solve

    if name not in _SOLVED:
        _SOLVED[name] = solve(local_problem(name), workers=1, progress=None)
    return _SOLVED[name]


def _walking_coefficients(alpha=0.3, lean=0.05):
    """a_2..a_4 of a plausible symmetric step (hip ahead at theta- = alpha)."""
    s = np.array([0.5, 0.75, 1.0])
    theta = -alpha + 2 * alpha * s
    return np.vstack([theta - lean, -theta - lean, -0.02 * np.sin(np.pi * s), -0.06 * np.sin(np.pi * s)])


# ------------------------------------------------------------------ construction
def test_bezier_impact_invariance(model, hzd):
    """The completed coefficients put the post-impact state of the model's explicit impact
    map back on the constraint surface (pose and velocity), for several theta_dot-."""
    p = BipedParameters().vector(2500.0)
    alpha = 0.3
    inv = hzd.invariance(a_free=_walking_coefficients(alpha), theta_minus=alpha, p=p)
    a, th_p = np.array(inv["a"]), float(inv["theta_plus"])
    for thd_m in (0.4, 1.3):
        qb, dqb, _ = (np.array(v).ravel() for v in hzd.virtual_constraint(a, th_p, alpha, alpha))
        x_minus = np.r_[qb, alpha, dqb * thd_m, thd_m]
        x_plus = np.array(model.impact(x_minus, p)[0]).ravel()
        assert x_plus[4] == pytest.approx(th_p, abs=1e-12)
        qb_p, dqb_p, _ = (np.array(v).ravel() for v in hzd.virtual_constraint(a, th_p, alpha, th_p))
        np.testing.assert_allclose(x_plus[:4], qb_p, atol=1e-12)
        np.testing.assert_allclose(x_plus[5:9], dqb_p * x_plus[9], atol=1e-12)
        # delta_zero is the ratio of angular momenta about the stance foot across the impact.
        H_minus = float(model.angular_momentum(x_minus, np.zeros(2), p))
        H_plus = float(model.angular_momentum(x_plus, np.zeros(2), p))
        assert float(inv["delta_zero"]) == pytest.approx(H_plus / H_minus, rel=1e-10)


def test_bezier_end_properties():
    a = np.random.default_rng(1).normal(size=(4, 6))
    vals = bezier_values(a, np.array([0.0, 1.0]))
    np.testing.assert_allclose(vals[:, 0], a[:, 0])
    np.testing.assert_allclose(vals[:, 1], a[:, -1])
    s = np.linspace(0, 1, 50)
    target = np.vstack([np.sin(s), s**2, np.cos(2 * s), s])
    fit = fit_bezier_clamped(s, target, 5, np.array([1, 0, 0, 1.0]), np.array([np.cos(1), 2, -2 * np.sin(2), 1]))
    np.testing.assert_allclose(bezier_values(fit, s[[0, -1]]), target[:, [0, -1]], atol=1e-12)
    assert np.max(np.abs(bezier_values(fit, s) - target)) < 1e-3


def test_quadrature_rules():
    s, S = chebyshev_lobatto(12)
    f = np.exp(3 * s)
    np.testing.assert_allclose(S @ f, (np.exp(3 * s) - 1) / 3, atol=1e-9)
    np.testing.assert_allclose(S @ s**12, s**13 / 13, atol=1e-12)
    x = np.linspace(0, 1, 37)
    np.testing.assert_allclose(local_interpolation_matrix(s, x, 5) @ (s**5 - s), x**5 - x, atol=1e-12)


def test_zero_dynamics_closed_form_against_full_dynamics(model, hzd):
    """zeta = sigma^2 / 2 = zeta+ - int alpha1 G5 (scipy quad) along the direct integration of the
    full 10-state dynamics under the input-output linearising controller, started on the surface;
    and the zero-dynamics theta_ddot equals the full model's."""
    p = BipedParameters().vector(2500.0)
    alpha = 0.3
    inv = hzd.invariance(a_free=_walking_coefficients(alpha), theta_minus=alpha, p=p)
    a, th_p = np.array(inv["a"]), float(inv["theta_plus"])
    thd0 = 1.6
    x0 = np.array(hzd.manifold(a, th_p, alpha, th_p, thd0, 0.0, p)[0]).ravel()
    args = (a, th_p, alpha, gains(), p)

    def rhs(_t, x):
        return np.array(hzd.closed_loop(x, *args)[0]).ravel()

    def reach(_t, x):
        return x[4] - alpha

    reach.terminal = True
    sol = solve_ivp(rhs, (0, 3.0), x0, method="DOP853", rtol=1e-11, atol=1e-11, events=reach, dense_output=True)
    assert sol.status == 1, "theta must reach theta- from this theta_dot+"

    def alpha1_g5(th):
        out = hzd.manifold(a, th_p, alpha, th, 1.0, 0.0, p)
        return float(out[4]) * float(out[5])

    sigma0 = float(model.angular_momentum(x0, np.zeros(2), p))
    for t in np.linspace(0, sol.t[-1], 9)[1:]:
        x = sol.sol(t)
        sigma = float(model.angular_momentum(x, np.zeros(2), p))
        V, _ = quad(alpha1_g5, th_p, x[4], epsabs=1e-12, epsrel=1e-12)
        assert 0.5 * sigma**2 == pytest.approx(0.5 * sigma0**2 - V, rel=1e-7)
        # On the surface, the zero dynamics' theta_ddot is the full model's.
        thdd = float(hzd.zero_dynamics(a, th_p, alpha, x[4], x[9], p))
        assert thdd == pytest.approx(rhs(t, x)[9], rel=1e-6, abs=1e-8)
        y = np.array(hzd.controller(x, *args)[1]).ravel()
        assert np.max(np.abs(y)) < 1e-8


def test_hzd_input_errors():
    prob = load(ROOT / "problems" / "biped_hzd_J1_k0.toml")
    from spacegaits_ocp.transcription.hzd import validate

    with pytest.raises(InputError, match="bezier_degree"):
        validate(prob.with_changes({"transcription.bezier_degree": 2}))
    with pytest.raises(InputError, match="theta_increasing"):
        validate(prob.with_changes({"gait.theta_increasing": False}))


# ------------------------------------------------------------------ shipped problems
@pytest.mark.parametrize("name", HZD_PROBLEMS + SEED_PROBLEMS)
def test_shipped_hzd_problem_solves_stably(name):
    rep = solved_hzd(name)
    assert rep.success, rep.reason
    sol = rep.solution
    assert_no_regression(name, sol.costs[rep.problem.cost])
    margin = rep.problem["transcription"]["stability_margin"]
    assert 0 < margin - 1e-6 <= sol.delta_zero_sq <= 1 - margin + 1e-6
    # The NLP's orbit is the integrated one: zero-dynamics quadrature to ~1e-8.
    assert rep.checks.checks["zero_dynamics_quadrature"].value < 1e-6
    assert rep.checks.checks["closed_loop_reintegration"].value < 1e-6
    g = rep.problem["gait"]
    assert g["speed_min"] - 1e-6 <= sol.speed <= g["speed_max"] + 1e-6
    if rep.problem["design"]["k_mode"] == "fixed":
        assert sol.stiffness == rep.problem["design"]["k"]


def test_k_free_never_costlier_than_k_zero():
    """The k-free problem contains the k = 0 gait: its optimum must not be costlier (the best of
    the starts; a failure here means a poor local optimum)."""
    for cost in ("J1", "J3"):
        k0 = solved_hzd(f"biped_hzd_{cost}_k0").solution.costs[cost]
        kf = solved_hzd(f"biped_hzd_{cost}_kfree").solution.costs[cost]
        assert kf <= k0 * (1 + 1e-6)


def test_solve_and_write_outputs(tmp_path):
    from spacegaits_ocp.records import solve_and_write

    prob = load(ROOT / "problems" / "biped_hzd_J1_k0.toml")
    out, _ = solve_and_write(prob, tmp_path, starts=1, progress=None)  # the default two figures
    assert out.success
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["transcription"]["method"] == "hzd"
    assert 0 < summary["delta_zero_sq"] < 1
    a = np.array(summary["bezier"]["coefficients"])
    assert a.shape == (4, 5)
    for name in ("stick_figure.png", "leg_forces.png", "trajectory.csv"):
        assert (tmp_path / name).is_file()
    assert not (tmp_path / "joints.png").exists()
    with open(tmp_path / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    q = np.array([[float(r[f"q{i}"]) for i in range(1, 6)] for r in rows])
    # The table's actuated coordinates are the Bezier polynomials of its theta.
    s = (q[:, 4] - summary["bezier"]["theta_plus"]) / (summary["bezier"]["theta_minus"]
                                                        - summary["bezier"]["theta_plus"])
    np.testing.assert_allclose(bezier_values(a, s).T, q[:, :4], atol=1e-8)
    assert summary["costs"]["J1"] == pytest.approx(summary["zero_dynamics"]["costs_dense_simpson"]["J1"], rel=1e-4)


# ------------------------------------------------------------------ kernels and the fast checks
def _nlp_derivatives(ocp, w, lam):
    """f, g, grad f, jac g, hess of the Lagrangian of the built IPOPT solver (dense arrays)."""
    import casadi as ca

    S = ocp.nlp._solvers["default"]
    out = {}
    for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
        f = S.get_function(name)
        args = [w, np.zeros(0)] + ([1.0, lam] if name == "nlp_hess_l" else [])
        res = f(*args)
        res = res if isinstance(res, (list, tuple)) else [res]
        out[name] = [np.array(ca.densify(ca.DM(r))) for r in res]
    return out


def test_compiled_kernels_give_the_sx_nlp_values_and_derivatives(model, hzd):
    """The NLP over the compiled impact and node kernels (MX) and the one over their SX Functions
    (expanded) agree in f, g and every derivative IPOPT uses (J3, k free: every block)."""
    from spacegaits_ocp.solve import backend_named
    from spacegaits_ocp.transcription import kernels
    from spacegaits_ocp.transcription.hzd import BipedHZDOCP

    if not kernels.compiler_available():
        pytest.skip("no C compiler")
    prob = load(ROOT / "problems" / "biped_hzd_J3_kfree.toml")
    rng = np.random.default_rng(3)
    vals = {}
    for compiled in (True, False):
        ocp = BipedHZDOCP(prob, model, hzd, compile=compiled)
        assert ocp.kernels.compiled == compiled and ocp.expand == (not compiled)
        ocp.nlp.build_solver(backend_named("biped-hzd").ipopt_options(ocp, warm=False), expand=ocp.expand)
        if compiled:
            w = ocp.guess_from_shape(ocp.random_shape(rng)) / ocp.nlp._wscale
            lam = rng.normal(size=ocp.nlp._gscale.size)
        vals[compiled] = _nlp_derivatives(ocp, w, lam)
    for name, outs in vals[True].items():
        for a, b in zip(outs, vals[False][name]):
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max()), err_msg=name)


def test_node_kernel_on_the_surface_is_the_manifold(model, hzd):
    """The node kernel at (q, dq, ddq) of the Bezier surface (formed from the basis matrices as the
    transcription does) gives the manifold Function's u, unactuated residual, alpha1 and G_5."""
    from spacegaits_ocp.models.biped_hzd import bezier_derivative_matrices
    from spacegaits_ocp.transcription.hzd import hzd_kernels

    par = BipedParameters()
    K = hzd_kernels(model, hzd, par, compile=False)
    k = 2500.0
    p = par.vector(k)
    inv = hzd.invariance(a_free=_walking_coefficients(0.3), theta_minus=0.3, p=p)
    a, th_p, th_m = np.array(inv["a"]), float(inv["theta_plus"]), 0.3
    s = np.array([0.0, 0.13, 0.5, 0.91, 1.0])
    B, dB, ddB = bezier_derivative_matrices(4, s)
    span = th_m - th_p
    for j, (thd, thdd) in enumerate(zip((1.2, 0.8, 1.5, 0.9, 1.1), (-2.0, 0.5, 3.0, -1.0, 0.0))):
        theta = th_p + s[j] * span
        qb, dqb, ddqb = (np.array(v).ravel() for v in hzd.virtual_constraint(a, th_p, th_m, theta))
        np.testing.assert_allclose(a @ B[j], qb, atol=1e-13)
        np.testing.assert_allclose(a @ dB[j] / span, dqb, atol=1e-12)
        np.testing.assert_allclose(a @ ddB[j] / span**2, ddqb, atol=1e-10)
        q = np.r_[qb, theta]
        dq = np.r_[dqb * thd, thd]
        ddq = np.r_[ddqb * thd**2 + dqb * thdd, thdd]
        u, unact, d5, g5, *_ = (np.array(v).ravel() for v in K.node(q, dq, ddq, k))
        _, _, u_m, unact_m, alpha1_m, g5_m = (np.array(v).ravel() for v in
                                              hzd.manifold(a, th_p, th_m, theta, thd, thdd, p))
        np.testing.assert_allclose(u, u_m, rtol=1e-12, atol=1e-9)
        assert unact[0] == pytest.approx(unact_m[0], rel=1e-12, abs=1e-9)
        assert d5 @ np.r_[dqb, 1.0] == pytest.approx(alpha1_m[0], rel=1e-12)
        assert g5[0] == pytest.approx(g5_m[0], rel=1e-12)


def test_guess_completion_satisfies_the_lifted_power_constraints(model, hzd):
    """The analytic guess carries the node powers and slacks of its own gait: the zd.power and
    power_split rows of g vanish there."""
    from spacegaits_ocp.solve import backend_named
    from spacegaits_ocp.transcription.hzd import BipedHZDOCP

    prob = load(ROOT / "problems" / "biped_hzd_J2_k0.toml")
    ocp = BipedHZDOCP(prob, model, hzd, compile=False)
    ocp.nlp.build_solver(backend_named("biped-hzd").ipopt_options(ocp, warm=False), expand=False)
    w = ocp.guess_from_shape(ocp.default_shape())
    g = np.array(ocp.nlp._solvers["default"].get_function("nlp_g")(w / ocp.nlp._wscale, [])).ravel()
    g = g * ocp.nlp._gscale
    groups = {name: (off, size) for name, off, size in ocp.nlp.constraint_groups()}
    for name in ("zd.power", "single_support.power_split"):
        off, size = groups[name]
        assert np.max(np.abs(g[off:off + size])) < 1e-12, name
    b = ocp.nlp.blocks["zd.power"]
    assert np.max(np.abs(w[b.offset:b.offset + b.size])) > 1e-3  # the gait's powers, not the zero init


def test_compile_never_gives_the_same_optimum():
    """``solver.compile = "never"`` (SX Functions, expanded NLP) solves to the compiled optimum."""
    from spacegaits_ocp.solve import solve

    prob = load(ROOT / "problems" / "biped_hzd_J2_k0.toml").with_changes({"solver.compile": "never"})
    rep = solve(prob, starts=1, progress=None)
    assert not rep.ocp.kernels.compiled and rep.ocp.expand
    assert rep.success, rep.reason
    ref = solved_hzd("biped_hzd_J2_k0").solution.costs["J2"]
    assert rep.solution.costs["J2"] == pytest.approx(ref, rel=1e-7)


def test_buffered_checks_equal_the_reference_implementations():
    """The HZD checks' buffered closed loop gives the steps of :class:`ClosedLoop` (same
    integrations)."""
    from spacegaits_ocp.models.biped_controller import VirtualConstraints
    from spacegaits_ocp.simulate.biped_closed_loop import ClosedLoop
    from spacegaits_ocp.solve.checks.hzd import FastClosedLoop

    rep = solved_hzd("biped_hzd_J1_kfree")
    sol = rep.solution
    vc = VirtualConstraints(a=sol.a, theta_plus=sol.theta_plus, theta_minus=sol.theta_minus, source="hzd")
    steps = [cls(sol.model, sol.hzd, vc, sol.p, sol.step_length).step(sol.X[:, 0], 1.5 * sol.step_time, 120)
             for cls in (ClosedLoop, FastClosedLoop)]
    assert steps[0].ended == steps[1].ended == "touchdown"
    assert steps[1].duration == pytest.approx(steps[0].duration, rel=1e-12)
    np.testing.assert_allclose(steps[1].x, steps[0].x, rtol=0, atol=1e-12)
