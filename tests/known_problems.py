"""Optimal-control problems with known solutions, shared by the transcription tests
(as rockit's tests/problems.py): each builds its NLP on a :class:`PhaseGrid` for a
given scheme, degree and mesh, and knows its exact optimum."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.transcription.collocation import CollocationScheme, PhaseGrid
from spacegaits_ocp.transcription.costs import energy_integrand
from spacegaits_ocp.transcription.nlp import NLP


def double_integrator_phase(mass: float = 2.0) -> Phase:
    """m xdd = u; x = (position [m], velocity [m/s]); power output u v."""
    x = ca.SX.sym("x", 2)
    xdot = ca.SX.sym("xdot", 2)
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("p", 1)  # the mass [kg]
    res = ca.vertcat(xdot[0] - x[1], p[0] * xdot[1] - u[0])
    names = (["x", "xdot", "u", "p"], ["res"])
    return Phase(
        name="cart",
        ode=ca.Function("ode", [x, u, p], [ca.vertcat(x[1], u[0] / p[0])], ["x", "u", "p"], ["xdot"]),
        residual=ca.Function("res", [x, xdot, u, p], [res], *names),
        outputs=ca.Function("out", [x, xdot, u, p], [u * x[1], p[0] * xdot[1]], ["x", "xdot", "u", "p"],
                            ["power", "force"]),
        energy=ca.Function("energy", [x, p], [0.5 * p[0] * x[1] ** 2, 0, 0], ["x", "p"],
                           ["kinetic", "potential_gravity", "potential_spring"]),
        state_names=("pos", "vel"),
        input_names=("u",),
        param_names=("mass",),
    )


@dataclass
class KnownSolution:
    """A solved known problem: the numeric optimum and the exact one."""

    objective: float
    exact: float
    duration: float
    exact_duration: float
    X: np.ndarray
    U: np.ndarray
    grid: PhaseGrid


def rest_to_rest(scheme: str, degree: int, N: int, mass: float = 2.0, distance: float = 1.0,
                 duration: float = 1.0, compile: bool = False) -> KnownSolution:
    """min int u^2 dt, m xdd = u, from rest at 0 to rest at ``distance`` in ``duration``.

    Exact optimum (continuous u): u = m D (6/T^2 - 12 t/T^3), int u^2 = 12 m^2 D^2 / T^3.
    With piecewise-constant u on N equal intervals the discrete optimum is
    12 m^2 D^2 / T^3 * N^2 / (N^2 - 1) exactly (the moments of a piecewise-constant
    force), which collocation of this polynomial dynamics reproduces for any degree.
    ``compile``: the interval Function compiled to C (:mod:`~spacegaits_ocp.transcription.kernels`).
    """
    phase = double_integrator_phase(mass)
    nlp = NLP()
    T = ca.MX(duration)
    p = ca.MX(mass)
    grid = PhaseGrid.build(nlp, phase, CollocationScheme.make(scheme, degree), np.full(N, 1.0 / N), T, p,
                           (np.full(2, -10.0), np.full(2, 10.0)), (np.array([-100.0]), np.array([100.0])),
                           integrand=energy_integrand(phase), compile=compile)
    nlp.constraint("start", grid.X[:, 0], 0, 0)
    nlp.constraint("end", grid.X[:, -1] - ca.DM([distance, 0.0]), 0, 0)
    nlp.minimize(ca.sum2(grid.weights * grid.integrand_values[0, :]))
    nlp.build_solver({"tol": 1e-12})
    res = nlp.solve()
    exact = 12 * mass**2 * distance**2 / duration**3
    X = res.block("cart.Xc")
    return KnownSolution(objective=res.f, exact=exact * N**2 / (N**2 - 1), duration=duration,
                         exact_duration=duration, X=X, U=res.block("cart.U"), grid=grid)


def min_time_bang_bang(scheme: str, degree: int, N: int, mass: float = 1.0, distance: float = 1.0,
                       force: float = 1.0) -> KnownSolution:
    """Minimum time rest-to-rest with |u| <= force: T* = 2 sqrt(m D / F) (bang-bang).

    With a free duration T the mesh moves with T, and a switch at T/2 lies on a mesh
    point for even N, so the discrete optimum is the exact one.
    """
    phase = double_integrator_phase(mass)
    nlp = NLP()
    T = nlp.variable("T", 1, 0.1, 10.0, 1.5)
    grid = PhaseGrid.build(nlp, phase, CollocationScheme.make(scheme, degree), np.full(N, 1.0 / N), T,
                           ca.MX(mass), (np.full(2, -10.0), np.full(2, 10.0)),
                           (np.array([-force]), np.array([force])))
    nlp.constraint("start", grid.X[:, 0], 0, 0)
    nlp.constraint("end", grid.X[:, -1] - ca.DM([distance, 0.0]), 0, 0)
    nlp.minimize(T)
    nlp.build_solver({"tol": 1e-12})
    res = nlp.solve()
    exact = 2 * np.sqrt(mass * distance / force)
    return KnownSolution(objective=res.f, exact=exact, duration=float(res.block("T")[0, 0]),
                         exact_duration=exact, X=res.block("cart.Xc"), U=res.block("cart.U"), grid=grid)


# ----------------------------------------------------------------------------- two basins in k
class TwoBasinSolution:
    """The solution type of :class:`TwoBasinBackend` (costs, design, solver, sample)."""

    def __init__(self, k: float, x: float, f: float, info, cost: str = "J1"):
        self.k, self.x, self.cost, self.solver = k, x, cost, info
        self.costs = {cost: f}
        self.design = {"k": k}
        self.mesh_size = 1

    def sample(self, t=None) -> dict:
        return {"t": np.zeros(1), "x": np.array([self.x])}


class TwoBasinBackend:
    """A known-answer problem for the design search: minimise over (k, x)

        f(k, x) = (k - 1)^2 (k - 4)^2 / 4 - k / 4 + (x - k)^2 + 2,

    whose two basins in k have their minima at k = 1.0590 (f = 1.7428, the worse) and k = 4.0527
    (f = 0.9933, the better); the default guess k = 0.5 leads a local solve into the worse one.
    """

    name = "two-basin"
    design_block = "k"

    @staticmethod
    def minima() -> list[tuple[float, float]]:
        """(k, f) of the two basins' minima (x = k there), worse first, by a dense scan."""
        k = np.linspace(0.0, 5.0, 500001)
        f = (k - 1) ** 2 * (k - 4) ** 2 / 4 - k / 4 + 2
        out = [(float(k[m][np.argmin(f[m])]), float(f[m].min())) for m in (k < 2.5, k >= 2.5)]
        return sorted(out, key=lambda kf: -kf[1])

    def validate(self, problem) -> None:
        pass

    def build(self, problem, mesh=None, cost=None):
        from types import SimpleNamespace

        nlp = NLP()
        ds = problem["design"]
        k = nlp.variable("k", 1, ds["k_min"], ds["k_max"], ds["k"])
        x = nlp.variable("x", 1, init=0.0)
        nlp.constraint("x.range", x, -10.0, 10.0)
        nlp.minimize((k - 1) ** 2 * (k - 4) ** 2 / 4 - k / 4 + (x - k) ** 2 + 2)
        return SimpleNamespace(nlp=nlp, problem=problem, cost=cost or problem.cost, fractions=np.ones(1))

    def search_mesh(self, problem):
        return None

    def mesh_ladder(self, problem):
        return []

    def initial_mesh(self, problem):
        return None

    def mesh_size(self, ocp):
        return 1

    def ensure_solver(self, ocp, name):
        if name in ocp.nlp._solvers:
            return 0.0
        return ocp.nlp.build_solver({"tol": 1e-10}, expand=True, name=name)

    def cold_guesses(self, ocp, starts, seed):
        return [ocp.nlp.vector({"k": 0.5, "x": 0.5})] * starts

    def warm_guess(self, ocp, solution):
        return ocp.nlp.vector({"k": solution.k, "x": solution.x})

    def extract(self, ocp, res, info):
        return TwoBasinSolution(float(res.block("k")[0, 0]), float(res.block("x")[0, 0]), res.f, info, ocp.cost)

    def check(self, problem, solution):
        from spacegaits_ocp.solve.result import CheckReport

        return CheckReport(checks={})

    def needs_refinement(self, problem, report):
        return False

    def max_refinements(self, problem):
        return 0

    def warm_start_cost(self, problem):
        return None

    def profile_costs(self, problem):
        return ()

    def point_details(self, solution):
        return {}

    def describe(self, solution, report):
        return f"f = {solution.costs[solution.cost]:.6g} at k = {solution.k:.6g}"

    def history_entry(self, solution, res, report):
        return {"objective": res.f}
