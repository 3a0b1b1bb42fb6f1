"""Direct collocation of one phase on a mesh of intervals.

Notation
--------
N        number of mesh intervals of the phase; ``fractions`` (N,) their lengths
         as fractions of the phase duration T [s], summing to 1; h_k = T fractions[k].
d        collocation degree (1..5); tau (d+1,) the points on [0, 1], tau_0 = 0,
         tau_1..tau_d the Legendre or Radau roots (Radau: tau_d = 1).
nx, nu   state and input sizes of the phase; np size of the parameter vector p.
X        (nx, N+1) states at the mesh points; x(0) = X[:, 0], x(T) = X[:, N].
Xc       (nx, N d) states at the collocation points, interval k in columns
         k d .. k d + d - 1.  With Radau, X[:, k+1] is the same variable as the
         last collocation point of interval k.
U        (nu, N) inputs, constant on each interval (the controls that the
         re-integration in ``simulate/reintegrate.py`` applies).
A0       (nx, N) state derivatives at the start of each interval with that
         interval's input (and A1, (nx, N), at each interval's end for Legendre),
         implicit variables that let path constraints hold where the control
         jumps, not only at the collocation points.

Decision-vector order contributed by one phase (blocks named ``<phase>.X``,
``<phase>.Xc``, ``<phase>.U``, ``<phase>.A0``, ``<phase>.A1``): X (column-major),
Xc, U, A0, [A1].  The duration T and the parameters belong to the caller.

Constraints contributed: for every collocation point the implicit dynamics
``residual(x, xdot, u, p) = 0`` with xdot from the derivative of the interval's
state polynomial; continuity X[:, k+1] = x_k(1) (Legendre only); and the
residuals that define A0 (and A1).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.transcription.nlp import NLP

SCHEMES = ("legendre", "radau")
MAX_DEGREE = 5


@dataclass(frozen=True)
class CollocationScheme:
    """Collocation points and the coefficients of the interpolating polynomials.

    Attributes
    ----------
    scheme : str
        ``"legendre"`` or ``"radau"``.
    degree : int
        d, number of collocation points per interval.
    tau : numpy.ndarray
        (d+1,) points on [0, 1], tau[0] = 0.
    C : numpy.ndarray
        (d+1, d+1): derivative of the Lagrange basis, dx/dtau(tau_j) = sum_r C[r, j] x_r.
    D : numpy.ndarray
        (d+1,): basis at tau = 1, x(1) = sum_r D[r] x_r.
    B : numpy.ndarray
        (d+1,): quadrature weights, int_0^1 f = sum_j B[j] f(tau_j) (B[0] = 0).
    """

    scheme: str
    degree: int
    tau: np.ndarray
    C: np.ndarray
    D: np.ndarray
    B: np.ndarray

    @classmethod
    def make(cls, scheme: str, degree: int) -> "CollocationScheme":
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
        if not 1 <= degree <= MAX_DEGREE:
            raise ValueError(f"degree must be 1..{MAX_DEGREE}, got {degree}")
        tau = np.r_[0.0, ca.collocation_points(degree, scheme)]
        C = np.zeros((degree + 1, degree + 1))
        D = np.zeros(degree + 1)
        B = np.zeros(degree + 1)
        for r in range(degree + 1):
            basis = np.poly1d([1.0])
            for s in range(degree + 1):
                if s != r:
                    basis *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            D[r] = basis(1.0)
            dbasis = np.polyder(basis)
            C[r, :] = dbasis(tau)
            B[r] = np.polyint(basis)(1.0)
        return cls(scheme=scheme, degree=degree, tau=tau, C=C, D=D, B=B)

    def basis(self, s: np.ndarray) -> np.ndarray:
        """Lagrange basis values (len(s), d+1) at local times s in [0, 1]."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        out = np.ones((s.size, self.degree + 1))
        for r in range(self.degree + 1):
            for q in range(self.degree + 1):
                if q != r:
                    out[:, r] *= (s - self.tau[q]) / (self.tau[r] - self.tau[q])
        return out

    @property
    def end_is_collocated(self) -> bool:
        return self.scheme == "radau"


@dataclass
class EvalPoints:
    """Where path constraints and integrands are evaluated.

    Attributes
    ----------
    x, xdot : casadi.MX
        (nx, n) states and state derivatives at the n points.
    u : casadi.MX
        (nu, n) the inputs acting there.
    kind : list of str
        ``"collocation"``, ``"start"`` or ``"end"`` for each point.
    """

    x: ca.MX
    xdot: ca.MX
    u: ca.MX
    kind: list


