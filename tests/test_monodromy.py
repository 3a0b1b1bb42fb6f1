"""Multipliers of the open-loop stride from the NLP (analysis/monodromy.py), checked against
closed forms, event-located integrations and the rigid-contact stride map linearised numerically
(simulate/quadruped/rigid_stride_map.py)."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import local_problem
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from spacegaits_ocp.analysis.monodromy import (
    match_multipliers,
    phase_transition_matrix,
    saltation_matrix,
    stride_multipliers,
)
from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.records import solve_and_write
from spacegaits_ocp.records.quadruped import load_result
from spacegaits_ocp.simulate.quadruped.rigid_stride_map import OpenLoopRigidStride, linearise
from spacegaits_ocp.transcription.collocation import CollocationScheme

RESULTS = Path(__file__).resolve().parents[1] / "results" / "quadruped"
#: Shipped planar results whose stride map is differentiable (single-leg events, legs with mass).
DIFFERENTIABLE = ("quadruped_earth_design", "quadruped_earth_seed_design", "quadruped_earth_bound_fixed",
                  "quadruped_earth_bound_robust", "quadruped_mars_design", "quadruped_mars_seed_design",
                  "quadruped_mars_bound_robust", "quadruped_moon_bound", "quadruped_slope10_bound",
                  "quadruped_coronal_pace")


def _phase(name, x, u, p, xdot_expr) -> Phase:
    """A Phase of an explicit ODE (its residual, outputs and energy are what the tests need)."""
    xd = ca.SX.sym("xd", x.numel())
    ode = ca.Function(f"{name}_ode", [x, u, p], [xdot_expr], ["x", "u", "p"], ["xdot"])
    res = ca.Function(f"{name}_residual", [x, xd, u, p], [xd - xdot_expr], ["x", "xdot", "u", "p"], ["res"])
    out = ca.Function(f"{name}_outputs", [x, xd, u, p], [x], ["x", "xdot", "u", "p"], ["state"])
    energy = ca.Function(f"{name}_energy", [x, p], [ca.sumsqr(x)], ["x", "p"], ["kinetic"])
    return Phase(name, ode, res, out, energy, tuple(f"x{i}" for i in range(x.numel())),
                 tuple(f"u{i}" for i in range(u.numel())), tuple(f"p{i}" for i in range(p.numel())))


def _stride(name, results=RESULTS):
    rec = load_result(results / name)
    model = rec.virtual_leg_model()
    phases = [model.phase(n) for n in rec.sequence]
    n = len(phases)
    transitions = [model.transition(a, rec.sequence[(j + 1) % n]) for j, a in enumerate(rec.sequence)]
    scheme = CollocationScheme.make(rec.scheme["name"], rec.scheme["degree"])
    return model, scheme, phases, transitions, rec.phases


def test_ballistic_flight_matrix_is_the_closed_form():
    """A point mass in gravity g (a parameter, carried as a constant state): x(T) = x0 + v0 T,
    y(T) = y0 + w0 T - g T^2 / 2, so d(y, w)(T)/dg = (-T^2 / 2, -T)."""
    x, u, p = ca.SX.sym("x", 4), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    ph = _phase("ballistic", x, u, p, ca.vertcat(x[2], x[3], 0, -p[0]))
    T, N = 0.37, 5
    scheme = CollocationScheme.make("radau", 3)
    mesh = np.linspace(0.0, T, N + 1)
    Phi = phase_transition_matrix(ph, scheme, mesh, np.zeros((4, N + 1)), np.zeros((4, 3 * N)), np.zeros((1, N)),
                                  np.array([9.81]), carried=np.array([0]))
    expected = np.eye(5)
    expected[0, 2] = expected[1, 3] = T
    expected[1, 4], expected[3, 4] = -T**2 / 2, -T
    np.testing.assert_allclose(Phi, expected, atol=1e-13)


@pytest.mark.parametrize("scheme,degree,order", [("radau", 4, 7), ("legendre", 3, 6), ("legendre", 2, 4)])
def test_linear_phase_matrix_converges_to_the_matrix_exponential(scheme, degree, order):
    """x' = A x + B u (a damped oscillator driven by u): Phi -> expm(A T) whatever the inputs, at the
    collocation's superconvergent order at the mesh points (Radau 2d - 1, Legendre 2d)."""
    A = np.array([[0.0, 1.0], [-40.0, -0.8]])
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    ph = _phase("linear", x, u, p, ca.DM(A) @ x + ca.DM([0.0, 1.0]) * u)
    T = 1.3
    sch = CollocationScheme.make(scheme, degree)
    errors = []
    for N in (20, 40):
        mesh = np.linspace(0.0, T, N + 1)
        U = np.sin(np.arange(N))[None, :]
        Phi = phase_transition_matrix(ph, sch, mesh, np.zeros((2, N + 1)), np.zeros((2, degree * N)), U,
                                      np.zeros(0), carried=np.array([], int))
        errors.append(np.max(np.abs(Phi - expm(A * T))))
    assert np.log2(errors[0] / errors[1]) == pytest.approx(order, abs=0.3)
    assert errors[1] < 1e-4


