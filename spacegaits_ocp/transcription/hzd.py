"""Periodic walking gait of the compliant biped by hybrid zero dynamics (seed 000's method).

Notation
--------
M          Bezier degree of the virtual constraints (``transcription.bezier_degree``, >= 3).
a          (4, M+1) Bezier coefficients of q_b = (q1..q4) in s; a_0, a_1 follow from
           a_2..a_M and theta- by impact invariance (:mod:`spacegaits_ocp.models.biped_hzd`).
theta      q5, the stance leg's absolute angle, strictly increasing from theta+ to theta-;
           Delta = theta- - theta+ = a_M[0] - a_M[1] [rad].
n          number of quadrature intervals along theta (``transcription.intervals``);
           the n + 1 Chebyshev-Lobatto nodes s_j = (1 - cos(pi j / n)) / 2, j = 0..n,
           theta_j = theta+ + s_j Delta (node 0 just after, node n just before impact).
S          (n+1, n+1) spectral integration matrix: int_0^{s_j} f ds = sum_k S[j, k] f(s_k),
           exact for polynomials of degree <= n, geometrically convergent for analytic f;
           W = S[n, :] are the Clenshaw-Curtis weights (all positive).
theta_dot_j, theta_ddot_j   (n+1,) rates along the orbit at the nodes [rad/s, rad/s^2].

Zero dynamics (closed form along theta up to the quadrature of V_zero):
sigma = alpha1(theta) theta_dot, zeta = sigma^2 / 2,
zeta(theta_j) = zeta(theta+) - V_zero(theta_j), V_zero(theta_j) = Delta sum_k S[j, k] alpha1 G_5 (theta_k);
impact: theta_dot_0 = w_5 theta_dot_n (dq+ = w theta_dot-, the model's impact map);
delta_zero = alpha1(theta+) w_5 / alpha1(theta-).  Time: dt = d theta / theta_dot, so
T = Delta sum_j W_j / theta_dot_j.  The costs integrate the model's energy integrand
(:func:`spacegaits_ocp.costs.energy_integrand`, the free collocation's) along theta,
dt = d theta / theta_dot: the node values of integrand / theta_dot are interpolated (local
Lagrange, degree LOCAL_DEGREE) to m = COST_POINTS_PER_INTERVAL n + 1 uniform points in s, where
the trapezoidal rule integrates them; |P| of J2 has kinks, so its error is O(m^-2).  J1's
smooth integrand is integrated by the Clenshaw-Curtis weights W of the nodes.  J2 enters through the slacks P = P+ - P- of
:func:`spacegaits_ocp.costs.absolute_power_integral_slack` on that grid.  The quadrature errors
are measured after each solve against an adaptive integration of the zero dynamics and a
dense Simpson rule of the costs (``checks`` of :mod:`spacegaits_ocp.solve_hzd`).

Decision vector, in order (block names):
``theta_minus`` (1,), ``k`` (1,) when the stiffness is free, ``bezier.free`` (4, M-1) =
a_2..a_M, ``zd.theta_dot`` (n+1,), ``zd.theta_ddot`` (n+1,), and for J2 / J3 the slacks
``single_support.power_pos`` / ``.power_neg`` (4, m) on the cost grid.

Constraints: the unactuated row of the equations of motion at every node (defines
theta_ddot_j); the integrated zero dynamics zeta_j = zeta_0 - V_j (j = 1..n); periodicity
through the impact theta_dot_0 = w_5 theta_dot_n (the rest of the state is periodic by
construction); delta_zero^2 in [margin, 1 - margin]; alpha1 > 0 and theta_dot >= THETA_DOT_MIN
at every node (theta strictly increasing) and Delta >= DELTA_MIN; swing foot on the ground
and moving down at theta-; impulse unilateral and in the friction cone; former stance foot
lifting off; speed window L / T and step-time bounds; at every node: stance GRF unilateral
and in the cone, swing-foot clearance (inner nodes, switchable), actuator limits, leg
deflection and torso angle bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.polynomial import chebyshev as cheb

from spacegaits_ocp.costs import (
    POWER_SPEED,
    CostExpressions,
    absolute_power_integral,
    absolute_power_integral_slack,
    energy_integrand,
)
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.biped import BipedModel, BipedParameters
from spacegaits_ocp.models.biped_hzd import (
    NB,
    BipedHZDModel,
    fit_bezier,
    fit_bezier_clamped,
)
from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.transcription.biped_gait import GuessShape
from spacegaits_ocp.transcription.nlp import NLP, NLPResult

#: Lower bound of theta_dot at the nodes [rad/s] (theta strictly increasing).
THETA_DOT_MIN = 1e-2
#: Smallest sweep of theta over a step [rad].
DELTA_MIN = 0.02
#: alpha1 = D_5 . (h', 1) must stay above this fraction of m l0^2 (regular zero dynamics).
ALPHA1_MIN_FRACTION = 1e-2
#: IPOPT objective scaling per cost (as the free collocation).
OBJECTIVE_SCALE = {"J1": 1.0, "J2": 10.0, "J3": 10.0}
TORQUE_SCALE = 50.0
#: Cost quadrature: uniform points in s per quadrature interval (trapezoidal rule).
COST_POINTS_PER_INTERVAL = 8
#: Degree of the local interpolation from the nodes to the cost grid.
LOCAL_DEGREE = 5


def local_interpolation_matrix(s_nodes: np.ndarray, s_eval: np.ndarray, degree: int) -> np.ndarray:
    """(len(s_eval), len(s_nodes)) sparse-row matrix of local Lagrange interpolation: each
    point from the ``degree + 1`` nearest consecutive nodes."""
    s_nodes = np.asarray(s_nodes, float)
    nn = s_nodes.size
    L = np.zeros((len(s_eval), nn))
    for i, x in enumerate(np.asarray(s_eval, float)):
        j = int(np.clip(np.searchsorted(s_nodes, x) - (degree + 1) // 2, 0, nn - degree - 1))
        idx = np.arange(j, j + degree + 1)
        for a in idx:
            others = idx[idx != a]
            L[i, a] = np.prod((x - s_nodes[others]) / (s_nodes[a] - s_nodes[others]))
    return L


def chebyshev_lobatto(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes s (n+1,) on [0, 1] and the integration matrix S (n+1, n+1), see Notation."""
    j = np.arange(n + 1)
    x = -np.cos(np.pi * j / n)  # increasing on [-1, 1]
    V = cheb.chebvander(x, n)  # V[j, k] = T_k(x_j)
    I = np.zeros((n + 1, n + 1))
    for k in range(n + 1):
        c = np.zeros(n + 1)
        c[k] = 1.0
        I[:, k] = cheb.chebval(x, cheb.chebint(c, lbnd=-1.0))
    S = 0.5 * I @ np.linalg.inv(V)  # ds = dx / 2
    return 0.5 * (x + 1.0), S