@dataclass
class PhaseGrid:
    """The collocated phase inside an :class:`NLP`: its symbolic blocks.

    Build with :meth:`build`.  ``X``, ``Xc``, ``Xdot_c``, ``U`` follow the module's
    Notation; ``h`` (N,) MX interval lengths [s].
    """

    phase: Phase
    scheme: CollocationScheme
    fractions: np.ndarray
    T: ca.MX
    p: ca.MX
    X: ca.MX
    Xc: ca.MX
    Xdot_c: ca.MX
    U: ca.MX
    A0: ca.MX
    A1: ca.MX | None
    h: ca.MX

    @property
    def N(self) -> int:
        return len(self.fractions)

    @classmethod
    def build(
        cls,
        nlp: NLP,
        phase: Phase,
        scheme: CollocationScheme,
        fractions: np.ndarray,
        T: ca.MX,
        p: ca.MX,
        x_bounds: tuple[np.ndarray, np.ndarray],
        u_bounds: tuple[np.ndarray, np.ndarray],
        prefix: str | None = None,
    ) -> "PhaseGrid":
        """Declare the phase's variables and its collocation constraints.

        Parameters
        ----------
        nlp : NLP
            Where variables and constraints are registered.
        phase : Phase
            The phase's Functions.
        scheme : CollocationScheme
        fractions : numpy.ndarray
            (N,) interval lengths as fractions of T.
        T : casadi.MX
            Phase duration [s] (a decision variable or a constant).
        p : casadi.MX
            (np,) parameter vector (may contain decision variables such as k).
        x_bounds, u_bounds : tuple of numpy.ndarray
            Lower and upper bounds (nx,), (nu,) applied at every point.
        prefix : str, optional
            Block-name prefix; default the phase name.
        """
        prefix = prefix or phase.name
        fractions = np.asarray(fractions, dtype=float)
        N, d, nx, nu = len(fractions), scheme.degree, phase.nx, phase.nu
        xlb, xub = (np.asarray(b, dtype=float) for b in x_bounds)
        ulb, uub = (np.asarray(b, dtype=float) for b in u_bounds)
        radau = scheme.end_is_collocated

        n_mesh_vars = 1 if radau else N + 1
        Xm = nlp.variable(f"{prefix}.X", (nx, n_mesh_vars), np.tile(xlb[:, None], n_mesh_vars),
                          np.tile(xub[:, None], n_mesh_vars))
        Xc = nlp.variable(f"{prefix}.Xc", (nx, N * d), np.tile(xlb[:, None], N * d),
                          np.tile(xub[:, None], N * d))
        U = nlp.variable(f"{prefix}.U", (nu, N), np.tile(ulb[:, None], N), np.tile(uub[:, None], N))
        A0 = nlp.variable(f"{prefix}.A0", (nx, N))
        A1 = None if radau else nlp.variable(f"{prefix}.A1", (nx, N))
        if radau:
            # Mesh point k+1 is the last collocation point of interval k.
            X = ca.horzcat(Xm[:, 0], Xc[:, d - 1 :: d])
        else:
            X = Xm

        h = T * ca.DM(fractions).T  # (1, N)
        C = ca.DM(scheme.C)
        xdot_cols = []
        for k in range(N):
            Xk = ca.horzcat(X[:, k], Xc[:, k * d : (k + 1) * d])
            xdot_cols.append(Xk @ C[:, 1:] / h[k])
            if not radau:
                nlp.constraint(f"{prefix}.continuity", X[:, k + 1] - Xk @ ca.DM(scheme.D), 0, 0)
        Xdot_c = ca.horzcat(*xdot_cols)
        U_c = ca.repmat(U, d, 1).reshape((nu, N * d))
        res = phase.residual.map(N * d)(Xc, Xdot_c, U_c, ca.repmat(p, 1, N * d))
        nlp.constraint(f"{prefix}.dynamics", res, 0, 0)
        res0 = phase.residual.map(N)(X[:, :N], A0, U, ca.repmat(p, 1, N))
        nlp.constraint(f"{prefix}.start_derivative", res0, 0, 0)
        if A1 is not None:
            res1 = phase.residual.map(N)(X[:, 1:], A1, U, ca.repmat(p, 1, N))
            nlp.constraint(f"{prefix}.end_derivative", res1, 0, 0)
        return cls(phase=phase, scheme=scheme, fractions=fractions, T=T, p=p, X=X, Xc=Xc,
                   Xdot_c=Xdot_c, U=U, A0=A0, A1=A1, h=h)

    def eval_points(self) -> EvalPoints:
        """All points where path constraints are imposed."""
        N, d = self.N, self.scheme.degree
        nu = self.phase.nu
        U_c = ca.repmat(self.U, d, 1).reshape((nu, N * d))
        xs = [self.Xc, self.X[:, :N]]
        xds = [self.Xdot_c, self.A0]
        us = [U_c, self.U]
        kind = ["collocation"] * (N * d) + ["start"] * N
        if self.A1 is not None:
            xs.append(self.X[:, 1:])
            xds.append(self.A1)
            us.append(self.U)
            kind += ["end"] * N
        return EvalPoints(ca.horzcat(*xs), ca.horzcat(*xds), ca.horzcat(*us), kind)

    def quadrature_weights(self) -> ca.MX:
        """(1, N d) weights w such that int_0^T f dt ~ sum_j w_j f(collocation point j)."""
        B = ca.DM(self.scheme.B[1:]).T  # (1, d)
        return ca.horzcat(*[self.h[k] * B for k in range(self.N)])

    def map_outputs(self, x: ca.MX, xdot: ca.MX, u: ca.MX) -> dict[str, ca.MX]:
        """Phase outputs at the columns of x, xdot, u: name -> (size, n)."""
        n = x.shape[1]
        vals = self.phase.outputs.map(n)(x, xdot, u, ca.repmat(self.p, 1, n))
        return dict(zip(self.phase.outputs.name_out(), vals))

    # ----- numeric helpers on a solved grid -----
    def times(self, T: float) -> dict[str, np.ndarray]:
        """Times [s] of mesh points (N+1,) and collocation points (N d,) for duration T."""
        edges = np.r_[0.0, np.cumsum(self.fractions)] * T
        h = np.diff(edges)
        tc = (edges[:-1, None] + h[:, None] * self.scheme.tau[None, 1:]).ravel()
        return {"mesh": edges, "collocation": tc}