def test_saltation_matrix_matches_differences_of_an_event_located_integration():
    """A ball on a damped spring before the ground y = 0, a nonlinear restitution law at impact and
    another vector field after it: the fixed-time map across the event, differenced, is
    Phi+(t1 - t*) S Phi-(t*)."""
    def f_minus(_t, z):
        return np.array([z[1], -9.81 - 0.3 * z[1] - 2.0 * z[0]])

    def f_plus(_t, z):
        return np.array([z[1], -9.81 - 1.1 * z[1] * abs(z[1])])

    def jump(z):
        return np.array([z[0] + 0.05 * z[1] ** 2, -0.7 * z[1] + 0.2 * z[1] ** 2])

    def jump_jacobian(z):
        return np.array([[1.0, 0.1 * z[1]], [0.0, -0.7 + 0.4 * z[1]]])

    def ground(_t, z):
        return z[0]

    ground.terminal, ground.direction = True, -1
    t1, opts = 1.0, dict(method="DOP853", rtol=1e-13, atol=1e-13)

    def run(z0):
        a = solve_ivp(f_minus, (0.0, t1), z0, events=ground, **opts)
        ts, zs = a.t_events[0][0], a.y_events[0][0]
        b = solve_ivp(f_plus, (ts, t1), jump(zs), **opts)
        return b.y[:, -1], ts, zs

    z0 = np.array([1.0, 0.5])
    _, ts, zs = run(z0)
    assert 0.2 < ts < 0.8
    h = 1e-4  # truncation ~h^2; the located event time carries the dense output's error / h
    fd = np.column_stack([(run(z0 + h * e)[0] - run(z0 - h * e)[0]) / (2 * h) for e in np.eye(2)])

    def stm(f, ta, tb, za):
        """State-transition matrix by differencing the flow (no event inside)."""
        return np.column_stack([(solve_ivp(f, (ta, tb), za + h * e, **opts).y[:, -1]
                                 - solve_ivp(f, (ta, tb), za - h * e, **opts).y[:, -1]) / (2 * h) for e in np.eye(2)])

    S = saltation_matrix(jump_jacobian(zs), f_minus(ts, zs), f_plus(ts, jump(zs)), np.array([1.0, 0.0]))
    predicted = stm(f_plus, ts, t1, jump(zs)) @ S @ stm(f_minus, 0.0, ts, z0)
    np.testing.assert_allclose(predicted, fd, rtol=1e-6, atol=1e-7)
    # without the vector-field terms the prediction is wrong (the event time moves)
    wrong = stm(f_plus, ts, t1, jump(zs)) @ jump_jacobian(zs) @ stm(f_minus, 0.0, ts, z0)
    assert np.max(np.abs(wrong - fd)) > 0.1


def test_saltation_matrix_refuses_a_grazing_event():
    with pytest.raises(ValueError, match="tangent"):
        saltation_matrix(np.eye(2), [1.0, 0.0], [1.0, 0.0], [0.0, 1.0])


