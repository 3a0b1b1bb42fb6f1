"""Hybrid zero dynamics of the compliant biped: Bezier virtual constraints in theta.

Virtual constraints (seed 000, section III; Westervelt, Grizzle et al.): the actuated
coordinates q_b = (q1, q2, q3, q4) follow Bezier polynomials of degree M in the
normalised phase ``s = (theta - theta+) / (theta- - theta+)``,

    q_b = h_d(theta) = sum_{k=0}^{M} a_k  M! / (k! (M-k)!)  s^k (1 - s)^(M-k),

with a (4, M+1) the coefficient matrix (column k = a_k) and theta = q5, the stance
leg's absolute angle, strictly increasing over a step from theta+ to theta-.

Impact invariance (by construction, :func:`build_biped_hzd`'s ``invariance``):

* position: q- = (a_M, theta-) is the pre-impact pose; the relabelled post-impact
  pose is q+ = R q- (R = :data:`~spacegaits_ocp.models.biped.RELABEL`), so
  a_0 = R_b a_M and theta+ = theta- - a_M[0] + a_M[1];
* velocity: on the constraint surface dq- = (h_d'(theta-), 1) theta_dot-, with
  h_d'(theta-) = M (a_M - a_{M-1}) / (theta- - theta+); the impact map is linear in
  dq-, dq+ = w theta_dot- with w (5,) from the model's ``impact``; dq+ lies on the
  surface iff h_d'(theta+) = w_b / w_5, i.e. a_1 = a_0 + (theta- - theta+) w_b / (M w_5).

The free coefficients are a_2 .. a_M (4 (M - 1) numbers, M >= 3) and theta- (with the
swing foot on the ground at q-, a constraint of the transcription).

Zero dynamics: with q = (h_d(theta), theta) the unactuated row of
``D qdd + C qd + G + K q = B u`` reads ``alpha1(theta) theta_ddot + ... = 0``.  Its
momentum form: sigma = D_5 . dq = alpha1(theta) theta_dot (the momentum conjugate to
the absolute angle q5, i.e. the angular momentum about the stance foot, clockwise
positive), and since the kinetic energy does not depend on q5, d sigma / dt = -G_5,
so along theta

    zeta = sigma^2 / 2,   d zeta / d theta = -alpha1(theta) G_5(theta),
    zeta(theta) = zeta+ - V_zero(theta),   V_zero(theta) = int_{theta+}^{theta} alpha1 G_5,

and through the impact sigma+ = delta_zero sigma-, delta_zero = alpha1(theta+) w_5 /
alpha1(theta-).  The restricted Poincare map is zeta- -> delta_zero^2 zeta- - V_zero(theta-):
its fixed point is exponentially stable iff 0 < delta_zero^2 < 1.

Every quantity is a CasADi Function of the coefficients, so the transcription and the
closed-loop simulation use the same equations; the equations of motion come only from
the model's ``residual`` and ``forward_dynamics`` Functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import casadi as ca
import numpy as np

from spacegaits_ocp.models.biped import BipedModel

#: Number of actuated coordinates (q1..q4) and of coordinates.
NB = 4
NQ = 5


@dataclass(frozen=True)
class BipedHZDModel:
    """The biped's virtual-constraint and zero-dynamics Functions for Bezier degree M.

    Inputs common to the Functions: ``a`` (4, M+1) Bezier coefficients [rad, m];
    ``theta_plus``, ``theta_minus`` theta just after / before impact [rad]; ``theta``
    [rad], ``theta_dot`` [rad/s], ``theta_ddot`` [rad/s^2]; ``p`` the model's parameter
    vector (k last).

    Attributes
    ----------
    degree : int
        M.
    virtual_constraint : casadi.Function
        ``(a, theta_plus, theta_minus, theta) -> (qb, dqb, ddqb)``: h_d and its first
        and second derivatives with respect to theta, each (4,).
    manifold : casadi.Function
        ``(a, theta_plus, theta_minus, theta, theta_dot, theta_ddot, p) -> (x, xdot, u,
        unactuated, alpha1, g5)``: the state (10,) and its derivative (10,) on the
        constraint surface, the inputs (4,) that the actuated rows of the equations of
        motion require, the unactuated row's residual [N m] (zero on the zero dynamics),
        alpha1 = D_5 . (h_d', 1) [kg m^2] and G_5, the gravity torque on q5 [N m].
    zero_dynamics : casadi.Function
        ``(a, theta_plus, theta_minus, theta, theta_dot, p) -> theta_ddot``: the
        unactuated row solved for theta_ddot.
    invariance : casadi.Function
        ``(a_free (4, M-1), theta_minus, p) -> (a (4, M+1), theta_plus, x_minus,
        x_plus, impulse, lifted_foot_velocity, delta_zero)``: the impact-invariant
        completion of the free coefficients a_2..a_M.  ``x_minus``, ``x_plus``,
        ``impulse`` and ``lifted_foot_velocity`` are per unit theta_dot- (all linear in
        it); ``delta_zero`` = sigma+ / sigma-.
    controller : casadi.Function
        ``(x, a, theta_plus, theta_minus, gains (2,), p) -> (u, y, dy)``: input-output
        linearising feedback that makes the outputs y = q_b - h_d(q5) obey
        ``ddy = -kp y - kd dy`` with gains = (kp [1/s^2], kd [1/s]); y, dy (4,).
    closed_loop : casadi.Function
        ``(x, a, theta_plus, theta_minus, gains, p) -> (xdot, u)``: the stance dynamics
        (the model's ``forward_dynamics``) under that feedback.
    surface : casadi.Function
        ``(a, theta_plus, theta_minus, theta, theta_dot, p) -> (x, xdot, u)``: the state (10,),
        its derivative (10,) and the inputs (4,) on the zero dynamics (``manifold`` at the
        ``zero_dynamics``' theta_ddot), for sampling a solved step.
    """

    degree: int
    virtual_constraint: ca.Function
    manifold: ca.Function
    zero_dynamics: ca.Function
    invariance: ca.Function
    controller: ca.Function
    closed_loop: ca.Function
    surface: ca.Function = None


def bezier_basis_matrix(degree: int, s: np.ndarray) -> np.ndarray:
    """(len(s), M+1) Bernstein basis values b_k(s) = C(M, k) s^k (1 - s)^(M - k)."""
    s = np.atleast_1d(np.asarray(s, float))
    k = np.arange(degree + 1)
    binom = np.array([comb(degree, int(i)) for i in k], float)
    return binom * s[:, None] ** k * (1.0 - s[:, None]) ** (degree - k)


def bezier_derivative_matrices(degree: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(len(s), M+1) matrices B, B', B'' of the Bernstein basis and its first and second
    derivatives in s, so that h_d(s) = a B^T, d h_d / ds = a B'^T, d^2 h_d / ds^2 = a B''^T
    (a (4, M+1)); d b_k^M / ds = M (b_{k-1}^{M-1} - b_k^{M-1}) (with b_{-1} = b_M^{M-1} = 0)."""

    def lowered(B_low: np.ndarray, m: int) -> np.ndarray:
        # the derivative of degree-m Bernstein polynomials from the degree m-1 basis B_low
        D = np.zeros((B_low.shape[0], m + 1))
        D[:, 1:] += m * B_low
        D[:, :-1] -= m * B_low
        return D

    M = degree
    B = bezier_basis_matrix(M, s)
    dB = lowered(bezier_basis_matrix(M - 1, s), M)
    ddB = lowered(lowered(bezier_basis_matrix(M - 2, s), M - 1), M)
    return B, dB, ddB


def bezier_values(a: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(4, len(s)) Bezier polynomial values of coefficients a (4, M+1) at s in [0, 1]."""
    a = np.asarray(a, float)
    return a @ bezier_basis_matrix(a.shape[1] - 1, s).T


def fit_bezier(s: np.ndarray, values: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares Bezier coefficients (rows, M+1) of samples ``values`` (rows, n) at s (n,)."""
    B = bezier_basis_matrix(degree, s)
    coef, *_ = np.linalg.lstsq(B, np.asarray(values, float).T, rcond=None)
    return coef.T


def fit_bezier_clamped(s: np.ndarray, values: np.ndarray, degree: int, slope0: np.ndarray,
                       slope1: np.ndarray) -> np.ndarray:
    """Bezier coefficients (rows, M+1) through the end values of ``values`` (rows, n) with end
    slopes d values / ds = ``slope0``, ``slope1`` (rows,); the inner coefficients a_2..a_{M-2}
    by least squares (M >= 3)."""
    values = np.asarray(values, float)
    M = degree
    a = np.zeros((values.shape[0], M + 1))
    a[:, 0], a[:, M] = values[:, 0], values[:, -1]
    a[:, 1] = a[:, 0] + np.asarray(slope0) / M
    a[:, M - 1] = a[:, M] - np.asarray(slope1) / M
    if M > 3:
        B = bezier_basis_matrix(M, s)
        fixed = [0, 1, M - 1, M]
        inner = list(range(2, M - 1))
        rhs = values.T - B[:, fixed] @ a[:, fixed].T
        coef, *_ = np.linalg.lstsq(B[:, inner], rhs, rcond=None)
        a[:, inner] = coef.T
    return a


def build_biped_hzd(model: BipedModel, degree: int = 4) -> BipedHZDModel:
    """Build the HZD Functions of ``model`` for Bezier degree ``degree`` (M >= 3).

    Parameters
    ----------
    model : BipedModel
        Its ``stance.residual``, ``forward_dynamics`` and ``impact`` Functions are used.
    degree : int
        M; the velocity invariance needs a_{M-1} free, hence M >= 3.
    """
    if degree < 3:
        raise ValueError("impact invariance by construction needs Bezier degree M >= 3")
    M = degree
    a = ca.SX.sym("a", NB, M + 1)
    th_p = ca.SX.sym("theta_plus")
    th_m = ca.SX.sym("theta_minus")
    th = ca.SX.sym("theta")
    thd = ca.SX.sym("theta_dot")
    thdd = ca.SX.sym("theta_ddot")
    npar = model.stance.residual.size1_in(3)
    p = ca.SX.sym("p", npar)

    # Bezier polynomial and its derivatives in theta.
    s_sym = ca.SX.sym("s")
    hs = sum(a[:, k] * comb(M, k) * s_sym**k * (1 - s_sym) ** (M - k) for k in range(M + 1))
    dhs = ca.jacobian(hs, s_sym)
    ddhs = ca.jacobian(dhs, s_sym)
    span = th_m - th_p
    s_of = (th - th_p) / span
    qb = ca.substitute(hs, s_sym, s_of)
    dqb = ca.substitute(dhs, s_sym, s_of) / span
    ddqb = ca.substitute(ddhs, s_sym, s_of) / span**2
    vc_in = [a, th_p, th_m, th]
    vc_names = ["a", "theta_plus", "theta_minus", "theta"]
    virtual_constraint = ca.Function("biped_hzd_virtual_constraint", vc_in, [qb, dqb, ddqb],
                                     vc_names, ["qb", "dqb", "ddqb"])

    # The state on the surface and the equations of motion there.
    q = ca.vertcat(qb, th)
    dq = ca.vertcat(dqb * thd, thd)
    ddq = ca.vertcat(ddqb * thd**2 + dqb * thdd, thdd)
    x = ca.vertcat(q, dq)
    xdot = ca.vertcat(dq, ddq)
    res = model.stance.residual(x, xdot, ca.SX.zeros(NB), p)
    # residual rows 5..9: D ddq + C dq + G + K q - B u with u = 0; B = [I4; 0].
    u = res[NQ:NQ + NB]
    unact = res[NQ + NB]
    alpha1 = ca.jacobian(unact, thdd)
    g5 = ca.substitute(ca.substitute(unact, thdd, 0), thd, 0)
    man_in = vc_in + [thd, thdd, p]
    man_names = vc_names + ["theta_dot", "theta_ddot", "p"]
    manifold = ca.Function("biped_hzd_manifold", man_in, [x, xdot, u, unact, alpha1, g5], man_names,
                           ["x", "xdot", "u", "unactuated", "alpha1", "g5"], {"cse": True})
    unact0 = ca.substitute(unact, thdd, 0)
    zero_dynamics = ca.Function("biped_hzd_zero_dynamics", vc_in + [thd, p], [-unact0 / alpha1],
                                vc_names + ["theta_dot", "p"], ["theta_ddot"], {"cse": True})
    x_zd, xdot_zd, u_zd, *_ = manifold(a, th_p, th_m, th, thd, zero_dynamics(a, th_p, th_m, th, thd, p), p)
    surface = ca.Function("biped_hzd_surface", vc_in + [thd, p], [x_zd, xdot_zd, u_zd],
                          vc_names + ["theta_dot", "p"], ["x", "xdot", "u"], {"cse": True})

    # Impact-invariant completion of a_2..a_M.
    a_free = ca.SX.sym("a_free", NB, M - 1)
    aM, aM1 = a_free[:, -1], a_free[:, -2]
    delta = aM[0] - aM[1]  # theta- - theta+
    theta_plus = th_m - delta
    q_minus = ca.vertcat(aM, th_m)
    dq_minus = ca.vertcat(M * (aM - aM1) / delta, 1)
    x_minus = ca.vertcat(q_minus, dq_minus)
    x_plus, impulse, lifted = model.impact(x_minus, p)
    w = x_plus[NQ:]
    a0 = x_plus[:NB]
    a1 = a0 + delta / M * w[:NB] / w[NB]
    a_full = ca.horzcat(a0, a1, a_free)
    alpha_plus = manifold(a_full, theta_plus, th_m, theta_plus, 1, 0, p)[4]
    alpha_minus = manifold(a_full, theta_plus, th_m, th_m, 1, 0, p)[4]
    delta_zero = alpha_plus * w[NB] / alpha_minus
    invariance = ca.Function(
        "biped_hzd_invariance", [a_free, th_m, p],
        [a_full, theta_plus, x_minus, x_plus, impulse, lifted, delta_zero],
        ["a_free", "theta_minus", "p"],
        ["a", "theta_plus", "x_minus", "x_plus", "impulse", "lifted_foot_velocity", "delta_zero"],
        {"cse": True})

    # Input-output linearising feedback.
    xs = ca.SX.sym("x", 2 * NQ)
    gains = ca.SX.sym("gains", 2)
    us = ca.SX.sym("u", NB)
    qs, dqs = xs[:NQ], xs[NQ:]
    hq, dhq, ddhq = virtual_constraint(a, th_p, th_m, qs[4])
    y = qs[:NB] - hq
    dy = dqs[:NB] - dhq * dqs[4]
    ddq_u = model.forward_dynamics(qs, dqs, us, p)
    ddy = ddq_u[:NB] - dhq * ddq_u[4] - ddhq * dqs[4] ** 2
    Lf = ca.substitute(ddy, us, ca.DM.zeros(NB))
    LgLf = ca.jacobian(ddy, us)
    u_fb = ca.solve(LgLf, -gains[0] * y - gains[1] * dy - Lf)
    controller = ca.Function("biped_hzd_controller", [xs, a, th_p, th_m, gains, p], [u_fb, y, dy],
                             ["x", "a", "theta_plus", "theta_minus", "gains", "p"], ["u", "y", "dy"],
                             {"cse": True})
    xdot_cl = ca.vertcat(dqs, model.forward_dynamics(qs, dqs, u_fb, p))
    closed_loop = ca.Function("biped_hzd_closed_loop", [xs, a, th_p, th_m, gains, p], [xdot_cl, u_fb],
                              ["x", "a", "theta_plus", "theta_minus", "gains", "p"], ["xdot", "u"],
                              {"cse": True})
    return BipedHZDModel(degree=M, virtual_constraint=virtual_constraint, manifold=manifold,
                         zero_dynamics=zero_dynamics, invariance=invariance, controller=controller,
                         closed_loop=closed_loop, surface=surface)


def build_affine_dynamics(model: BipedModel) -> ca.Function:
    """``affine_dynamics(q, dq, p) -> (f0 (5,), B (5, 4))`` with ddq = f0 + B u: the model's
    ``forward_dynamics`` split into its drift and input matrix (it is affine in u)."""
    q, dq = ca.SX.sym("q", NQ), ca.SX.sym("dq", NQ)
    u = ca.SX.sym("u", NB)
    p = ca.SX.sym("p", model.forward_dynamics.size1_in(3))
    ddq = model.forward_dynamics(q, dq, u, p)
    return ca.Function("biped_affine_dynamics", [q, dq, p],
                       [ca.substitute(ddq, u, ca.DM.zeros(NB)), ca.jacobian(ddq, u)],
                       ["q", "dq", "p"], ["f0", "B"], {"cse": True})
