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
B, B', B''  (n+1, M+1) Bernstein basis and its s-derivatives at the nodes
           (:func:`~spacegaits_ocp.models.biped_hzd.bezier_derivative_matrices`): the
           surface at node j is q_b = a B_j^T, h_d' = a B'_j^T / Delta, h_d'' = a B''_j^T / Delta^2
           (linear in a), q = (q_b, theta_j), dq = (h_d', 1) theta_dot_j,
           ddq = (h_d'' theta_dot_j^2 + h_d' theta_ddot_j, theta_ddot_j).

Kernels (:func:`hzd_kernels`): the impact kernel (the impact-invariant completion of a_2..a_M
and theta-, the pre-impact kinematics and the impact map per unit theta_dot-) is called
once; the node kernel (q, dq, ddq, k) -> inputs u, unactuated residual, D_5, G_5, GRF, swing
foot height, energy integrand is mapped over the n + 1 nodes; alpha1 = D_5 . (h_d', 1).  With
``solver.compile = "auto"`` both are C libraries compiled once and cached on disk and the
NLP stays an MX graph over them; otherwise SX Functions and the NLP is expanded to SX.

Zero dynamics (closed form along theta up to the quadrature of V_zero):
sigma = alpha1(theta) theta_dot, zeta = sigma^2 / 2,
zeta(theta_j) = zeta(theta+) - V_zero(theta_j), V_zero(theta_j) = Delta sum_k S[j, k] alpha1 G_5 (theta_k);
impact: theta_dot_0 = w_5 theta_dot_n (dq+ = w theta_dot-, the model's impact map);
delta_zero = alpha1(theta+) w_5 / alpha1(theta-).  Time: dt = d theta / theta_dot, so
T = Delta sum_j W_j / theta_dot_j.  The costs integrate the model's energy integrand
(:func:`spacegaits_ocp.transcription.costs.energy_integrand`, the free collocation's) along theta,
dt = d theta / theta_dot: the node values of integrand / theta_dot are interpolated (local
Lagrange, degree LOCAL_DEGREE) to m = COST_POINTS_PER_INTERVAL n + 1 uniform points in s, where
the trapezoidal rule integrates them; |P| of J2 has kinks, so its error is O(m^-2).  J1's
smooth integrand is integrated by the Clenshaw-Curtis weights W of the nodes.  J2 enters
through the normalised node powers Pn = Delta P / (m g L theta_dot) at the nodes (variables,
constrained to that expression; J2 = int_0^1 |Pn| ds) interpolated to the cost grid, where the
slacks Pn = P+ - P- of :func:`spacegaits_ocp.transcription.costs.absolute_power_integral_slack` and the
trapezoidal weights make the objective linear in the slacks.  The quadrature errors
are measured after each solve against an adaptive integration of the zero dynamics and a
dense Simpson rule of the costs (:mod:`spacegaits_ocp.solve.checks.hzd`).

Decision vector, in order (block names):
``theta_minus`` (1,), ``k`` (1,) (fixed by its bounds when the stiffness is fixed),
``bezier.free`` (4, M-1) = a_2..a_M, ``zd.theta_dot`` (n+1,), ``zd.theta_ddot`` (n+1,), and for
J2 / J3 ``zd.power`` (4, n+1) = Pn and the slacks ``single_support.power_pos`` / ``.power_neg``
(4, m) on the cost grid.

Constraints: the unactuated row of the equations of motion at every node (defines
theta_ddot_j); the integrated zero dynamics zeta_j = zeta_0 - V_j (j = 1..n); periodicity
through the impact theta_dot_0 = w_5 theta_dot_n (the rest of the state is periodic by
construction); delta_zero^2 in [margin, 1 - margin]; alpha1 > 0 and theta_dot >= THETA_DOT_MIN
at every node (theta strictly increasing) and Delta >= DELTA_MIN; swing foot on the ground
and moving down at theta-; impulse unilateral and in the friction cone; former stance foot
lifting off; speed window L / T and step-time bounds; at every node: stance GRF unilateral
and in the cone, swing-foot clearance (inner nodes, switchable), actuator limits, leg
deflection and torso angle bounds; for J2 / J3 the definitions of Pn and of the slacks
(``zd.power``, ``single_support.power_split``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.polynomial import chebyshev as cheb

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.biped import BipedModel, BipedParameters
from spacegaits_ocp.models.biped_hzd import (
    NB,
    NQ,
    BipedHZDModel,
    bezier_derivative_matrices,
    fit_bezier,
    fit_bezier_clamped,
)
from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.transcription.biped_common import (
    OBJECTIVE_SCALE,
    TORQUE_SCALE,
    GuessShape,
    declare_friction_keys,
    random_stiffness,
    robot_parameters,
)
from spacegaits_ocp.transcription.costs import (
    CostExpressions,
    absolute_power_integral,
    absolute_power_integral_slack,
    energy_integrand,
)
from spacegaits_ocp.transcription.kernels import compiled_kernel
from spacegaits_ocp.transcription.nlp import NLP, NLPResult

#: Lower bound of theta_dot at the nodes [rad/s] (theta strictly increasing).
THETA_DOT_MIN = 1e-2
#: Smallest sweep of theta over a step [rad].
DELTA_MIN = 0.02
#: alpha1 = D_5 . (h', 1) must stay above this fraction of m l0^2 (regular zero dynamics).
ALPHA1_MIN_FRACTION = 1e-2
#: Typical magnitude of the normalised actuator power norm Delta |P| / theta_dot (zd.power, the
#: slacks of J2; J2 is its integral over s in [0, 1]).
NORMALISED_POWER_SCALE = 0.1
#: Initial slacks of J2: the positive and negative parts of the guess's power plus this fraction
#: of NORMALISED_POWER_SCALE (inside their bounds, where IPOPT would push them anyway).
SLACK_MARGIN = 0.1
#: Cost quadrature: uniform points in s per quadrature interval (trapezoidal rule).
COST_POINTS_PER_INTERVAL = 8
#: Degree of the local interpolation from the nodes to the cost grid.
LOCAL_DEGREE = 5
#: Options of the kernels' SX Functions (forward derivatives through the Jacobian, as the
#: collocation's interval Functions).
KERNEL_OPTIONS = {"cse": True, "enable_forward": False, "der_options": {"enable_forward": False}}
#: Compiler flags of the impact kernel, evaluated once per NLP evaluation (measured: -O0 compiles
#: in 5 s instead of 53 s; its Hessian then takes 0.6 ms instead of 0.2 ms).  The node kernel,
#: mapped over the nodes, uses the default -O1 (:data:`~.kernels.FLAGS`, 18 s).
IMPACT_KERNEL_FLAGS = ("-O0", "-shared", "-fPIC")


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

    :func:`spacegaits_ocp.transcription.costs.absolute_power_integral` (and ``_slack``) read ``weights``
    (1, m), ``integrand_values`` (1 + nu, m; row 0 unused) and ``phase``; here the weights are
    those of the trapezoidal rule in theta [rad] and the values the energy integrand divided by
    theta_dot (per radian).
    """

    phase: Phase
    weights: ca.MX
    integrand_values: ca.MX


@dataclass(frozen=True)
class HZDKernels:
    """The two Functions every HZD NLP evaluates, for one robot and Bezier degree.

    Attributes
    ----------
    impact : casadi.Function
        ``(a_free (4, M-1), theta_minus, k) -> (a (4, M+1), theta_plus, w5, delta_zero,
        swing_foot (2,), swing_foot_velocity (2,), impulse (2,), lifted_foot_velocity_y)``: the
        impact-invariant completion (:attr:`BipedHZDModel.invariance`) and the pre-impact
        kinematics; the velocity, impulse and lift-off entries per unit theta_dot-.
    node : casadi.Function
        ``(q (5,), dq (5,), ddq (5,), k) -> (u (4,), unactuated, d5 (5,), g5, grf (2,),
        swing_foot_y, integrand (5,))`` at one point of the orbit, from the model's
        ``residual`` with u = 0 (rows 5..9 = D ddq + C dq + G + K q): the inputs u that the
        actuated rows require, the unactuated row's residual, its row D_5 of the mass matrix
        and G_5 (the row at dq = ddq = 0), the stance outputs and the energy integrand.  On
        the constraint surface (q, dq, ddq) = ((h_d, theta), (h_d', 1) theta_dot, ...) this
        is :attr:`BipedHZDModel.manifold` (alpha1 = D_5 . (h_d', 1)); the transcription forms
        the surface from the Bezier coefficients outside the kernel (linear in a).
    compiled : bool
        Both are ``external`` Functions of C libraries (:func:`~.kernels.compiled_kernel`).
    requested : bool
        Compilation was asked for (``compiled`` is False when no compiler was found).
    key : tuple
        :func:`kernel_key` of the model they were built for.
    seconds : float
        Code generation and compile time of this build [s] (0 when the libraries were cached).
    """

    impact: ca.Function
    node: ca.Function
    compiled: bool
    requested: bool
    key: tuple
    seconds: float = 0.0


def kernel_key(hzd: BipedHZDModel, params: BipedParameters) -> tuple:
    """What the kernels depend on besides the model's equations: Bezier degree and the robot's
    constants (k excepted)."""
    return (hzd.degree, tuple(float(v) for v in params.vector(0.0)[:-1]))


def hzd_kernels(model: BipedModel, hzd: BipedHZDModel, params: BipedParameters,
                compile: bool = False) -> HZDKernels:
    """The impact and node Functions of :class:`HZDKernels` as SX Functions, or compiled.

    The robot's constants are folded in; the stiffness k stays an input (one library serves
    every k, fixed or free).  The SX Functions take milliseconds to build; compiled, their
    libraries are keyed by the SHA-1 of the serialized SX Function
    (:func:`~spacegaits_ocp.transcription.kernels.compiled_kernel`), so that a changed model
    or robot compiles anew and an unchanged one only loads.
    """
    M = hzd.degree
    k = ca.SX.sym("k")
    p = ca.vertcat(ca.DM(params.vector(0.0)[:-1]), k)
    a_free = ca.SX.sym("a_free", NB, M - 1)
    th_m = ca.SX.sym("theta_minus")
    inv = hzd.invariance(a_free=a_free, theta_minus=th_m, p=p)
    kin = model.kinematics(x=inv["x_minus"], p=p)  # x- per unit theta_dot-
    impact = ca.Function(
        "biped_hzd_impact_kernel", [a_free, th_m, k],
        [inv["a"], inv["theta_plus"], inv["x_plus"][9], inv["delta_zero"], kin["swing_foot"],
         kin["swing_foot_velocity"], inv["impulse"], inv["lifted_foot_velocity"][1]],
        ["a_free", "theta_minus", "k"],
        ["a", "theta_plus", "w5", "delta_zero", "swing_foot", "swing_foot_velocity", "impulse",
         "lifted_foot_velocity_y"], KERNEL_OPTIONS)
    q, dq, ddq = (ca.SX.sym(nm, NQ) for nm in ("q", "dq", "ddq"))
    x, xdot = ca.vertcat(q, dq), ca.vertcat(dq, ddq)
    res = model.stance.residual(x, xdot, ca.SX.zeros(NB), p)
    # residual rows 5..9: D ddq + C dq + G + K q - B u with u = 0, B = [I4; 0]
    u, unact = res[NQ:NQ + NB], res[NQ + NB]
    d5 = ca.jacobian(unact, ddq).T  # (5, 1)
    g5 = model.stance.residual(x, ca.vertcat(ca.SX.zeros(NQ), ca.SX.zeros(NQ)), ca.SX.zeros(NB), p)[NQ + NB]
    g5 = ca.substitute(g5, dq, ca.SX.zeros(NQ))
    out = model.stance.outputs(x=x, xdot=xdot, u=u, p=p)
    integrand = energy_integrand(model.stance)(x, xdot, u, p)
    node = ca.Function(
        "biped_hzd_node_kernel", [q, dq, ddq, k],
        [u, unact, d5, g5, out["grf"], out["swing_foot"][1], integrand],
        ["q", "dq", "ddq", "k"],
        ["u", "unactuated", "d5", "g5", "grf", "swing_foot_y", "integrand"], KERNEL_OPTIONS)
    compiled, seconds = False, 0.0
    if compile:
        impact_c, info_i = compiled_kernel(impact, flags=IMPACT_KERNEL_FLAGS)
        node_c, info_n = compiled_kernel(node)
        if info_i.path is not None and info_n.path is not None:
            impact, node, compiled = impact_c, node_c, True
            seconds = info_i.seconds + info_n.seconds
    return HZDKernels(impact=impact, node=node, compiled=compiled, requested=compile,
                      key=kernel_key(hzd, params), seconds=seconds)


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
    compile : bool, optional
        Evaluate the impact and node kernels (:func:`hzd_kernels`) as C compiled once and
        cached on disk; default: the problem's ``solver.compile`` is ``"auto"``.
    kernels : HZDKernels, optional
        Kernels of an earlier OCP of the same model and Bezier degree (reused when they match
        ``compile`` and the robot parameters).
    """

    def __init__(self, problem: Problem, model: BipedModel, hzd: BipedHZDModel, cost: str | None = None,
                 compile: bool | None = None, kernels: HZDKernels | None = None):
        validate(problem)
        self.problem = problem
        self.model = model
        self.hzd = hzd
        self.params = robot_parameters(problem)
        if compile is None:
            compile = problem["solver"]["compile"] == "auto"
        if kernels is None or kernels.requested != compile or kernels.key != kernel_key(hzd, self.params):
            kernels = hzd_kernels(model, hzd, self.params, compile=compile)
        self.kernels = kernels
        #: Expand the NLP to SX for IPOPT: only without compiled kernels (an MX graph over
        #: C kernels evaluates fastest; over SX Functions the expanded graph does).
        self.expand = not kernels.compiled
        self.cost = cost or problem.cost
        self.M = hzd.degree
        self.n = problem["transcription"]["intervals"]
        self.s, self.S = chebyshev_lobatto(self.n)
        self.k_free = problem["design"]["k_mode"] == "free"
        self.nlp = NLP()
        #: Names of the IPOPT solvers built on :attr:`nlp` (by the solve driver's back end, :mod:`spacegaits_ocp.solve.backends.hzd`).
        self.solvers: set[str] = set()
        self._build()

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        pr, nlp, par = self.problem, self.nlp, self.params
        gait, act, ds = pr["gait"], pr["actuators"], pr["design"]
        n, M = self.n, self.M
        mu = par.friction
        weight = par.total_mass * par.gravity
        inertia = par.total_mass * par.leg_length**2
        defl = gait["leg_deflection_max"]

        th_m = nlp.variable("theta_minus", 1, DELTA_MIN / 2, np.pi / 2, 0.3)
        # k is a variable also when fixed (by its bounds; IPOPT then treats it as a parameter), so
        # that one NLP serves every fixed stiffness (:meth:`retarget`).
        k_lb, k_ub = (ds["k_min"], ds["k_max"]) if self.k_free else (ds["k"], ds["k"])
        k = nlp.variable("k", 1, k_lb, k_ub, ds["k"], scale=max(1e3, 0.1 * ds["k_max"]))
        lb_a = np.tile(np.array([-np.pi, -np.pi, -defl, -defl])[:, None], (1, M - 1))
        a_free = nlp.variable("bezier.free", (NB, M - 1), lb_a, -lb_a)
        thd = nlp.variable("zd.theta_dot", n + 1, THETA_DOT_MIN, np.inf, 1.0)
        thdd = nlp.variable("zd.theta_ddot", n + 1, -np.inf, np.inf, 0.0, scale=10.0)
        (a, th_p, w5, dz, swing, swing_v, lam, lifted_y, unact, alpha1, g5, X, Fx, Fy, y_swing, U,
         integrand) = self._node_values(th_m, k, a_free, thd, thdd)
        core = [th_m, k, a_free, thd, thdd]  # the blocks declared so far
        self._core_blocks = ["theta_minus", "k", "bezier.free", "zd.theta_dot", "zd.theta_ddot"]
        self.a_sym, self.theta_plus_sym = a, th_p
        delta = th_m - th_p

        # Zero dynamics: the unactuated row defines theta_ddot; the integrated form links
        # theta_dot along theta; the impact closes the orbit.
        nlp.constraint("zd.unactuated", unact, 0, 0, scale=weight * par.leg_length)
        V = delta * ca.mtimes(ca.sparsify(ca.DM(self.S)), (alpha1 * g5).T)  # (n+1, 1)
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
        mm = gait["mu_margin"] * mu
        nlp.constraint("impulse.friction_cone", ca.vertcat(lam[0] - mm * lam[1], -lam[0] - mm * lam[1]),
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
        nlp.constraint("grf.unilateral", Fy, gait["normal_force_min"] * weight, np.inf, scale=weight)
        nlp.constraint("grf.friction_cone", ca.vertcat(Fx - mm * Fy, -Fx - mm * Fy), -np.inf, 0, scale=weight)
        if gait["clearance"]:
            nlp.constraint("swing_foot.clearance", y_swing[:, 1:n], 0, np.inf)
        tau, force = act["torque_max"], act["force_max"]
        u_b = act["use_max"] * np.array([tau, tau, force, force])
        nlp.constraint("actuators", U, np.tile(-u_b, N1), np.tile(u_b, N1),
                       scale=np.array([TORQUE_SCALE, TORQUE_SCALE, weight, weight]))
        nlp.constraint("leg_deflection", X[2:4, :], -defl, defl)
        a_t = gait["torso_angle_max"]
        nlp.constraint("torso.angle", X[4, :] - X[0, :], -a_t, a_t)
        self._declare_keys(T, Fy, lam, N1)

        # Costs, integrated along theta (dt = d theta / theta_dot) by the trapezoidal rule on a
        # uniform grid of m points in s, the smooth integrand / theta_dot interpolated there from
        # the nodes (local Lagrange interpolation of degree LOCAL_DEGREE); |P| of J2 has kinks,
        # where a node quadrature would converge only like n^-2.  J1's integrand is smooth: the
        # nodes' Clenshaw-Curtis weights integrate it spectrally.
        m = COST_POINTS_PER_INTERVAL * n + 1
        Lm = local_interpolation_matrix(self.s, np.linspace(0.0, 1.0, m), LOCAL_DEGREE)  # (m, n+1)
        self._Lm = Lm
        trap = np.full(m, 1.0 / (m - 1))
        trap[[0, -1]] *= 0.5
        per_theta = integrand / ca.repmat(thd.T, integrand.shape[0], 1)  # (1 + nu, n+1) per radian
        norm = 1.0 / (weight * L)
        J1 = norm * delta * ca.mtimes(per_theta[0, :], ca.DM(self.S[-1, :]))  # Clenshaw-Curtis
        Lm_T = ca.sparsify(ca.DM(Lm.T))

        def on_grid(node_power, weights):
            return ThetaQuadrature(phase=self.model.stance, weights=weights,
                                   integrand_values=ca.vertcat(ca.DM.zeros(1, m), ca.mtimes(node_power, Lm_T)))

        J2 = norm * absolute_power_integral(on_grid(per_theta[1:, :], delta * ca.DM(trap).T))
        gamma = pr[""]["gamma"]
        if self.cost == "J1":
            objective = J1
        else:
            # The normalised node powers as variables, zd.power = norm Delta P / theta_dot (J2 =
            # int_0^1 |zd.power| ds): each slack row then depends on LOCAL_DEGREE + 1 of them
            # instead of on every coefficient and its nodes' rates, and the objective is linear
            # in the slacks (IPOPT's constraint Jacobian 27k -> 11k, Hessian 10.6k -> 1k nonzeros).
            Pn = nlp.variable("zd.power", (NB, N1), scale=NORMALISED_POWER_SCALE)
            nlp.constraint("zd.power", norm * delta * per_theta[1:, :] - Pn, 0, 0, scale=NORMALISED_POWER_SCALE)
            self._node_power = ca.Function("hzd_node_power", core, [norm * delta * per_theta[1:, :]])
            J2_slack = absolute_power_integral_slack(nlp, on_grid(Pn, ca.DM(trap).T),
                                                     power_scale=NORMALISED_POWER_SCALE)
            objective = J2_slack if self.cost == "J2" else gamma * J1 + J2_slack
        self.costs = CostExpressions(objective=objective, J1=J1, J2=J2, J3=gamma * J1 + J2)
        nlp.minimize(self.costs.objective)
        nlp.objective_scale = OBJECTIVE_SCALE[self.cost]
        self._eval = nlp.function("hzd_values", ca.vertcat(
            self.costs.J1, self.costs.J2, self.costs.J3, T, L, dz, th_p, ca.vec(a)))

    def _node_values(self, th_m, k, a_free, thd, thdd) -> tuple:
        """Everything evaluated at the impact and at the nodes: the impact kernel, then the
        constraint surface at the nodes (linear in a for the fixed s_j) and the node kernel
        mapped over them (:func:`hzd_kernels`)."""
        K, n = self.kernels, self.n
        N1 = n + 1
        a, th_p, w5, dz, swing, swing_v, impulse, lifted_y = K.impact(a_free, th_m, k)
        thd_m = thd[n]
        delta = th_m - th_p
        B, dB, ddB = (ca.sparsify(ca.DM(m.T)) for m in bezier_derivative_matrices(self.M, self.s))
        qb = ca.mtimes(a, B)  # (4, n+1)
        dqb = ca.mtimes(a, dB) / delta  # d h_d / d theta
        ddqb = ca.mtimes(a, ddB) / delta**2
        thetas = th_p + ca.DM(self.s).T * delta  # (1, n+1)
        th_r, thdd_r = thd.T, thdd.T
        q = ca.vertcat(qb, thetas)
        dq = ca.vertcat(dqb * ca.repmat(th_r, NB, 1), th_r)
        ddq = ca.vertcat(ddqb * ca.repmat(th_r**2, NB, 1) + dqb * ca.repmat(thdd_r, NB, 1), thdd_r)
        # k is shared by every node (its sensitivities are summed).
        node_map = K.node.map(f"{K.node.name()}_map", "serial", N1, [3], [])
        U, unact, d5, g5, grf, y_swing, integrand = node_map(q, dq, ddq, k)
        alpha1 = ca.sum1(d5 * ca.vertcat(dqb, ca.DM.ones(1, N1)))  # D_5 . (h_d', 1)
        X = ca.vertcat(q, dq)
        return (a, th_p, w5, dz, swing, swing_v * thd_m, impulse * thd_m, lifted_y * thd_m, unact, alpha1, g5,
                X, grf[0, :], grf[1, :], y_swing, U, integrand)

    def _declare_keys(self, T, Fy, impulse, nodes: int) -> None:
        """Which problem-file values move which bounds and constraints (the multipliers in the
        file's terms, :meth:`~spacegaits_ocp.transcription.nlp.NLP.sensitivities`)."""
        nlp = self.nlp
        torque = np.tile([1.0, 1.0, 0.0, 0.0], nodes)
        force = np.tile([0.0, 0.0, 1.0, 1.0], nodes)
        act, par = self.problem["actuators"], self.params
        use = act["use_max"]
        nlp.key_bound("actuators.torque_max", "actuators", -use * torque, use * torque, "N m")
        nlp.key_bound("actuators.force_max", "actuators", -use * force, use * force, "N")
        limits = act["torque_max"] * torque + act["force_max"] * force
        nlp.key_bound("actuators.use_max", "actuators", -limits, limits, "-")
        nlp.key_bound("gait.normal_force_min", "grf.unilateral", par.total_mass * par.gravity, 0.0, "-")
        nlp.key_bound("gait.leg_deflection_max", "leg_deflection", -1.0, 1.0, "m")
        nlp.key_bound("gait.torso_angle_max", "torso.angle", -1.0, 1.0, "rad")
        nlp.key_bound("gait.step_time_min", "step_time", 1.0, 0.0, "s")
        nlp.key_bound("gait.step_time_max", "step_time", 0.0, 1.0, "s")
        nlp.key_bound("transcription.stability_margin", "stability.delta_zero_sq", 1.0, -1.0, "-")
        nlp.key_bound("gait.liftoff_velocity_min", "liftoff", 1.0, 0.0, "m/s")
        nlp.key_bound("gait.touchdown_velocity_min", "touchdown.velocity", 0.0, -1.0, "m/s")
        if self.k_free:
            nlp.key_bound("design.k_min", "k", 1.0, 0.0, "N/m")
            nlp.key_bound("design.k_max", "k", 0.0, 1.0, "N/m")
        nlp.key_expression("gait.speed_min", "speed.min", -T, "m/s")
        nlp.key_expression("gait.speed_max", "speed.max", T, "m/s")
        declare_friction_keys(nlp, Fy, impulse, par.friction, self.problem["gait"]["mu_margin"])

    # ----------------------------------------------------------- numbers out
    def values(self, w: np.ndarray) -> dict:
        """Costs, T [s], L [m], delta_zero, theta+ [rad] and the coefficients a (4, M+1) of w."""
        v = np.array(self._eval(w)).ravel()
        return {"costs": {"J1": v[0], "J2": v[1], "J3": v[2]}, "step_time": v[3], "step_length": v[4],
                "delta_zero": v[5], "theta_plus": v[6],
                "a": v[7:].reshape((NB, self.M + 1), order="F")}

    def stiffness(self, res: NLPResult) -> float:
        """k of a result [N/m] (the problem's value itself when fixed)."""
        return float(res.block("k")[0, 0]) if self.k_free else float(self.problem["design"]["k"])

    def retarget(self, problem: Problem) -> bool:
        """Make this NLP the one of ``problem`` when the two differ only in a fixed stiffness
        (``design.k``), the name and the description: the bounds of ``k`` move, the NLP
        and its solvers stay.  Returns False (and changes nothing) otherwise."""
        def rest(pr):
            v = {t: dict(kv) for t, kv in pr.values.items()}
            v[""].pop("name", None), v[""].pop("description", None), v["design"].pop("k")
            return v

        if self.k_free or problem["design"]["k_mode"] != "fixed" or rest(problem) != rest(self.problem):
            return False
        k = float(problem["design"]["k"])
        self.nlp.set_bounds("k", k, k)
        self.nlp.set_initial("k", k)
        self.problem = problem
        return True

    # ------------------------------------------------------- initial guesses
    def default_shape(self) -> GuessShape:
        g, ds = self.problem["gait"], self.problem["design"]
        T = float(np.clip(0.45, g["step_time_min"], g["step_time_max"]))
        return GuessShape(step_time=T, speed=0.5 * (g["speed_min"] + g["speed_max"]), stiffness=ds["k"])

    def random_shape(self, rng: np.random.Generator) -> GuessShape:
        g, ds = self.problem["gait"], self.problem["design"]
        T = float(np.clip(rng.uniform(0.4, 1.0), g["step_time_min"], g["step_time_max"]))
        k = random_stiffness(rng, ds)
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
        ds = self.problem["design"]
        vals = {"theta_minus": theta_minus, "bezier.free": a_free,
                "zd.theta_dot": np.maximum(theta_dot, 2 * THETA_DOT_MIN), "zd.theta_ddot": theta_ddot}
        vals["k"] = float(np.clip(k, ds["k_min"], ds["k_max"])) if self.k_free else float(ds["k"])
        return self.complete(self.nlp.vector(vals))

    def vector_from_blocks(self, blocks: dict) -> np.ndarray:
        """Decision vector of this NLP from another HZD NLP's blocks (by name, e.g. a neighbouring
        stiffness's optimum for a continuation): ``k`` used when this problem's stiffness is free
        (the problem's value without it) and dropped when fixed; blocks of another shape take
        their initial values; the lifted J2 blocks are completed (:meth:`complete`) when missing."""
        vals = {name: np.asarray(v, float) for name, v in blocks.items()
                if name in self.nlp.blocks and np.size(v) == self.nlp.blocks[name].size}
        ds = self.problem["design"]
        vals["k"] = float(np.clip(np.ravel(vals.get("k", ds["k"]))[0], ds["k_min"], ds["k_max"])) \
            if self.k_free else float(ds["k"])
        w = self.nlp.vector(vals)
        missing = [name for name in self.nlp.blocks if name not in vals]
        return self.complete(w) if missing else w

    def complete(self, w: np.ndarray) -> np.ndarray:
        """w with the lifted J2 blocks (``zd.power``, the slacks ``power_pos`` / ``power_neg``)
        set consistently from its core blocks (theta-, k, the coefficients, the rates): the
        node powers of that gait, their positive and negative parts on the cost grid."""
        if self.cost == "J1":
            return w
        w = np.array(w, float)
        blocks = self.nlp.blocks

        def block(name):
            b = blocks[name]
            return w[b.offset:b.offset + b.size].reshape(b.shape, order="F")

        Pn = np.array(self._node_power(*[block(name) for name in self._core_blocks]))
        P = Pn @ self._Lm.T
        phase = self.model.stance.name
        off = SLACK_MARGIN * NORMALISED_POWER_SCALE
        for name, value in (("zd.power", Pn), (f"{phase}.power_pos", np.maximum(P, 0.0) + off),
                            (f"{phase}.power_neg", np.maximum(-P, 0.0) + off)):
            block(name)[...] = value
        return w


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
    if problem["gait"]["clearance_height"] > 0.0:
        raise InputError(src, "gait.clearance_height", problem["gait"]["clearance_height"],
                         "0 for method 'hzd' (its nodes are placed along theta, not in time; use method "
                         "'collocation')")
    if problem["transcription"]["intervals"] < 8:
        raise InputError(src, "transcription.intervals", problem["transcription"]["intervals"],
                         ">= 8 for method 'hzd' (Chebyshev-Lobatto quadrature intervals along theta)")