def test_stride_multipliers_remove_time_shift_and_translation():
    """Earth bound: 10 states at the closing touchdown, 8 multipliers; the translation is an exact
    eigenvector; the multipliers do not depend on where the stride starts (the section)."""
    model, scheme, phases, transitions, values = _stride("quadruped_earth_design")
    m = stride_multipliers(model, scheme, phases, transitions, values)
    assert m.reason == ""
    assert m.multipliers.shape == (8,)
    assert m.translation_residual < 1e-8
    assert np.all(np.diff(np.abs(m.multipliers)) <= 1e-12)
    assert m.max_modulus > 1.0  # the open-loop Earth bound is unstable
    for shift in (1, 2, 3):
        r = [list(a[shift:]) + list(a[:shift]) for a in (phases, transitions, values)]
        other = stride_multipliers(model, scheme, *r)
        # sections differ by the discretisation: Pi uses the vector field, not the collocated flow
        assert match_multipliers(m.multipliers, other.multipliers)[0] < 1e-4 * max(1.0, m.max_modulus)
    d = m.to_dict()
    assert d["max_modulus"] == pytest.approx(m.max_modulus) and len(d["multipliers"]) == 8


@pytest.mark.parametrize("name,reason", [("quadruped_moon_pronk", "simultaneous"),
                                         ("quadruped_passive_bound", "massless legs")])
def test_stride_multipliers_say_why_they_are_undefined(name, reason):
    m = stride_multipliers(*_stride(name))
    assert m.multipliers is None and m.max_modulus is None and reason in m.reason
    assert m.to_dict()["multipliers"] is None


def test_a_grazing_event_is_reported_not_raised(monkeypatch):
    """summary.json must be written whatever the gait: a grazing event gives a reason."""
    import spacegaits_ocp.analysis.monodromy as mono

    def grazing(*_args):
        raise ValueError("the flow is tangent to the event surface (G f- = 0): no saltation matrix")

    monkeypatch.setattr(mono, "saltation_matrix", grazing)
    m = mono.stride_multipliers(*_stride("quadruped_earth_design"))
    assert m.multipliers is None and "tangent" in m.reason and "phase 0" in m.reason


def _check_against_rigid_map(name, results=RESULTS):
    model, scheme, phases, transitions, values = _stride(name, results)
    m = stride_multipliers(model, scheme, phases, transitions, values)
    apex = next(j for j, ph in enumerate(phases) if not ph.stance_legs)
    fd = linearise(OpenLoopRigidStride(model, phases, transitions, values, apex))
    assert fd.multipliers.size == m.multipliers.size + 2  # the apex section's and the clock's zeros
    for lam in m.multipliers:
        near = fd.multipliers[np.argmin(np.abs(fd.multipliers - lam))]
        assert abs(near - lam) <= 1e-3 * max(1.0, abs(lam)), (name, lam, near)
    _, unmatched = match_multipliers(m.multipliers, fd.multipliers)
    assert np.all(np.abs(unmatched) < 1e-3)
    return m


def test_multipliers_agree_with_the_linearised_rigid_stride_map():
    """From the NLP and from central differences of an event-located open-loop integration of the
    same model: within 1e-3 (relative above 1)."""
    _check_against_rigid_map("quadruped_earth_design")


@pytest.mark.slow
@pytest.mark.parametrize("name", DIFFERENTIABLE)
def test_multipliers_of_every_shipped_planar_gait_agree_with_the_rigid_map(name):
    _check_against_rigid_map(name)


def test_every_planar_solve_reports_its_multipliers(tmp_path):
    """summary.json["stability"] of a fresh solve: the multipliers of its stored stride, which the
    rigid stride map confirms."""
    name = "quadruped_earth_bound_fixed"
    _, summary = solve_and_write(local_problem(name), tmp_path / name, plots="none", progress=None)
    st = summary["stability"]
    m = _check_against_rigid_map(name, tmp_path)
    assert st["reason"] == "" and st["stable"] is False
    assert st["max_modulus"] == pytest.approx(m.max_modulus, rel=1e-9)
    np.testing.assert_allclose([complex(*z) for z in st["multipliers"]], m.multipliers, rtol=1e-9, atol=1e-12)
    assert st["moduli"] == sorted(st["moduli"], reverse=True)
