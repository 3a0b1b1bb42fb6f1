"""A solved gait: named numeric blocks and ``sample()``.

The collocated states are the interval polynomials of the transcription; the
inputs are constant on each interval, exactly as the NLP defined them.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from spacegaits_ocp.fast_function import FastFunction, PerFunction
from spacegaits_ocp.models.biped import BipedModel, BipedParameters
from spacegaits_ocp.transcription.collocation import CollocationScheme
from spacegaits_ocp.transcription.kernels import compiled_kernel

#: Columns per evaluation of a compiled Function's map (the last block of a call is padded).
COLUMN_BLOCK = 64
#: The FastFunction of each Function's compiled map over COLUMN_BLOCK columns, per thread (its
#: buffers are its own).
_EVALUATORS = PerFunction(16)


def _column_evaluator(fn: ca.Function) -> FastFunction:
    compiled = compiled_kernel(fn, derivatives=False)[0] if fn.is_a("SXFunction") else fn
    return FastFunction(compiled.map(COLUMN_BLOCK))


def evaluate_columns(fn: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """``fn`` evaluated at every column of its arguments, compiled to C without derivatives
    (:func:`~spacegaits_ocp.transcription.kernels.compiled_kernel`: the same arithmetic as the SX
    Function, so the same numbers, without CasADi's virtual machine) and called through
    preallocated buffers (:class:`~spacegaits_ocp.fast_function.FastFunction`) on blocks of
    :data:`COLUMN_BLOCK` columns instead of one ``DM`` conversion per argument.  For the dense
    numeric evaluations of a model's Functions (sampling, checks, guesses); an SX Function is
    compiled once per process, any other Function is evaluated as it is.

    Parameters
    ----------
    fn : casadi.Function
        Dense inputs ``(n_i, 1)`` and outputs ``(m_j, 1)``.
    *args : numpy.ndarray
        One per input, ``(n_i, n)``: n columns each.

    Returns
    -------
    list of numpy.ndarray
        ``(m_j, n)`` per output.
    """
    block = _EVALUATORS.get(fn, lambda: _column_evaluator(fn), threading.get_ident())
    args = [np.asarray(a, float) for a in args]
    n = args[0].shape[1]
    out = [np.empty((fn.size1_out(j), n)) for j in range(fn.n_out())]
    for start in range(0, n, COLUMN_BLOCK):
        cols = [a[:, start:start + COLUMN_BLOCK] for a in args]
        m = cols[0].shape[1]
        if m < COLUMN_BLOCK:  # repeat the last column: values the model is defined at
            cols = [np.pad(c, ((0, 0), (0, COLUMN_BLOCK - m)), mode="edge") for c in cols]
        res = block.call_nocopy(*[c.ravel(order="F") for c in cols])
        for o, r in zip(out, res):
            o[:, start:start + m] = r.reshape(o.shape[0], COLUMN_BLOCK, order="F")[:, :m]
    return out


@dataclass
class SolverInfo:
    """IPOPT's account of one solve (the last of a mesh-refinement sequence).

    Attributes
    ----------
    status : str
        IPOPT return status.
    success : bool
    iterations : int
        Iterations of all solves of the refinement sequence.
    wall_time : float
        IPOPT wall time of all solves [s].
    time_function_eval : float
        Of which function evaluations [s].
    build_time : float
        NLP construction time of all meshes [s].
    meshes : list of int
        Number of intervals of each mesh solved.
    """

    status: str
    success: bool
    iterations: int
    wall_time: float
    time_function_eval: float
    build_time: float = 0.0
    meshes: list = field(default_factory=list)
    starts: int = 1
    start_index: int = 0

    def to_dict(self) -> dict:
        share = self.time_function_eval / self.wall_time if self.wall_time > 0 else 0.0
        return {
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "wall_time_s": self.wall_time,
            "function_eval_time_s": self.time_function_eval,
            "function_eval_share": share,
            "build_time_s": self.build_time,
            "meshes": list(self.meshes),
            "starts": self.starts,
            "best_start": self.start_index,
        }


@dataclass
class Solution:
    """One step of a periodic biped gait.

    Attributes
    ----------
    problem : str
        Problem name.
    cost : str
        The cost that was minimised.
    model : BipedModel
    params : BipedParameters
    scheme : CollocationScheme
    fractions : numpy.ndarray
        (N,) interval lengths / T.
    step_time : float
        T [s].
    stiffness : float
        k [N/m].
    X : numpy.ndarray
        (10, N+1) states at the mesh points.
    Xc : numpy.ndarray
        (10, N d) states at the collocation points.
    U : numpy.ndarray
        (4, N) inputs, constant on each interval.
    impulse : numpy.ndarray
        (2,) ground impulse on the new stance foot at impact [N s].
    dqe_plus : numpy.ndarray
        (7,) extended velocity just after impact (before relabelling).
    costs : dict
        J1, J2, J3 of this gait.
    solver : SolverInfo
    """

    problem: str
    cost: str
    model: BipedModel
    params: BipedParameters
    scheme: CollocationScheme
    fractions: np.ndarray
    step_time: float
    stiffness: float
    X: np.ndarray
    Xc: np.ndarray
    U: np.ndarray
    impulse: np.ndarray
    dqe_plus: np.ndarray
    costs: dict
    solver: SolverInfo

    # ------------------------------------------------------------- geometry
    @property
    def N(self) -> int:
        return len(self.fractions)

    @property
    def mesh_size(self) -> int:
        """Mesh intervals N (the solve history's ``mesh``)."""
        return self.N

    @property
    def design(self) -> dict:
        """The design variables: ``k`` [N/m]."""
        return {"k": self.stiffness}

    @property
    def p(self) -> np.ndarray:
        """Parameter vector of the model Functions."""
        return self.params.vector(self.stiffness)

    @property
    def mesh_times(self) -> np.ndarray:
        """(N+1,) mesh times [s]."""
        return np.r_[0.0, np.cumsum(self.fractions)] * self.step_time

    @property
    def collocation_times(self) -> np.ndarray:
        edges = self.mesh_times
        h = np.diff(edges)
        return (edges[:-1, None] + h[:, None] * self.scheme.tau[None, 1:]).ravel()

    def interval_of(self, t: np.ndarray) -> np.ndarray:
        """Index of the interval holding each time (a mesh time starts the next interval)."""
        k = np.searchsorted(self.mesh_times, np.asarray(t, float), side="right") - 1
        return np.clip(k, 0, self.N - 1)

    # ------------------------------------------------------------- sampling
    def sample_states(self, t) -> np.ndarray:
        """(10, len(t)) states of the collocation polynomials at times t [s]."""
        return self.scheme.interpolate(self.mesh_times, self.X, self.Xc, t)

    def sample_inputs(self, t) -> np.ndarray:
        """(4, len(t)) inputs at times t: constant on each interval."""
        return self.U[:, self.interval_of(t)]

    def sample(self, t) -> dict[str, np.ndarray]:
        """Trajectory table at times t: states, inputs and the model's outputs.

        Returns
        -------
        dict
            Column name -> array (len(t),): ``t``, ``q1``..``q5``, ``dq1``..``dq5``,
            ``u1``..``u4``, spring and total leg forces, GRF, swing foot, hip,
            torso and CoM positions, actuator powers (docs/results.md's column table).
        """
        t = np.atleast_1d(np.asarray(t, float))
        X = self.sample_states(t)
        U = self.sample_inputs(t)
        n = t.size
        P = np.tile(self.p[:, None], n)
        stance = self.model.stance
        (xdot,) = evaluate_columns(stance.ode, X, U, P)
        named = dict(zip(stance.outputs.name_out(), evaluate_columns(stance.outputs, X, xdot, U, P)))
        table = {"t": t}
        for i, name in enumerate(stance.state_names):
            table[name] = X[i]
        for i, name in enumerate(stance.input_names):
            table[name] = U[i]
        table["spring_stance"], table["spring_swing"] = named["spring_force"]
        table["leg_force_stance"], table["leg_force_swing"] = named["leg_force"]
        table["grf_x"], table["grf_y"] = named["grf"]
        table["swing_foot_x"], table["swing_foot_y"] = named["swing_foot"]
        table["hip_x"], table["hip_y"] = named["hip"]
        table["torso_x"], table["torso_y"] = named["torso"]
        table["com_x"], table["com_y"] = named["com"]
        for i in range(4):
            table[f"power{i + 1}"] = named["power"][i]
        return table

    # ------------------------------------------------------------- the gait
    @property
    def step_length(self) -> float:
        """Horizontal stance-foot to swing-foot distance at impact [m]."""
        kin = self.model.kinematics(x=self.X[:, -1], p=self.p)
        return float(kin["swing_foot"][0])

    @property
    def speed(self) -> float:
        return self.step_length / self.step_time

    @property
    def x_plus(self) -> np.ndarray:
        """Relabelled post-impact state from the solved extended velocity (10,)."""
        return np.array(self.model.impact_post(self.X[:, -1], self.dqe_plus)[0]).ravel()

    @property
    def lifted_foot_velocity(self) -> np.ndarray:
        return self.dqe_plus[5:7].copy()
