"""Solve a biped problem file by hybrid zero dynamics (``transcription.method = "hzd"``).

The NLP of :mod:`spacegaits_ocp.transcription.hzd` is solved from ``starts`` initial
guesses (the analytic default, then seeded random variations) and any further guesses
(e.g. a neighbouring problem's optimum, then with IPOPT's warm-start options) in this
process; the best IPOPT success is kept.  With ``solver.compile = "auto"`` the NLP is an MX
graph over compiled kernels (about 0.2-0.6 s of IPOPT per start, 0.1 s to build), otherwise
expanded to SX (several seconds to build).  The solution is then integrated independently:

- the zero dynamics (theta, theta_dot) with scipy (DOP853, rtol 1e-12) from theta+: the
  quadrature error of the NLP is the largest relative difference of theta_dot at the nodes
  and of the step time (checks ``zero_dynamics_quadrature``, ``step_time_quadrature``);
- the full 10-state dynamics under the input-output linearising controller from the
  post-impact state to the touchdown event, then the impact map: it must reproduce the
  orbit (``closed_loop_reintegration``) and close it (``periodicity``);
- the path constraints on a dense grid of that trajectory, the impact (momentum, impulse
  cone, lift-off, invariance of the Bezier construction), passive energy conservation,
  and delta_zero^2 inside [margin, 1 - margin].

The many numeric evaluations of these integrations (zero dynamics, closed loop, passive
stance, samples on the surface) use the same Functions compiled to C without derivatives
(:class:`CheckFunctions`) and buffered calls (:class:`~spacegaits_ocp.simulate.fast_function.FastFunction`).

The same files as the free collocation are written through :mod:`spacegaits_ocp.outputs`
(the HZD solution is a :class:`~spacegaits_ocp.solution.Solution` whose states are
sampled from the integrated zero dynamics), with ``delta_zero_sq``, the Bezier
coefficients and the zero-dynamics data added to ``summary.json``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.integrate import simpson, solve_ivp

from spacegaits_ocp.analysis.checks import (
    Check,
    CheckReport,
    impact_momentum_check,
    impulse_checks,
    passive_energy_check,
)
from spacegaits_ocp.costs import energy_integrand
from spacegaits_ocp.models.biped import RELABEL, BipedModel, build_biped
from spacegaits_ocp.models.biped_hzd import BipedHZDModel, build_biped_hzd
from spacegaits_ocp.outputs import SolveOutcome, _clean, biped_outcome, write_results
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.simulate.biped_closed_loop import ClosedLoop, VirtualConstraints
from spacegaits_ocp.simulate.fast_function import FastFunction
from spacegaits_ocp.solution import Solution, SolverInfo
from spacegaits_ocp.solve import SolveReport, failure_reason, ipopt_options
from spacegaits_ocp.transcription.biped_gait import GuessShape
from spacegaits_ocp.transcription.hzd import BipedHZDOCP
from spacegaits_ocp.transcription.kernels import compiled_kernel
from spacegaits_ocp.transcription.nlp import NLPResult

#: Samples of the trajectory table per step (uniform "mesh" in time, 6 rows per interval).
SAMPLE_INTERVALS = 60
#: Relative tolerance of the node quadrature of the cost against a dense Simpson rule ...
COST_TOLERANCE = 1e-3
#: ... on this many points of the integrated step.
DENSE_COST_POINTS = 4001
ZD_RTOL = 1e-12
ZD_ATOL = 1e-12


@lru_cache(maxsize=16)
def mapped(fn, n: int):
    """``fn.map(n)``, kept (a map costs milliseconds to create; the checks sample with a few n)."""
    return fn.map(n)


@dataclass(frozen=True)
class CheckFunctions:
    """The Functions that the extraction and the checks evaluate numerically thousands of times:
    compiled to C without derivatives (:func:`~spacegaits_ocp.transcription.kernels.compiled_kernel`,
    cached on disk) or, with ``solver.compile = "never"`` or without a compiler, the SX Functions.

    Attributes
    ----------
    surface, zero_dynamics, closed_loop : casadi.Function
        :class:`BipedHZDModel`'s.
    ode : casadi.Function
        The stance ``ode`` (passive-energy check).
    integrand : casadi.Function
        :func:`~spacegaits_ocp.costs.energy_integrand` of the stance (the costs' dense check).
    compiled : bool
    """

    surface: object
    zero_dynamics: object
    closed_loop: object
    ode: object
    integrand: object
    compiled: bool


_CHECK_FUNCTIONS: dict = {}


def check_functions(model: BipedModel, hzd: BipedHZDModel, compile: bool = True) -> CheckFunctions:
    """:class:`CheckFunctions` of ``model`` and ``hzd`` (kept per process)."""
    key = (id(model), id(hzd), bool(compile))
    hit = _CHECK_FUNCTIONS.get(key)
    if hit is not None and hit[0] is model and hit[1] is hzd:
        return hit[2]
    fns = {"surface": hzd.surface, "zero_dynamics": hzd.zero_dynamics, "closed_loop": hzd.closed_loop,
           "ode": model.stance.ode, "integrand": energy_integrand(model.stance)}
    compiled = False
    if compile:
        built = {name: compiled_kernel(f, derivatives=False) for name, f in fns.items()}
        if all(info.path is not None for _, info in built.values()):
            fns, compiled = {name: f for name, (f, _) in built.items()}, True
    out = CheckFunctions(**fns, compiled=compiled)
    _CHECK_FUNCTIONS[key] = (model, hzd, out)
    return out


@dataclass
class QuadratureInfo:
    """Stands in for the collocation scheme in the writers (``scheme``, ``degree``)."""

    scheme: str = "chebyshev-lobatto"
    degree: int = 0
    tau: np.ndarray = field(default_factory=lambda: np.zeros(1))


@dataclass
class HZDSolution(Solution):
    """A solved HZD step: a :class:`Solution` sampled from the integrated zero dynamics.

    Extra attributes
    ----------------
    hzd : BipedHZDModel
    a : numpy.ndarray
        (4, M+1) Bezier coefficients (impact-invariant) [rad, m].
    theta_plus, theta_minus : float
        [rad].
    delta_zero : float
        sigma+ / sigma-.
    theta_nodes, theta_dot_nodes : numpy.ndarray
        (n+1,) the NLP's quadrature nodes and theta_dot there.
    step_time_quadrature : float
        T of the NLP's quadrature [s] (``step_time`` is the integrated one).
    zd : callable
        t -> (theta, theta_dot) (2, len(t)), dense output of the zero-dynamics integration.
    zd_check : dict
        That integration (:func:`integrate_zero_dynamics`), for the checks.
    costs_dense : dict
        J1, J2, J3 by a dense Simpson rule on the integrated step (set by the checks).
    """

    hzd: BipedHZDModel = None
    a: np.ndarray = None
    theta_plus: float = 0.0
    theta_minus: float = 0.0
    delta_zero: float = 0.0
    theta_nodes: np.ndarray = None
    theta_dot_nodes: np.ndarray = None
    step_time_quadrature: float = 0.0
    zd: object = None
    zd_check: dict = None
    costs_dense: dict = None
    check_fns: CheckFunctions = field(default=None, repr=False)
    _last: tuple = field(default=None, repr=False)

    @property
    def delta_zero_sq(self) -> float:
        return self.delta_zero**2

    @property
    def collocation_times(self) -> np.ndarray:
        return np.zeros(0)

    def _on_manifold(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        key = (t.tobytes(), self.p.tobytes(), np.asarray(self.a).tobytes(), self.theta_plus, self.theta_minus,
               self.step_time)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        th, thd = self.zd(np.clip(t, 0.0, self.step_time))
        n = t.size
        surface = self.check_fns.surface if self.check_fns is not None else self.hzd.surface
        x, xdot, u = mapped(surface, n)(self.a, self.theta_plus, self.theta_minus, th[None, :], thd[None, :],
                                        np.tile(self.p[:, None], n))
        self._last = (key, (np.array(x), np.array(u), np.array(xdot)))
        return self._last[1]

    def sample_states(self, t) -> np.ndarray:
        """(10, len(t)) states on the constraint surface at times t [s]."""
        return self._on_manifold(t)[0]

    def sample_state_derivatives(self, t) -> np.ndarray:
        """(10, len(t)) state derivatives on the zero dynamics at times t [s]."""
        return self._on_manifold(t)[2]

    def sample_inputs(self, t) -> np.ndarray:
        """(4, len(t)) inputs that keep the state on the surface (the zero dynamics' u)."""
        return self._on_manifold(t)[1]


class _ZeroDynamicsRHS:
    """theta_ddot of the zero dynamics at (theta, theta_dot) for fixed coefficients, by buffered
    evaluation (:class:`~spacegaits_ocp.simulate.fast_function.FastFunction`: ~3 us a call
    instead of ~60 us for a plain Function call)."""

    def __init__(self, hzd: BipedHZDModel, a, theta_plus, theta_minus, p, fn=None):
        self._f = FastFunction(fn if fn is not None else hzd.zero_dynamics)
        self._args = (np.asarray(a, float).ravel(order="F"), theta_plus, theta_minus)
        self._p = np.asarray(p, float)

    def __call__(self, theta: float, theta_dot: float) -> float:
        return float(self._f.call_nocopy(*self._args, theta, theta_dot, self._p)[0][0])


def integrate_zero_dynamics(hzd: BipedHZDModel, a, theta_plus, theta_minus, theta_dot_plus, p,
                            theta_eval=None, fn=None):
    """Integrate the zero dynamics from (theta+, theta_dot+) until theta = theta- (``fn``: the
    ``zero_dynamics`` Function to evaluate, default ``hzd``'s; e.g. :class:`CheckFunctions`').

    Returns
    -------
    dict
        ``T`` [s], ``theta_dot_minus`` [rad/s], ``dense`` (t -> (theta, theta_dot)), and
        ``theta_dot_at`` (theta_dot at ``theta_eval``, from an integration in theta).
    """
    zdd = _ZeroDynamicsRHS(hzd, a, theta_plus, theta_minus, p, fn)

    def f(_t, z):
        return [z[1], zdd(z[0], z[1])]

    def end(_t, z):
        return z[0] - theta_minus

    end.terminal = True
    end.direction = 1

    def stopped(_t, z):
        return z[1]

    stopped.terminal = True
    stopped.direction = -1
    sol = solve_ivp(f, (0.0, 50.0), [theta_plus, theta_dot_plus], method="DOP853", rtol=ZD_RTOL,
                    atol=ZD_ATOL, dense_output=True, events=(end, stopped))
    reached = len(sol.t_events[0]) > 0
    out = {"T": float(sol.t[-1]) if reached else float("nan"), "theta_dot_minus": float(sol.y[1, -1]),
           "dense": sol.sol, "reached": reached}
    if theta_eval is not None:
        # In theta: d theta_dot / d theta = theta_ddot / theta_dot.
        def g(th, z):
            return [zdd(th, z[0]) / z[0]]

        sol_th = solve_ivp(g, (theta_plus, theta_minus), [theta_dot_plus], method="DOP853", rtol=ZD_RTOL,
                           atol=ZD_ATOL, t_eval=np.clip(theta_eval, theta_plus, theta_minus))
        out["theta_dot_at"] = sol_th.y[0] if sol_th.success and sol_th.y.shape[1] == len(theta_eval) \
            else np.full(len(theta_eval), np.nan)
    return out


class FastClosedLoop(ClosedLoop):
    """:class:`~spacegaits_ocp.simulate.biped_closed_loop.ClosedLoop` of an HZD gait whose
    right-hand side and touchdown kinematics are evaluated buffered (the same Functions, ~20x
    less call overhead; the step, events and tolerances are the parent's)."""

    def __init__(self, model: BipedModel, hzd: BipedHZDModel, vc: VirtualConstraints, p, step_length: float,
                 closed_loop=None):
        super().__init__(model, hzd, vc, p, step_length)
        self._rhs = FastFunction(closed_loop if closed_loop is not None else hzd.closed_loop)
        self._kin = FastFunction(model.kinematics)
        self._swing = model.kinematics.name_out().index("swing_foot")
        self._flat = (np.asarray(vc.a, float).ravel(order="F"), vc.theta_plus, vc.theta_minus,
                      np.asarray(self.gains, float), self.p)

    def rhs(self, _t, x):
        return self._rhs.call_nocopy(x, *self._flat)[0].copy()

    def swing_foot(self, x) -> np.ndarray:
        return self._kin.call_nocopy(x, self.p)[self._swing].copy()


def extract(ocp: BipedHZDOCP, res: NLPResult, info: SolverInfo) -> HZDSolution:
    """The :class:`HZDSolution` of an NLP result (zero dynamics integrated from theta+)."""
    v = ocp.values(res.w)
    k = ocp.stiffness(res)
    p = ocp.params.vector(k)
    a, th_p = v["a"], float(v["theta_plus"])
    th_m = float(res.block("theta_minus")[0, 0])
    thd = res.block("zd.theta_dot").ravel()
    nodes = th_p + ocp.s * (th_m - th_p)
    fns = check_functions(ocp.model, ocp.hzd, ocp.kernels.requested)
    zd = integrate_zero_dynamics(ocp.hzd, a, th_p, th_m, float(thd[0]), p, theta_eval=nodes, fn=fns.zero_dynamics)
    T = zd["T"] if zd["reached"] else float(v["step_time"])
    model = ocp.model
    sol = HZDSolution(
        problem=ocp.problem.name, cost=ocp.cost, model=model, params=ocp.params,
        scheme=QuadratureInfo(degree=ocp.n), fractions=np.full(SAMPLE_INTERVALS, 1.0 / SAMPLE_INTERVALS),
        step_time=T, stiffness=k, X=np.zeros((10, SAMPLE_INTERVALS + 1)), Xc=np.zeros((10, 0)),
        U=np.zeros((4, SAMPLE_INTERVALS)), impulse=np.zeros(2), dqe_plus=np.zeros(7),
        costs={c: float(x) for c, x in v["costs"].items()}, solver=info,
        hzd=ocp.hzd, a=a, theta_plus=th_p, theta_minus=th_m, delta_zero=float(v["delta_zero"]),
        theta_nodes=nodes, theta_dot_nodes=thd, step_time_quadrature=float(v["step_time"]),
        zd=lambda t: zd["dense"](t) if zd["reached"] else np.vstack([np.full_like(t, np.nan)] * 2),
        check_fns=fns)
    sol.zd_check = zd
    sol.X = sol.sample_states(sol.mesh_times)
    x_plus, impulse, lifted = (np.array(o).ravel() for o in model.impact(sol.X[:, -1], p))
    sol.impulse = impulse
    sol.dqe_plus = np.r_[np.linalg.solve(RELABEL, x_plus[5:]), lifted]
    sol.U = sol.sample_inputs(0.5 * (sol.mesh_times[:-1] + sol.mesh_times[1:]))
    return sol


# ----------------------------------------------------------------- checks
def check_hzd_solution(sol: HZDSolution, problem: Problem) -> CheckReport:
    """Every physical check of an HZD step (see the module docstring)."""
    tol = problem["checks"]
    gait = problem["gait"]
    par, model, p = sol.params, sol.model, sol.p
    stol, ftol = tol["state_tolerance"], tol["force_tolerance"]
    checks: dict[str, Check] = {}
    zd = sol.zd_check
    rel = np.abs(zd["theta_dot_at"] - sol.theta_dot_nodes) / np.maximum(np.abs(sol.theta_dot_nodes), 1e-12)
    checks["zero_dynamics_quadrature"] = Check(
        "zero_dynamics_quadrature", float(np.max(rel)) if np.all(np.isfinite(rel)) else float("inf"), stol,
        "max |theta_dot(NLP) - theta_dot(integrated)| / theta_dot over the nodes")
    checks["step_time_quadrature"] = Check(
        "step_time_quadrature", abs(sol.step_time_quadrature - zd["T"]) / sol.step_time
        if zd["reached"] else float("inf"), stol, "|T(quadrature) - T(integrated)| / T")

    # The costs by a dense Simpson rule on the integrated zero dynamics (|P| has kinks, where
    # the node quadrature converges only algebraically).
    tt = np.linspace(0.0, sol.step_time, DENSE_COST_POINTS)
    fns = sol.check_fns or check_functions(model, sol.hzd, False)
    n = tt.size
    integrand = np.array(mapped(fns.integrand, n)(sol.sample_states(tt), sol.sample_state_derivatives(tt),
                                                  sol.sample_inputs(tt), np.tile(p[:, None], n)))  # sum u^2, P_i
    norm = 1.0 / (par.total_mass * par.gravity * sol.step_length)
    J1 = norm * simpson(integrand[0], x=tt)
    J2 = norm * simpson(np.sum(np.abs(integrand[1:]), axis=0), x=tt)
    dense_costs = {"J1": J1, "J2": J2, "J3": problem[""]["gamma"] * J1 + J2}
    sol.costs_dense = dense_costs
    c = sol.cost
    checks["cost_quadrature"] = Check("cost_quadrature", abs(dense_costs[c] - sol.costs[c]) / abs(dense_costs[c]),
                                      COST_TOLERANCE, f"|{c}(nodes) - {c}(dense Simpson)| / {c}")

    # The full closed loop from the post-impact state on the surface.
    vc = VirtualConstraints(a=sol.a, theta_plus=sol.theta_plus, theta_minus=sol.theta_minus, source="hzd")
    loop = FastClosedLoop(model, sol.hzd, vc, p, sol.step_length, closed_loop=fns.closed_loop)
    x0 = sol.X[:, 0]
    step = loop.step(x0, 1.5 * sol.step_time + 0.1, samples=tol["dense_points"] * SAMPLE_INTERVALS)
    ref = sol.sample_states(step.t)
    err = float(np.max(np.abs(step.x - ref))) if step.touchdown else float("inf")
    err = max(err, abs(step.duration - sol.step_time))
    checks["closed_loop_reintegration"] = Check(
        "closed_loop_reintegration", err, stol,
        "max |x(full closed loop) - x(zero dynamics)| [rad, m, rad/s, m/s] and |T(touchdown) - T| [s]")
    x_next = loop.impact(step.x_end)[0]
    checks["periodicity"] = Check("periodicity", float(np.max(np.abs(x_next - x0))) if step.touchdown
                                  else float("inf"), stol, "max |Delta(x(T)) - x(0)| of the closed loop")

    # Path constraints on the integrated trajectory.
    n = step.t.size
    P = np.tile(p[:, None], n)
    st = model.stance
    xdot = np.array(mapped(st.ode, n)(step.x, step.u, P))
    out = dict(zip(st.outputs.name_out(), [np.array(o) for o in mapped(st.outputs, n)(step.x, xdot, step.u, P)]))
    weight = par.total_mass * par.gravity
    Fx, Fy = out["grf"]
    checks["dense_grf_unilateral"] = Check("dense_grf_unilateral", float(np.max(np.maximum(-Fy, 0)) / weight),
                                           ftol, "max(-F_y)/(m g)")
    checks["dense_friction_cone"] = Check(
        "dense_friction_cone", float(np.max(np.maximum(np.abs(Fx) - par.friction * Fy, 0)) / weight), ftol,
        "max(|F_x| - mu F_y)/(m g)")
    if gait["clearance"]:
        inside = (step.t > 0.02 * sol.step_time) & (step.t < 0.98 * step.duration)
        below = np.where(inside, np.maximum(-out["swing_foot"][1], 0), 0.0) / par.leg_length
        checks["dense_clearance"] = Check("dense_clearance", float(below.max()), ftol, "max(-y_swing)/l0")
    act = problem["actuators"]
    ub = np.array([act["torque_max"], act["torque_max"], act["force_max"], act["force_max"]])
    checks["dense_actuator_limits"] = Check(
        "dense_actuator_limits", float(np.max(np.maximum(np.abs(step.u) / ub[:, None] - 1, 0))), ftol,
        "max(|u_i| / u_max - 1)")

    # Impact.
    checks["impact_momentum"] = impact_momentum_check(sol, tol["momentum_tolerance"])
    qb, dqb, _ = (np.array(o).ravel() for o in sol.hzd.virtual_constraint(sol.a, sol.theta_plus,
                                                                          sol.theta_minus, sol.theta_plus))
    xp = sol.x_plus
    inv_err = max(float(np.max(np.abs(xp[:4] - qb))), abs(xp[4] - sol.theta_plus),
                  float(np.max(np.abs(xp[5:9] - dqb * xp[9]))))
    checks["impact_invariance"] = Check("impact_invariance", inv_err, 1e-9,
                                        "max |Delta(x-) - surface at theta+| (pose and velocity)")
    checks.update(impulse_checks(sol))
    margin = problem["transcription"]["stability_margin"]
    checks["delta_zero_sq"] = Check("delta_zero_sq", sol.delta_zero_sq, 1.0 - margin + 1e-6,
                                    "delta_zero^2 (orbit exponentially stable for 0 < delta_zero^2 < 1)")
    checks["passive_energy"] = passive_energy_check(sol, tol["energy_tolerance"], ode=fns.ode)
    return CheckReport(checks=checks, reint=None, interval_violation=np.zeros(1))


# ------------------------------------------------------------------ the solve
@dataclass
class HZDSolveReport(SolveReport):
    """A :class:`~spacegaits_ocp.solve.SolveReport` whose solution is an :class:`HZDSolution`;
    ``ocp`` is the NLP it solved and ``w`` its decision vector at the kept start."""

    ocp: BipedHZDOCP = None
    w: np.ndarray = None

    def blocks(self) -> dict[str, np.ndarray]:
        """The decision vector by block name, with ``k`` (1, 1) also when the stiffness was fixed
        (:meth:`BipedHZDOCP.vector_from_blocks` reads it)."""
        out = {name: self.w[b.offset:b.offset + b.size].reshape(b.shape, order="F").copy()
               for name, b in self.ocp.nlp.blocks.items()}
        out.setdefault("k", np.array([[self.solution.stiffness]]))
        return out


def _log(progress, msg: str) -> None:
    if progress:
        progress(msg)


def solve_hzd_problem(problem: Problem, starts: int | None = None, seed: int | None = None,
                      model: BipedModel | None = None, hzd: BipedHZDModel | None = None,
                      guesses: list[np.ndarray] = (), progress=None, warm: bool = False,
                      ocp: BipedHZDOCP | None = None) -> HZDSolveReport:
    """Solve an HZD biped problem: multistart, then the checks.

    Parameters
    ----------
    problem : Problem
    starts, seed : int, optional
        Override the file's ``solver.starts`` / ``solver.seed`` (``starts = 0``: only ``guesses``).
    model, hzd : optional
        Reuse built model Functions (``hzd`` of the problem's Bezier degree).
    guesses : list of numpy.ndarray or dict
        Further decision vectors to start from (e.g. :meth:`BipedHZDOCP.guess_from_trajectory`),
        or another HZD solve's blocks (:meth:`HZDSolveReport.blocks`, e.g. a neighbouring
        stiffness's optimum), mapped by :meth:`BipedHZDOCP.vector_from_blocks`.
    progress : callable or None
    warm : bool
        Start the ``guesses`` with IPOPT's warm-start options
        (:data:`~spacegaits_ocp.transcription.nlp.WARM_OPTIONS`: for optima of neighbouring
        problems, e.g. a continuation in k).
    ocp : BipedHZDOCP, optional
        The NLP of an earlier solve, reused (with its IPOPT solvers) when ``problem`` differs from
        its problem only in a fixed stiffness (:meth:`BipedHZDOCP.retarget`); built anew otherwise.
    """
    s = problem["solver"]
    starts = s["starts"] if starts is None else starts
    seed = s["seed"] if seed is None else seed
    model = model or build_biped()
    hzd = hzd or build_biped_hzd(model, problem["transcription"]["bezier_degree"])
    t0 = time.perf_counter()
    if ocp is None or ocp.hzd is not hzd or not (ocp.problem is problem or ocp.retarget(problem)):
        ocp = BipedHZDOCP(problem, model, hzd)
    solver_of_guess = "warm" if warm else "default"
    for name in {"default", solver_of_guess} if guesses else {"default"}:
        if name not in ocp.solvers:
            ocp.nlp.build_solver(ipopt_options(problem, warm=name == "warm"),
                                 expand=ocp.expand, name=name)
            ocp.solvers.add(name)
    build = time.perf_counter() - t0
    shapes: list[GuessShape] = ([ocp.default_shape()] if starts > 0 else []) + [
        ocp.random_shape(np.random.default_rng([seed, i])) for i in range(1, starts)]
    w0s = [ocp.guess_from_shape(sh) for sh in shapes] + [
        ocp.vector_from_blocks(g) if isinstance(g, dict) else np.asarray(g, float) for g in guesses]
    solver_names = ["default"] * len(shapes) + [solver_of_guess] * len(guesses)
    if not w0s:
        raise ValueError("solve_hzd_problem: starts = 0 needs at least one guess")
    _log(progress, f"{problem.name}: HZD (M = {hzd.degree}, {ocp.n} quadrature intervals), {problem.cost}, "
         f"k {problem['design']['k_mode']}, {len(w0s)} start(s)")
    results = []
    for i, (w0, name) in enumerate(zip(w0s, solver_names)):
        r = ocp.nlp.solve(w0, solver=name)
        results.append(r)
        _log(progress, f"  start {i + 1}/{len(w0s)}: {r.status}, objective {r.f:.6g}, {r.iterations} "
             f"iterations, {r.wall_time:.2f} s")
    ok = [i for i, r in enumerate(results) if r.success]
    best = min(ok, key=lambda i: results[i].f) if ok else min(
        range(len(results)), key=lambda i: (results[i].max_violation, results[i].f))
    res = results[best]
    info = SolverInfo(res.status, res.success, sum(r.iterations for r in results),
                      sum(r.wall_time for r in results), sum(r.time_function_eval for r in results), build,
                      [ocp.n], len(w0s), best)
    sol = extract(ocp, res, info)
    report = check_hzd_solution(sol, problem)
    reason = failure_reason(res, report)
    failed = report.failed()
    _log(progress, f"  {problem.cost} = {sol.costs[problem.cost]:.6g}, k = {sol.stiffness:.1f} N/m, "
         f"delta_zero^2 = {sol.delta_zero_sq:.4f}, "
         + ("checks passed" if report.passed else "failed: " + ", ".join(failed)))
    starts_log = [{"start": i, "status": r.status, "success": r.success, "objective": r.f,
                   "iterations": r.iterations, "wall_time_s": r.wall_time} for i, r in enumerate(results)]
    history = [{"mesh": ocp.n, "cost": problem.cost, "status": res.status, "iterations": res.iterations,
                "objective": res.f, "wall_time_s": res.wall_time, "checks_passed": report.passed}]
    return HZDSolveReport(problem=problem, solution=sol, checks=report, success=not reason,
                          reason=reason, history=history, starts=starts_log, ocp=ocp, w=res.w)


def hzd_summary(report: HZDSolveReport) -> dict:
    """The HZD entries of summary.json (added to the free collocation's)."""
    sol, ocp = report.solution, report.ocp
    zd = sol.zd_check
    return _clean({
        "delta_zero_sq": sol.delta_zero_sq,
        "bezier": {
            "degree": int(sol.a.shape[1] - 1),
            "coordinates": ["q1", "q2", "q3", "q4"],
            "coefficients": sol.a,
            "theta_plus": sol.theta_plus,
            "theta_minus": sol.theta_minus,
            "phase_variable": "s = (q5 - theta_plus) / (theta_minus - theta_plus)",
            "free_coefficients": "a_2 .. a_M (a_0, a_1 from impact invariance)",
        },
        "zero_dynamics": {
            "delta_zero": sol.delta_zero,
            "theta_dot_plus": float(sol.theta_dot_nodes[0]),
            "theta_dot_minus": float(sol.theta_dot_nodes[-1]),
            "theta_dot_minus_integrated": zd["theta_dot_minus"],
            "step_time_quadrature": sol.step_time_quadrature,
            "step_time_integrated": sol.step_time,
            "nodes": ocp.n + 1,
            "costs_dense_simpson": sol.costs_dense,
            "quadrature": "Chebyshev-Lobatto (Clenshaw-Curtis) along theta",
        },
        "transcription": {
            "method": "hzd",
            "bezier_degree": int(sol.a.shape[1] - 1),
            "quadrature_intervals": ocp.n,
            "stability_margin": report.problem["transcription"]["stability_margin"],
            "decision_variables": int(ocp.nlp.w_sym().shape[0]),
        },
    })


def write_hzd_results(report: HZDSolveReport, out: Path, plots: bool = True) -> dict:
    """summary.json, trajectory.csv and plots (the free collocation's writers) plus the HZD keys."""
    out = Path(out)
    summary = write_results(report, out, plots=plots)
    summary.update(hzd_summary(report))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def solve_and_write(prob, out: Path, starts=None, workers=None, seed=None, plots: bool = True,
                    progress=None) -> SolveOutcome:
    """The biped HZD back end of ``spacegaits solve`` (``workers`` is accepted and unused: the
    starts run in this process)."""
    report = solve_hzd_problem(prob, starts=starts, seed=seed, progress=progress)
    summary = write_hzd_results(report, out, plots=plots)
    return biped_outcome(prob, report, summary, out, f"delta_zero^2 = {summary['delta_zero_sq']:.4f}")
