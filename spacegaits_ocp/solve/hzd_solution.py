"""A solved HZD step: the zero dynamics integrated from the NLP's optimum.

:func:`extract` turns the HZD NLP's decision vector into an :class:`HZDSolution`, a
:class:`~spacegaits_ocp.transcription.solution.Solution` whose states are sampled from the
independently integrated zero dynamics (scipy DOP853, rtol 1e-12) on the Bezier
constraint surface.  The many numeric evaluations of the extraction and the checks
(zero dynamics, closed loop, passive stance, samples on the surface) use the same
Functions compiled to C without derivatives (:class:`CheckFunctions`) and buffered calls
(:class:`~spacegaits_ocp.fast_function.FastFunction`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.fast_function import FastFunction
from spacegaits_ocp.models.biped import RELABEL, BipedModel
from spacegaits_ocp.models.biped_hzd import BipedHZDModel
from spacegaits_ocp.transcription.costs import energy_integrand
from spacegaits_ocp.transcription.hzd import BipedHZDOCP
from spacegaits_ocp.transcription.kernels import compiled_kernel
from spacegaits_ocp.transcription.nlp import NLPResult
from spacegaits_ocp.transcription.solution import Solution, SolverInfo

#: Samples of the trajectory table per step (uniform "mesh" in time, 6 rows per interval).
SAMPLE_INTERVALS = 60
ZD_RTOL = 1e-12
ZD_ATOL = 1e-12


@dataclass
class BlocksStart:
    """A start for an HZD NLP from another HZD optimum's decision vector by block name (e.g. one
    read back from a stored case): what :meth:`~spacegaits_ocp.transcription.hzd.BipedHZDOCP.vector_from_blocks`
    maps onto another HZD NLP."""

    blocks: dict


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
    integrand : casadi.Function
        :func:`~spacegaits_ocp.transcription.costs.energy_integrand` of the stance (the costs' dense check).
    compiled : bool
    """

    surface: object
    zero_dynamics: object
    closed_loop: object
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
           "integrand": energy_integrand(model.stance)}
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
    blocks : dict
        The NLP's decision vector by block name, with ``k`` (1, 1) also when the stiffness was
        fixed (:meth:`~spacegaits_ocp.transcription.hzd.BipedHZDOCP.vector_from_blocks` starts
        another HZD NLP from it).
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
    blocks: dict = field(default=None, repr=False)
    check_fns: CheckFunctions = field(default=None, repr=False)
    _last: tuple = field(default=None, repr=False)

    @property
    def delta_zero_sq(self) -> float:
        return self.delta_zero**2

    @property
    def mesh_size(self) -> int:
        """Quadrature intervals along theta."""
        return int(self.theta_nodes.size - 1)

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
    evaluation (:class:`~spacegaits_ocp.fast_function.FastFunction`: ~3 us a call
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
    sol.blocks = {name: res.block(name).copy() for name in ocp.nlp.blocks}
    sol.blocks.setdefault("k", np.array([[k]]))
    sol.X = sol.sample_states(sol.mesh_times)
    x_plus, impulse, lifted = (np.array(o).ravel() for o in model.impact(sol.X[:, -1], p))
    sol.impulse = impulse
    sol.dqe_plus = np.r_[np.linalg.solve(RELABEL, x_plus[5:]), lifted]
    sol.U = sol.sample_inputs(0.5 * (sol.mesh_times[:-1] + sol.mesh_times[1:]))
    return sol
