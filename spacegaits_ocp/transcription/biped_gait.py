"""Periodic walking gait of the compliant biped as a direct-collocation NLP.

Notation
--------
One single-support phase of duration T [s] on N mesh intervals (``fractions``),
collocated as in :mod:`spacegaits_ocp.transcription.collocation`; x = (q, dq)
(10,), u (4,), p (9,) = robot constants, slope and the stiffness k [N/m].
The step is a stride of one phase on the generic multiphase transcription
(:class:`~spacegaits_ocp.transcription.multiphase.MultiphaseOCP`): the swing foot
strikes at t = T, and the impact, an implicit transition
(:attr:`~spacegaits_ocp.models.biped.BipedModel.impact_transition`), links x(T) to
x(0) (periodicity x(0) = Delta(x(T))) through its own variables, the post-impact
extended velocity dqe+ (7,) and the ground impulse Lambda (2,) [N s].

Decision vector, in order (block names):
``T`` (1,), ``k`` (1,) when the stiffness is free, then the phase blocks
``single_support.X`` / ``.Xc`` / ``.U`` / ``.A0`` (/ ``.A1`` for Legendre),
``impact.dqe_plus`` (7,), ``impact.impulse`` (2,), and for J2 / J3 the slacks
``single_support.power_pos`` / ``.power_neg`` (4, N d).

Constraints: collocated dynamics; impact equations and periodicity; stance
GRF unilateral and in the friction cone at every collocation point and at both
ends of every interval (with that interval's input); swing foot at or above
the ground (switchable); swing foot on the ground and moving down at t = T;
impulse unilateral and in the cone; former stance foot lifting off; speed
window L / T; leg deflection, torso angle, theta monotonic, input and time bounds;
optionally (``gait.fixed_pose``) q(T) = the fixed double-support pose (5,), which
replaces the touchdown-height equation (the pose implies it).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from spacegaits_ocp.models.biped import RELABEL, BipedModel
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.transcription.biped_common import (
    OBJECTIVE_SCALE,
    TORQUE_SCALE,
    GuessShape,
    declare_friction_keys,
    random_stiffness,
    robot_parameters,
)
from spacegaits_ocp.transcription.clearance import clearance_profile
from spacegaits_ocp.transcription.collocation import CollocationScheme, GridScales
from spacegaits_ocp.transcription.costs import CostExpressions, build_costs, energy_integrand
from spacegaits_ocp.transcription.multiphase import ImplicitMap, MultiphaseOCP, PhaseSetup
from spacegaits_ocp.transcription.nlp import NLP, NLPResult
from spacegaits_ocp.transcription.solution import evaluate_columns

PHASE = "single_support"


def fixed_pose(angle: float) -> np.ndarray:
    """The seed's double-support pose q (5,) at impact: q1 = a, q2 = -a, q3 = q4 = 0, q5 = a [rad, m]
    (torso upright, both legs at rest length, symmetric about the hip; step length 2 l0 sin a)."""
    return np.array([angle, -angle, 0.0, 0.0, angle])


class BipedGaitOCP:
    """The biped's periodic-gait NLP for one problem, cost and mesh.

    Parameters
    ----------
    problem : Problem
    model : BipedModel
    fractions : numpy.ndarray
        (N,) mesh-interval lengths as fractions of T.
    cost : str, optional
        Overrides the problem's cost (used for warm starts).
    """

    def __init__(self, problem: Problem, model: BipedModel, fractions, cost: str | None = None):
        self.problem = problem
        self.model = model
        self.params = robot_parameters(problem)
        self.cost = cost or problem.cost
        tr = problem["transcription"]
        self.scheme = CollocationScheme.make(tr["scheme"], tr["degree"])
        self.fractions = np.asarray(fractions, dtype=float)
        self.k_free = problem["design"]["k_mode"] == "free"
        self.nlp = NLP()
        self._build()

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        pr, nlp, par = self.problem, self.nlp, self.params
        gait, act, ds = pr["gait"], pr["actuators"], pr["design"]
        mu = par.friction
        weight = par.total_mass * par.gravity
        T = nlp.variable("T", 1, gait["step_time_min"], gait["step_time_max"], 0.6)
        if self.k_free:
            k = nlp.variable("k", 1, ds["k_min"], ds["k_max"], ds["k"], scale=max(1e3, 0.1 * ds["k_max"]))
        else:
            k = ca.MX(ds["k"])
        p = ca.vertcat(ca.DM(par.vector(0.0)[:-1]), k)
        self.T_sym, self.k_sym, self.p_sym = T, k, p
        # The robot's constants are folded into the interval Function; k stays an input
        # even when fixed, so that one compiled kernel serves every stiffness.
        p_constant = par.vector(np.nan)
        solver = pr["solver"]
        compile_kernel = solver["compile"] == "auto" and not solver["expand"]

        defl = gait["leg_deflection_max"]
        x_lb = np.array([-np.pi, -np.pi, -defl, -defl, -np.pi / 2] + [-np.inf] * 5)
        x_ub = np.array([np.pi, np.pi, defl, defl, np.pi / 2] + [np.inf] * 5)
        if gait["theta_increasing"]:
            x_lb[9] = 0.0
        tau, force = act["torque_max"], act["force_max"]
        #: Bounds on |u1|, |u2| [N m] and |u3|, |u4| [N]: the fraction actuators.use_max of the limits.
        self.input_bound = u_b = act["use_max"] * np.array([tau, tau, force, force])
        margin = gait["mu_margin"]
        scales = GridScales(x=np.ones(10), xdot=np.r_[np.ones(5), np.full(5, 10.0)],
                            u=np.array([TORQUE_SCALE, TORQUE_SCALE, weight, weight]),
                            residual=np.r_[np.ones(5), np.full(5, weight)])
        setup = PhaseSetup(fractions=self.fractions, duration_bounds=(gait["step_time_min"], gait["step_time_max"]),
                           duration_init=0.6, x_bounds=(x_lb, x_ub), u_bounds=(-u_b, u_b), path=self._path_function(),
                           integrand=energy_integrand(self.model.stance), scales=scales)
        impact = ImplicitMap(self.model.impact_transition, variable_scales={"impulse": par.total_mass},
                             residual_scale=np.r_[np.full(7, par.total_mass), np.ones(2)])
        path = {}

        def path_constraints(j, grid, pj):
            """At every collocation point and interval end (the rows of :meth:`_path_function`)."""
            g = path["g"] = grid.path_values
            nlp.constraint("grf.unilateral", g[0, :], gait["normal_force_min"] * weight, np.inf, scale=weight)
            # |F_x| <= margin mu F_y from the kernel's F_x -/+ mu F_y rows (the kernel keeps mu itself)
            cone = g[1:3, :] if margin == 1.0 else g[1:3, :] + (1.0 - margin) * mu * ca.repmat(g[0, :], 2, 1)
            nlp.constraint("grf.friction_cone", cone, -np.inf, 0, scale=weight)
            if gait["clearance"]:
                s = grid.path_point_fractions()
                nlp.constraint("swing_foot.clearance", g[3, :], clearance_profile(gait["clearance_height"], s),
                               np.inf)
            a = gait["torso_angle_max"]
            nlp.constraint("torso.angle", g[4, :], -a, a)

        # One single-support phase whose impact (implicit: post-impact velocities and impulse are
        # variables) leads back to it; the robot's constants folded into the interval Function.
        self.stride = MultiphaseOCP.build(nlp, [self.model.stance], [impact], self.scheme, [setup], p,
                                          p_constant=p_constant, compile=compile_kernel, durations=T,
                                          prefixes=[PHASE], on_phase=path_constraints)
        grid = self.grid = self.stride.grids[0]
        g = path["g"]
        xT = grid.X[:, -1]
        lam = self.stride.transition_variables[0]["impulse"]
        lifted = self.stride.transition_outputs[0]["lifted_foot_velocity"]
        nlp.constraint("impulse.unilateral", lam[1], 0, np.inf, scale=par.total_mass)
        nlp.constraint("impulse.friction_cone", ca.vertcat(lam[0] - margin * mu * lam[1],
                                                           -lam[0] - margin * mu * lam[1]),
                       -np.inf, 0, scale=par.total_mass)
        nlp.constraint("liftoff", lifted[1], gait["liftoff_velocity_min"], np.inf)
        kin = self.model.kinematics(x=xT, p=p)
        swing_T, swing_vT = kin["swing_foot"], kin["swing_foot_velocity"]
        if gait["fixed_pose"]:  # the seed's fixed double-support pose (it puts the swing foot on the ground)
            nlp.constraint("pose.double_support", xT[:5] - fixed_pose(gait["pose_angle"]), 0, 0)
        else:
            nlp.constraint("touchdown.height", swing_T[1], 0, 0)
        nlp.constraint("touchdown.velocity", swing_vT[1], -np.inf, -gait["touchdown_velocity_min"])
        L = swing_T[0]
        nlp.constraint("speed.min", L - gait["speed_min"] * T, 0, np.inf)
        nlp.constraint("speed.max", gait["speed_max"] * T - L, 0, np.inf)
        self.step_length = L

        self._declare_keys(T, L, g[0, :], lam)

        self.costs: CostExpressions = build_costs(nlp, grid, self.cost, pr[""]["gamma"], weight, L)
        nlp.minimize(self.costs.objective)
        nlp.objective_scale = OBJECTIVE_SCALE[self.cost]
        self._cost_fn = nlp.function("costs", ca.vertcat(self.costs.J1, self.costs.J2, self.costs.J3))

    def _declare_keys(self, T, L, Fy, impulse) -> None:
        """Which problem-file values move which bounds and constraints (for the multipliers in
        terms of the file: :meth:`~spacegaits_ocp.transcription.nlp.NLP.sensitivities`)."""
        nlp = self.nlp

        def per_row(block, values):
            """One value per state / input row, tiled over the block's columns."""
            return np.tile(np.asarray(values, float)[:, None], (1, nlp.blocks[block].shape[1]))

        defl = np.zeros(10)
        defl[2:4] = 1.0
        for block in (f"{PHASE}.X", f"{PHASE}.Xc"):
            nlp.key_bound("gait.leg_deflection_max", block, -per_row(block, defl), per_row(block, defl), "m")
        U = f"{PHASE}.U"
        torque, force = np.array([1.0, 1.0, 0, 0]), np.array([0, 0, 1.0, 1.0])
        act = self.problem["actuators"]
        use = act["use_max"]
        nlp.key_bound("actuators.torque_max", U, -use * per_row(U, torque), use * per_row(U, torque), "N m")
        nlp.key_bound("actuators.force_max", U, -use * per_row(U, force), use * per_row(U, force), "N")
        limits = np.array([act["torque_max"]] * 2 + [act["force_max"]] * 2)
        nlp.key_bound("actuators.use_max", U, -per_row(U, limits), per_row(U, limits), "-")
        nlp.key_bound("gait.step_time_min", "T", 1.0, 0.0, "s")
        nlp.key_bound("gait.step_time_max", "T", 0.0, 1.0, "s")
        if self.k_free:
            nlp.key_bound("design.k_min", "k", 1.0, 0.0, "N/m")
            nlp.key_bound("design.k_max", "k", 0.0, 1.0, "N/m")
        nlp.key_bound("gait.torso_angle_max", "torso.angle", -1.0, 1.0, "rad")
        nlp.key_bound("gait.liftoff_velocity_min", "liftoff", 1.0, 0.0, "m/s")
        nlp.key_bound("gait.touchdown_velocity_min", "touchdown.velocity", 0.0, -1.0, "m/s")
        nlp.key_expression("gait.speed_min", "speed.min", -T, "m/s")
        nlp.key_expression("gait.speed_max", "speed.max", T, "m/s")
        gait, par = self.problem["gait"], self.params
        declare_friction_keys(nlp, Fy, impulse, par.friction, gait["mu_margin"])
        nlp.key_bound("gait.normal_force_min", "grf.unilateral", par.total_mass * par.gravity, 0.0, "-")
        if gait["clearance"]:
            nlp.key_bound("gait.clearance_height", "swing_foot.clearance",
                          clearance_profile(1.0, self.grid.path_point_fractions()), 0.0, "m")

    def _path_function(self) -> ca.Function:
        """``path(x, xdot, u, p) -> [F_y, F_x - mu F_y, -F_x - mu F_y, y_swing, phi_T]``."""
        st = self.model.stance
        x, xdot, u, p = (ca.SX.sym(n, st.outputs.size1_in(i)) for i, n in enumerate(("x", "xdot", "u", "p")))
        out = st.outputs(x=x, xdot=xdot, u=u, p=p)
        Fx, Fy = out["grf"][0], out["grf"][1]
        mu = self.params.friction
        phi_t = x[4] - x[0]
        return ca.Function("biped_path", [x, xdot, u, p],
                           [ca.vertcat(Fy, Fx - mu * Fy, -Fx - mu * Fy, out["swing_foot"][1], phi_t)],
                           ["x", "xdot", "u", "p"], ["g"])

    # ----------------------------------------------------------- numbers out
    def evaluate_costs(self, w: np.ndarray) -> dict[str, float]:
        """J1, J2, J3 of a decision vector (J2 as the quadrature of |P|)."""
        vals = np.array(self._cost_fn(w)).ravel()
        return {"J1": float(vals[0]), "J2": float(vals[1]), "J3": float(vals[2])}

    def stiffness(self, res: NLPResult) -> float:
        return float(res.block("k")[0, 0]) if self.k_free else float(self.problem["design"]["k"])

    # ------------------------------------------------------- initial guesses
    def default_shape(self) -> GuessShape:
        g = self.problem["gait"]
        ds = self.problem["design"]
        T = float(np.clip(self._pose_step_time(0.5 * (g["speed_min"] + g["speed_max"])) or 0.45,
                          g["step_time_min"], g["step_time_max"]))
        return GuessShape(step_time=T, speed=0.5 * (g["speed_min"] + g["speed_max"]),
                          stiffness=ds["k"])

    def random_shape(self, rng: np.random.Generator) -> GuessShape:
        g = self.problem["gait"]
        ds = self.problem["design"]
        T = float(np.clip(rng.uniform(0.4, 1.2), g["step_time_min"], g["step_time_max"]))
        k = random_stiffness(rng, ds)
        shape = GuessShape(
            step_time=T,
            speed=float(rng.uniform(g["speed_min"], g["speed_max"])),
            stiffness=k,
            swing_retraction=float(rng.uniform(0.01, 0.12)),
            stance_compression=float(rng.uniform(0.0, 0.06)),
            torso_lean=float(rng.uniform(-0.15, 0.15)),
        )
        if g["fixed_pose"]:
            shape.step_time = float(np.clip(self._pose_step_time(shape.speed), g["step_time_min"],
                                            g["step_time_max"]))
        return shape

    def _pose_step_time(self, speed: float) -> float | None:
        """T [s] of the fixed pose's step length at ``speed`` [m/s] (None without a fixed pose)."""
        g = self.problem["gait"]
        if not g["fixed_pose"]:
            return None
        return 2 * self.params.leg_length * np.sin(g["pose_angle"]) / speed

    def guess_from_shape(self, shape: GuessShape) -> np.ndarray:
        """Decision vector of a symmetric analytic gait (legs swap angles over the step), with
        the inputs of :meth:`inverse_dynamics_inputs` (those that best produce its accelerations)."""
        par = self.params
        T = shape.step_time
        alpha = float(np.arcsin(min(0.95, shape.speed * T / (2 * par.leg_length))))
        times = self.grid.times(T)

        def motion(t):
            """(q, dq, ddq), each (5, len(t)), of the analytic step at times t [s]."""
            s = np.asarray(t) / T
            w = np.pi / T
            bump, dbump, ddbump = np.sin(np.pi * s), w * np.cos(np.pi * s), -w * w * np.sin(np.pi * s)
            theta = -alpha + 2 * alpha * s
            ones, zeros = np.ones_like(s), np.zeros_like(s)
            q = np.vstack([theta - shape.torso_lean, -theta - shape.torso_lean,
                           -shape.stance_compression * bump, -shape.swing_retraction * bump, theta])
            dq = np.vstack([2 * alpha / T * ones, -2 * alpha / T * ones, -shape.stance_compression * dbump,
                            -shape.swing_retraction * dbump, 2 * alpha / T * ones])
            ddq = np.vstack([zeros, zeros, -shape.stance_compression * ddbump,
                             -shape.swing_retraction * ddbump, zeros])
            return q, dq, ddq

        p = par.vector(shape.stiffness)
        Xmesh = np.vstack(motion(times["mesh"])[:2])
        q, dq, ddq = motion(times["collocation"])
        Xc = np.vstack([q, dq])
        U = self.inverse_dynamics_inputs(Xc, ddq, p)
        x_plus, impulse, lifted = (np.array(v).ravel() for v in self.model.impact(Xmesh[:, -1], p))
        dqe_plus = np.r_[np.linalg.solve(RELABEL, x_plus[5:]), lifted]
        return self._vector(T, shape.stiffness, Xmesh, Xc, U, impulse, dqe_plus)

    def inverse_dynamics_inputs(self, Xc: np.ndarray, ddq: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The input of each interval whose stance accelerations best match ``ddq`` at that
        interval's collocation points, within the actuator bounds.

        The stance dynamics are affine in u, ddq = a(x) + M(x) u, so this is one linear least
        squares per interval (4 inputs against 5 d accelerations: the stance ankle is passive).

        Parameters
        ----------
        Xc : (10, N d) array
            States at the collocation points, interval by interval.
        ddq : (5, N d) array
            Wanted accelerations there [rad/s^2, m/s^2].
        p : (8,) array
            Model parameters (:meth:`BipedParameters.vector`).

        Returns
        -------
        (4, N) array
            u1, u2 [N m], u3, u4 [N].
        """
        N, d = self.grid.N, self.scheme.degree
        ode = self.model.stance.ode
        P = np.tile(p[:, None], N * d)
        drift = evaluate_columns(ode, Xc, np.zeros((4, N * d)), P)[0][5:]
        gain = np.stack([evaluate_columns(ode, Xc, np.tile(e[:, None], N * d), P)[0][5:] - drift for e in np.eye(4)],
                        axis=-1)  # (5, N d, 4): d ddq / d u
        rows = gain.reshape(5, N, d, 4).transpose(1, 2, 0, 3).reshape(N, 5 * d, 4)
        rhs = (ddq - drift).reshape(5, N, d).transpose(1, 2, 0).reshape(N, 5 * d)
        U = np.stack([np.linalg.lstsq(rows[i], rhs[i], rcond=None)[0] for i in range(N)], axis=1)
        return np.clip(U, -self.input_bound[:, None], self.input_bound[:, None])

    def _vector(self, T: float, k: float, Xmesh: np.ndarray, Xc: np.ndarray, U: np.ndarray,
                impulse: np.ndarray, dqe_plus: np.ndarray) -> np.ndarray:
        """Decision vector of a trajectory on this mesh: the derivatives at the interval ends
        (A0, A1) from the explicit dynamics, the J2 slacks from the powers."""
        N = self.grid.N
        p = self.params.vector(k)
        P = np.tile(p[:, None], N)
        ode = self.model.stance.ode
        vals = {"T": T, f"{PHASE}.Xc": Xc, f"{PHASE}.U": U, "impact.impulse": impulse,
                "impact.dqe_plus": dqe_plus,
                f"{PHASE}.X": Xmesh[:, :1] if self.scheme.end_is_collocated else Xmesh,
                f"{PHASE}.A0": evaluate_columns(ode, Xmesh[:, :N], U, P)[0]}
        if self.k_free:
            vals["k"] = k
        if not self.scheme.end_is_collocated:
            vals[f"{PHASE}.A1"] = evaluate_columns(ode, Xmesh[:, 1:], U, P)[0]
        self._fill_slacks(vals, Xc, U)
        return self.nlp.vector(vals)

    def _fill_slacks(self, vals, Xc, U) -> None:
        name = f"{PHASE}.power_pos"
        if name not in self.nlp.blocks:
            return
        d = self.scheme.degree
        Uc = np.repeat(U, d, axis=1)
        P = Uc * Xc[5:9, :]
        vals[name] = np.maximum(P, 0)
        vals[f"{PHASE}.power_neg"] = np.maximum(-P, 0)

    def guess_from_solution(self, sol) -> np.ndarray:
        """Decision vector on this mesh from a :class:`~spacegaits_ocp.transcription.solution.Solution`
        (of any mesh, scheme or cost): states interpolated by the solution's polynomials,
        inputs sampled piecewise constant."""
        T = sol.step_time
        times = self.grid.times(T)
        mids = 0.5 * (times["mesh"][:-1] + times["mesh"][1:])
        ds = self.problem["design"]
        k = float(np.clip(sol.stiffness, ds["k_min"], ds["k_max"])) if self.k_free else ds["k"]
        return self._vector(T, k, sol.sample_states(times["mesh"]), sol.sample_states(times["collocation"]),
                            sol.sample_inputs(mids), sol.impulse, sol.dqe_plus)