@dataclass
class ThetaQuadrature:
    """The cost grid in the shape of a collocation grid, for the quadratures of :mod:`costs`.

    :func:`spacegaits_ocp.costs.absolute_power_integral` (and ``_slack``) read ``weights``
    (1, m), ``integrand_values`` (1 + nu, m; row 0 unused) and ``phase``; here the weights are
    those of the trapezoidal rule in theta [rad] and the values the energy integrand divided by
    theta_dot (per radian).
    """

    phase: Phase
    weights: ca.MX
    integrand_values: ca.MX


class BipedHZDOCP:
    """The biped's HZD gait NLP for one problem and cost.

    Parameters
    ----------
    problem : Problem
    model : BipedModel
    hzd : BipedHZDModel
        Built for the problem's ``transcription.bezier_degree``.
    cost : str, optional
        Overrides the problem's cost.
    """

    def __init__(self, problem: Problem, model: BipedModel, hzd: BipedHZDModel, cost: str | None = None):
        validate(problem)
        self.problem = problem
        self.model = model
        self.hzd = hzd
        self.params = BipedParameters(**problem["robot"])
        self.cost = cost or problem.cost
        self.M = hzd.degree
        self.n = problem["transcription"]["intervals"]
        self.s, self.S = chebyshev_lobatto(self.n)
        self.k_free = problem["stiffness"]["mode"] == "free"
        self.nlp = NLP()
        self._build()

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        pr, nlp, par = self.problem, self.nlp, self.params
        gait, act, st = pr["gait"], pr["actuators"], pr["stiffness"]
        n, M = self.n, self.M
        mu = par.friction
        weight = par.total_mass * par.gravity
        inertia = par.total_mass * par.leg_length**2
        defl = gait["leg_deflection_max"]

        th_m = nlp.variable("theta_minus", 1, DELTA_MIN / 2, np.pi / 2, 0.3)
        k = nlp.variable("k", 1, st["min"], st["max"], st["value"], scale=max(1e3, 0.1 * st["max"])) \
            if self.k_free else None
        lb_a = np.tile(np.array([-np.pi, -np.pi, -defl, -defl])[:, None], (1, M - 1))
        a_free = nlp.variable("bezier.free", (NB, M - 1), lb_a, -lb_a)
        thd = nlp.variable("zd.theta_dot", n + 1, THETA_DOT_MIN, np.inf, 1.0)
        thdd = nlp.variable("zd.theta_ddot", n + 1, -np.inf, np.inf, 0.0, scale=10.0)
        core_in = [th_m] + ([k] if self.k_free else []) + [a_free, thd, thdd]
        nodes = self._node_function(core_in)(*core_in)
        (a, th_p, w5, dz, _x_minus_pos, swing, swing_v, lam, lifted_y, unact, alpha1, g5, X, Fx, Fy, y_swing,
         U, integrand) = nodes
        self.a_sym, self.theta_plus_sym = a, th_p
        delta = th_m - th_p

        # Zero dynamics: the unactuated row defines theta_ddot; the integrated form links
        # theta_dot along theta; the impact closes the orbit.
        nlp.constraint("zd.unactuated", unact, 0, 0, scale=weight * par.leg_length)
        V = delta * ca.mtimes(ca.DM(self.S), (alpha1 * g5).T)  # (n+1, 1)
        sigma = alpha1.T * thd
        zeta_scale = inertia**2 * par.gravity / par.leg_length
        nlp.constraint("zd.energy", 0.5 * sigma[1:] ** 2 - 0.5 * sigma[0] ** 2 + V[1:], 0, 0,
                       scale=zeta_scale)
        nlp.constraint("zd.periodicity", thd[0] - w5 * thd[n], 0, 0)
        margin = pr["transcription"]["stability_margin"]
        nlp.constraint("stability.delta_zero_sq", dz**2, margin, 1 - margin)
        nlp.constraint("zd.alpha1_positive", alpha1, ALPHA1_MIN_FRACTION * inertia, np.inf, scale=inertia)
        nlp.constraint("theta.increasing", delta, DELTA_MIN, np.inf)

        # Impact.
        nlp.constraint("touchdown.height", swing[1], 0, 0)
        nlp.constraint("touchdown.velocity", swing_v[1], -np.inf, -gait["touchdown_velocity_min"])
        nlp.constraint("impulse.unilateral", lam[1], 0, np.inf)
        nlp.constraint("impulse.friction_cone", ca.vertcat(lam[0] - mu * lam[1], -lam[0] - mu * lam[1]),
                       -np.inf, 0)
        nlp.constraint("liftoff", lifted_y, gait["liftoff_velocity_min"], np.inf)

        # Time, speed.
        T = ca.sum2(delta * ca.DM(self.S[-1, :]).T / thd.T)
        L = swing[0]
        nlp.constraint("step_time", T, gait["step_time_min"], gait["step_time_max"])
        nlp.constraint("speed.min", L - gait["speed_min"] * T, 0, np.inf)
        nlp.constraint("speed.max", gait["speed_max"] * T - L, 0, np.inf)
        self.T_sym, self.step_length_sym = T, L

        # Path constraints at the nodes.
        N1 = n + 1
        nlp.constraint("grf.unilateral", Fy, 0, np.inf, scale=weight)
        nlp.constraint("grf.friction_cone", ca.vertcat(Fx - mu * Fy, -Fx - mu * Fy), -np.inf, 0, scale=weight)
        if gait["clearance"]:
            nlp.constraint("swing_foot.clearance", y_swing[:, 1:n], 0, np.inf)
        tau, force = act["torque_max"], act["force_max"]
        u_b = np.array([tau, tau, force, force])
        nlp.constraint("actuators", U, np.tile(-u_b, N1), np.tile(u_b, N1),
                       scale=np.array([TORQUE_SCALE, TORQUE_SCALE, weight, weight]))
        nlp.constraint("leg_deflection", X[2:4, :], -defl, defl)
        a_t = gait["torso_angle_max"]
        nlp.constraint("torso.angle", X[4, :] - X[0, :], -a_t, a_t)

        # Costs, integrated along theta (dt = d theta / theta_dot) by the trapezoidal rule on a
        # uniform grid of m points in s, the smooth integrand / theta_dot interpolated there from
        # the nodes (local Lagrange interpolation of degree LOCAL_DEGREE); |P| of J2 has kinks,
        # where a node quadrature would converge only like n^-2.  J1's integrand is smooth: the
        # nodes' Clenshaw-Curtis weights integrate it spectrally.
        m = COST_POINTS_PER_INTERVAL * n + 1
        Lm = local_interpolation_matrix(self.s, np.linspace(0.0, 1.0, m), LOCAL_DEGREE)  # (m, n+1)
        trap = np.full(m, 1.0 / (m - 1))
        trap[[0, -1]] *= 0.5
        per_theta = integrand / ca.repmat(thd.T, integrand.shape[0], 1)  # (1 + nu, n+1) per radian
        norm = 1.0 / (weight * L)
        J1 = norm * delta * ca.mtimes(per_theta[0, :], ca.DM(self.S[-1, :]))  # Clenshaw-Curtis
        dense = ThetaQuadrature(phase=self.model.stance, weights=delta * ca.DM(trap).T,
                                integrand_values=ca.vertcat(ca.DM.zeros(1, m),
                                                            ca.mtimes(per_theta[1:, :], ca.DM(Lm.T))))
        J2 = norm * absolute_power_integral(dense)
        gamma = pr[""]["gamma"]
        if self.cost == "J1":
            objective = J1
        else:
            J2_slack = norm * absolute_power_integral_slack(nlp, dense, power_scale=weight * POWER_SPEED)
            objective = J2_slack if self.cost == "J2" else gamma * J1 + J2_slack
        self.costs = CostExpressions(objective=objective, J1=J1, J2=J2, J3=gamma * J1 + J2)
        nlp.minimize(self.costs.objective)
        nlp.objective_scale = OBJECTIVE_SCALE[self.cost]
        self._eval = nlp.function("hzd_values", ca.vertcat(
            self.costs.J1, self.costs.J2, self.costs.J3, T, L, dz, th_p, ca.vec(a)))

    def _node_function(self, core_in: list) -> ca.Function:
        """Everything evaluated at the nodes and at the impact, as one SX Function of the
        decision blocks (so that the NLP's MX graph holds one call, expanded once)."""
        syms = [ca.SX.sym(f"w{i}", *v.shape) for i, v in enumerate(core_in)]
        if self.k_free:
            th_m, k, a_free, thd, thdd = syms
        else:
            th_m, a_free, thd, thdd = syms
            k = self.problem["stiffness"]["value"]
        par, hzd, n = self.params, self.hzd, self.n
        N1 = n + 1
        p = ca.vertcat(ca.DM(par.vector(0.0)[:-1]), k)
        inv = hzd.invariance(a_free=a_free, theta_minus=th_m, p=p)
        a, th_p = inv["a"], inv["theta_plus"]
        thetas = th_p + ca.DM(self.s).T * (th_m - th_p)  # (1, n+1)
        X, Xdot, U, unact, alpha1, g5 = hzd.manifold.map(N1)(a, th_p, th_m, thetas, thd.T, thdd.T, p)
        thd_m = thd[n]
        x_minus = inv["x_minus"] * ca.vertcat(ca.DM.ones(5), ca.repmat(thd_m, 5, 1))
        kin = self.model.kinematics(x=x_minus, p=p)
        P = ca.repmat(p, 1, N1)
        out = dict(zip(self.model.stance.outputs.name_out(), self.model.stance.outputs.map(N1)(X, Xdot, U, P)))
        integrand = energy_integrand(self.model.stance).map(N1)(X, Xdot, U, P)
        res = [a, th_p, inv["x_plus"][9], inv["delta_zero"], x_minus[:5], kin["swing_foot"],
               kin["swing_foot_velocity"], inv["impulse"] * thd_m, inv["lifted_foot_velocity"][1] * thd_m,
               unact, alpha1, g5, X, out["grf"][0, :], out["grf"][1, :], out["swing_foot"][1, :], U, integrand]
        return ca.Function("hzd_nodes", syms, res, {"cse": True})

    # ----------------------------------------------------------- numbers out
    def values(self, w: np.ndarray) -> dict:
        """Costs, T [s], L [m], delta_zero, theta+ [rad] and the coefficients a (4, M+1) of w."""
        v = np.array(self._eval(w)).ravel()
        return {"costs": {"J1": v[0], "J2": v[1], "J3": v[2]}, "step_time": v[3], "step_length": v[4],
                "delta_zero": v[5], "theta_plus": v[6],
                "a": v[7:].reshape((NB, self.M + 1), order="F")}

    def stiffness(self, res: NLPResult) -> float:
        return float(res.block("k")[0, 0]) if self.k_free else float(self.problem["stiffness"]["value"])

    # ------------------------------------------------------- initial guesses
    def default_shape(self) -> GuessShape:
        g, st = self.problem["gait"], self.problem["stiffness"]
        T = float(np.clip(0.45, g["step_time_min"], g["step_time_max"]))
        return GuessShape(step_time=T, speed=0.5 * (g["speed_min"] + g["speed_max"]), stiffness=st["value"])

    def random_shape(self, rng: np.random.Generator) -> GuessShape:
        g, st = self.problem["gait"], self.problem["stiffness"]
        T = float(np.clip(rng.uniform(0.4, 1.0), g["step_time_min"], g["step_time_max"]))
        if self.k_free:
            lo, hi = max(st["min"], 100.0), max(st["max"], 100.0)
            k = float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if hi > lo else lo
        else:
            k = st["value"]
        return GuessShape(step_time=T, speed=float(rng.uniform(g["speed_min"], g["speed_max"])), stiffness=k,
                        swing_retraction=float(rng.uniform(0.01, 0.12)),
                        stance_compression=float(rng.uniform(0.0, 0.06)),
                        torso_lean=float(rng.uniform(-0.15, 0.15)))

    def guess_from_shape(self, shape: GuessShape) -> np.ndarray:
        """Decision vector of a symmetric analytic gait (legs swap angles over the step)."""
        l0 = self.params.leg_length
        L = shape.speed * shape.step_time
        alpha = float(np.arcsin(min(0.95, L / (2 * l0))))
        s = np.linspace(0.0, 1.0, 41)
        theta = -alpha + 2 * alpha * s
        bump = np.sin(np.pi * s)
        qb = np.vstack([theta - shape.torso_lean, -theta - shape.torso_lean,
                        -shape.stance_compression * bump, -shape.swing_retraction * bump])
        a = fit_bezier(s, qb, self.M)
        return self._vector(alpha, shape.stiffness, a[:, 2:], np.full(self.n + 1, 2 * alpha / shape.step_time),
                            np.zeros(self.n + 1))

    def guess_from_trajectory(self, theta: np.ndarray, qb: np.ndarray, theta_dot: np.ndarray,
                              stiffness: float) -> np.ndarray:
        """Decision vector fitted to a sampled step (e.g. a free-collocation optimum):
        theta (m,) increasing [rad], qb (4, m), theta_dot (m,) [rad/s].  The fit keeps the
        end poses and end slopes (so that the invariance completion reproduces a_0, a_1 of a
        periodic step) and fits the inner coefficients by least squares."""
        span = theta[-1] - theta[0]
        s = (theta - theta[0]) / span
        slope0 = (qb[:, 1] - qb[:, 0]) / (s[1] - s[0])
        slope1 = (qb[:, -1] - qb[:, -2]) / (s[-1] - s[-2])
        a = fit_bezier_clamped(s, qb, self.M, slope0, slope1)
        thd = np.interp(self.s, s, theta_dot)
        return self._vector(float(theta[-1]), stiffness, a[:, 2:], thd, np.zeros(self.n + 1))

    def _vector(self, theta_minus, k, a_free, theta_dot, theta_ddot) -> np.ndarray:
        st = self.problem["stiffness"]
        vals = {"theta_minus": theta_minus, "bezier.free": a_free,
                "zd.theta_dot": np.maximum(theta_dot, 2 * THETA_DOT_MIN), "zd.theta_ddot": theta_ddot}
        if self.k_free:
            vals["k"] = float(np.clip(k, st["min"], st["max"]))
        return self.nlp.vector(vals)


def validate(problem: Problem) -> None:
    """Problem settings the HZD transcription cannot honour raise :class:`InputError`."""
    src = str(problem.path or "<problem>")
    M = problem["transcription"]["bezier_degree"]
    if M < 3:
        raise InputError(src, "transcription.bezier_degree", M,
                         "an integer >= 3 for method 'hzd' (impact invariance fixes a_0 and a_1 from "
                         "a_{M-1} and a_M)")
    if not problem["gait"]["theta_increasing"]:
        raise InputError(src, "gait.theta_increasing", False,
                         "true for method 'hzd' (theta is the phase variable of the virtual constraints)")
    if problem["transcription"]["intervals"] < 8:
        raise InputError(src, "transcription.intervals", problem["transcription"]["intervals"],
                         ">= 8 for method 'hzd' (Chebyshev-Lobatto quadrature intervals along theta)")
