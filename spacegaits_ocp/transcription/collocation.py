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
state polynomial (optionally time-scaled, ``h residual(x, xdot, u, p) = 0``, see
:meth:`PhaseGrid.interval_function`); continuity X[:, k+1] = x_k(1) (Legendre only); the residuals
that define A0 (and A1); and the caller's path constraints ``path(x, xdot, u, p)``
at every collocation point and interval end (values returned for bounding).

Everything that happens inside one interval is one SX Function
(:meth:`PhaseGrid.interval_function`), mapped over the N intervals: the MX graph of
the NLP stays a handful of nodes whatever N.  For a large model (more than
:data:`COMPOSED_INSTRUCTIONS` instructions in that Function) the interval is instead
composed of calls of one point Function at its collocation points and ends
(:meth:`PhaseGrid.point_function`, :meth:`PhaseGrid.composition`), whose derivatives
are generated and compiled once and composed by :class:`~.kernels.Composition`.  Measured on this machine (biped,
Radau 3, N = 30, J1, 75 iterations): expanded to SX (``expand=True``) the NLP
builds in 5.3 s and solves in 1.9 s; left as MX with the interval Function's
options of :data:`INTERVAL_FUNCTION_OPTIONS` it builds in 0.6 s and solves in
4.3 s (Hessian 2.6 s, Jacobian 0.65 s); with default options as MX, 17 s.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.transcription.kernels import (
    LARGE_FLAGS,
    Composition,
    Part,
    cached_library,
    compiled_kernel,
    record_library,
)
from spacegaits_ocp.transcription.nlp import NLP

SCHEMES = ("legendre", "radau")
#: Options of the interval Function.  Forward derivatives are disabled (on the
#: Function and on its derivatives), so CasADi computes directional derivatives from
#: the interval's explicit sparse SX Jacobian (``jac_<name>``, built once per
#: interval Function) instead of sweeping the SX graph once per direction: on the
#: biped (Radau 3, N = 30) this took IPOPT's Hessian evaluation from 0.22 s to
#: 0.035 s and the NLP build stays at 0.6 s for any N.
INTERVAL_FUNCTION_OPTIONS = {"cse": True, "enable_forward": False,
                             "der_options": {"enable_forward": False}}
MAX_DEGREE = 5
#: A phase whose interval Function would exceed this many SX instructions gets an interval Function
#: composed in MX of per-point Functions (:meth:`PhaseGrid.composed_interval_function`): the
#: derivatives of one point are generated and compiled once instead of once per point of the
#: interval (a large model's Hessian block then compiles in a fraction of the time).
COMPOSED_INSTRUCTIONS = 20_000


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
        (d+1,): quadrature weights on the collocation points, int_0^1 f = sum_j B[j] f(tau_j),
        B[0] = 0.
    """

    scheme: str
    degree: int
    tau: np.ndarray
    C: np.ndarray
    D: np.ndarray
    B: np.ndarray

    @classmethod
    def make(cls, scheme: str, degree: int) -> CollocationScheme:
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
        if not 1 <= degree <= MAX_DEGREE:
            raise ValueError(f"degree must be 1..{MAX_DEGREE}, got {degree}")
        return _scheme(cls, scheme, degree)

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

    def interpolate(self, mesh_times: np.ndarray, X: np.ndarray, Xc: np.ndarray, t) -> np.ndarray:
        """(nx, len(t)) states of the collocation polynomials at times t [s] (a mesh time starts
        the next interval); ``X`` (nx, N+1) at the mesh times, ``Xc`` (nx, N d) at the
        collocation points."""
        t = np.atleast_1d(np.asarray(t, float))
        N = len(mesh_times) - 1
        k = np.clip(np.searchsorted(mesh_times, t, side="right") - 1, 0, N - 1)
        h = np.diff(mesh_times)
        basis = self.basis((t - mesh_times[k]) / h[k])  # (n, d+1)
        d = self.degree
        out = np.empty((X.shape[0], t.size))
        for i, (kk, b) in enumerate(zip(k, basis)):
            out[:, i] = np.hstack([X[:, kk : kk + 1], Xc[:, kk * d : (kk + 1) * d]]) @ b
        return out


def free_parameters(n: int, p_constant: np.ndarray | None) -> list[int]:
    """Indices of the parameter entries that are not constants (NaN in ``p_constant``)."""
    if p_constant is None:
        return list(range(n))
    p_constant = np.asarray(p_constant, dtype=float)
    if p_constant.shape != (n,):
        raise ValueError(f"p_constant must have shape ({n},), got {p_constant.shape}")
    return [i for i in range(n) if np.isnan(p_constant[i])]


def _folded_parameters(n: int, p_constant: np.ndarray | None) -> tuple[ca.SX, ca.SX]:
    """(p_in, p): the symbol of the free parameter entries (n_free,) and the parameter vector (n,)
    with the constants of ``p_constant`` folded in."""
    free = free_parameters(n, p_constant)
    p_in = ca.SX.sym("p", len(free))
    entries = [ca.SX(float(p_constant[i])) for i in range(n)] if p_constant is not None else [None] * n
    for j, i in enumerate(free):
        entries[i] = p_in[j]
    return p_in, (ca.vertcat(*entries) if n else ca.SX.zeros(0))


@dataclass(frozen=True)
class GridScales:
    """Typical magnitudes (IPOPT scaling) of one phase's quantities, in their units.

    Attributes
    ----------
    x, xdot : numpy.ndarray
        (nx,) states and state derivatives.
    u : numpy.ndarray
        (nu,) inputs.
    residual : numpy.ndarray
        (nx,) rows of the implicit dynamics residual (e.g. forces for the rows of M qdd).
    """

    x: np.ndarray
    xdot: np.ndarray
    u: np.ndarray
    residual: np.ndarray

    @classmethod
    def unit(cls, phase: Phase) -> GridScales:
        return cls(np.ones(phase.nx), np.ones(phase.nx), np.ones(phase.nu), np.ones(phase.nx))


@dataclass
class PhaseGrid:
    """The collocated phase inside an :class:`NLP`: its symbolic blocks.

    Build with :meth:`build`.  ``X``, ``Xc``, ``U`` follow the module's Notation;
    ``h`` (1, N) MX interval lengths [s]; ``path_values`` (ng, n_eval) the caller's
    path Function at every evaluation point (collocation points first, interval by
    interval, then the interval starts, then (Legendre) the interval ends);
    ``integrand_values`` (nl, N d) the caller's integrand Function at the
    collocation points; ``weights`` (1, N d) their quadrature weights [s].
    """

    phase: Phase
    scheme: CollocationScheme
    fractions: np.ndarray
    T: ca.MX
    p: ca.MX
    X: ca.MX
    Xc: ca.MX
    U: ca.MX
    A0: ca.MX
    A1: ca.MX | None
    h: ca.MX
    path_values: ca.MX | None
    integrand_values: ca.MX | None
    weights: ca.MX

    @property
    def N(self) -> int:
        return len(self.fractions)

    @staticmethod
    def interval_function(phase: Phase, scheme: CollocationScheme, path: ca.Function | None,
                          integrand: ca.Function | None,
                          p_constant: np.ndarray | None = None,
                          time_scaled: bool = False) -> ca.Function:
        """SX Function of one interval.

        Inputs: ``x0`` (nx,) start state, ``xc`` (nx d,) collocation states (column-major
        (nx, d)), ``u`` (nu,), ``a0`` (nx,) start derivative, ``x1`` (nx,) end state and
        ``a1`` (nx,) end derivative (Legendre only; ignored for Radau), ``h`` interval
        length [s], ``p`` (n_free,) the entries of the parameter vector that are not in
        ``p_constant`` (all np of them when it is None).
        Outputs: ``dynamics`` (nx d,), ``start`` (nx,), ``end`` (nx,) residuals (``end`` and
        ``continuity`` (nx,) are zero for Radau), ``path`` (ng (d + 1 [+ 1]),),
        ``integrand`` (nl d,).

        ``p_constant`` (np,) holds the values of constant parameters (NaN where the entry
        is free): they are folded into the expressions, which shrinks the derivatives
        (biped, Radau 5: Hessian of one interval 123k -> 74k SX instructions).

        ``time_scaled``: the ``dynamics`` output is ``h residual(x_j, xdot_j, u, p)``, the
        same equations multiplied by h > 0, written without dividing by h.  It needs a
        residual affine in xdot, ``residual = A(x, u, p) xdot + b(x, u, p)``, so that
        ``h residual(x, D / h) = residual(x, D) - residual(x, 0) + h residual(x, 0)`` with
        D = h xdot = Xk C: the free interval length then enters bilinearly instead of as
        1/h (whose second derivatives grow like 1/h^3 on short phases).
        """
        nx, nu, d = phase.nx, phase.nu, scheme.degree
        x0 = ca.SX.sym("x0", nx)
        xc = ca.SX.sym("xc", nx * d)
        u = ca.SX.sym("u", nu)
        a0 = ca.SX.sym("a0", nx)
        x1 = ca.SX.sym("x1", nx)
        a1 = ca.SX.sym("a1", nx)
        h = ca.SX.sym("h")
        p_in, p = _folded_parameters(phase.np, p_constant)
        Xc = ca.reshape(xc, nx, d)
        Xk = ca.horzcat(x0, Xc)
        Xdot = Xk @ ca.DM(scheme.C[:, 1:]) / h
        res = phase.residual
        if time_scaled:
            xd_sym = ca.SX.sym("xd", nx)
            r_sym = res(x0, xd_sym, u, p)
            if ca.depends_on(ca.jacobian(r_sym, xd_sym), xd_sym):
                raise ValueError(f"time_scaled needs a residual affine in xdot ({phase.name} is not)")
            D = Xk @ ca.DM(scheme.C[:, 1:])  # h xdot at the collocation points
            dyn = ca.vertcat(*[res(Xc[:, j], D[:, j], u, p) - res(Xc[:, j], ca.SX.zeros(nx), u, p)
                               + h * res(Xc[:, j], ca.SX.zeros(nx), u, p) for j in range(d)])
        else:
            dyn = ca.vertcat(*[res(Xc[:, j], Xdot[:, j], u, p) for j in range(d)])
        start = res(x0, a0, u, p)
        radau = scheme.end_is_collocated
        end = ca.SX.zeros(nx) if radau else res(x1, a1, u, p)
        continuity = ca.SX.zeros(nx) if radau else x1 - Xk @ ca.DM(scheme.D)
        pts = [(Xc[:, j], Xdot[:, j]) for j in range(d)] + [(x0, a0)]
        if not radau:
            pts.append((x1, a1))
        pv = ca.vertcat(*[path(x, xd, u, p) for x, xd in pts]) if path is not None else ca.SX.zeros(0)
        iv = (ca.vertcat(*[integrand(Xc[:, j], Xdot[:, j], u, p) for j in range(d)])
              if integrand is not None else ca.SX.zeros(0))
        return ca.Function(
            f"{phase.name}_interval",
            [x0, xc, u, a0, x1, a1, h, p_in],
            [dyn, start, end, continuity, pv, iv],
            ["x0", "xc", "u", "a0", "x1", "a1", "h", "p"],
            ["dynamics", "start", "end", "continuity", "path", "integrand"],
            INTERVAL_FUNCTION_OPTIONS,
        )

    @staticmethod
    def point_function(phase: Phase, path: ca.Function | None, integrand: ca.Function | None,
                       p_constant: np.ndarray | None = None, time_scaled: bool = False) -> ca.Function:
        """SX Function of one point of an interval, the part of :meth:`interval_function` that
        :meth:`composition` calls at every point.

        ``<phase>_point(x, D, u, h, p) -> (dynamics, path, integrand)``: at a collocation point,
        ``D`` (nx,) = h xdot from the state polynomial, the (time-scaled) residual rows, the path
        and the integrand with xdot = D / h; at an interval's start (or end), with ``D`` the state
        derivative there and h = 1, the residual rows and the path.  ``p`` as in
        :meth:`interval_function`.
        """
        nx, nu = phase.nx, phase.nu
        x, D, u, h = ca.SX.sym("x", nx), ca.SX.sym("D", nx), ca.SX.sym("u", nu), ca.SX.sym("h")
        p_in, p = _folded_parameters(phase.np, p_constant)
        res = phase.residual
        xdot = D / h
        if time_scaled:
            zero = ca.SX.zeros(nx)
            dyn = res(x, D, u, p) - res(x, zero, u, p) + h * res(x, zero, u, p)
        else:
            dyn = res(x, xdot, u, p)
        pv = path(x, xdot, u, p) if path is not None else ca.SX.zeros(0)
        iv = integrand(x, xdot, u, p) if integrand is not None else ca.SX.zeros(0)
        return ca.Function(f"{phase.name}_point", [x, D, u, h, p_in], [dyn, pv, iv], ["x", "D", "u", "h", "p"],
                           ["dynamics", "path", "integrand"], INTERVAL_FUNCTION_OPTIONS)

    @staticmethod
    def composition(phase: Phase, scheme: CollocationScheme, point: ca.Function,
                    library: Path | None = None) -> Composition:
        """The interval of :meth:`interval_function` as a :class:`~.kernels.Composition` of calls of
        the Function of :meth:`point_function` (``library``: its compiled library, or None) at every
        collocation point and at the start (and, Legendre, the end), the continuity rows linear."""
        nx, nu, d, npf = phase.nx, phase.nu, scheme.degree, point.size1_in(4)
        radau = scheme.end_is_collocated
        ng, nl = point.size1_out(1), point.size1_out(2)
        npts = d + (1 if radau else 2)
        # stacked inputs z = [x0, xc, u, a0, x1, a1, h, p] and outputs
        # y = [dynamics, start, end, continuity, path, integrand]
        zo = dict(zip(("x0", "xc", "u", "a0", "x1", "a1", "h", "p"),
                      np.cumsum([0, nx, nx * d, nu, nx, nx, nx, 1])))
        nz = int(zo["p"]) + npf
        yo = dict(zip(("dynamics", "start", "end", "continuity", "path", "integrand"),
                      np.cumsum([0, nx * d, nx, nx, nx, ng * npts])))
        ny = int(yo["integrand"]) + nl * d

        n_in, n_out = 2 * nx + nu + 1 + npf, nx + ng + nl

        def select(rows: list[tuple[int, int, float]], n_rows: int, n_cols: int) -> ca.DM:
            r, c, v = zip(*rows) if rows else ((), (), ())
            return ca.DM.triplet(list(r), list(c), ca.DM(list(v)), n_rows, n_cols)

        def block(row0: int, col0: int, n: int, value: float = 1.0) -> list[tuple[int, int, float]]:
            return [(row0 + i, int(col0) + i, value) for i in range(n)]

        def x_k(r: int) -> int:  # offset in z of the state polynomial's node r (0: x0)
            return int(zo["x0"]) if r == 0 else int(zo["xc"]) + (r - 1) * nx

        parts = []
        for j in range(d):
            T = block(0, zo["xc"] + j * nx, nx)
            for r in range(d + 1):
                if scheme.C[r, j + 1] != 0.0:
                    T += block(nx, x_k(r), nx, float(scheme.C[r, j + 1]))
            T += block(2 * nx, zo["u"], nu) + block(2 * nx + nu, zo["h"], 1) + block(2 * nx + nu + 1, zo["p"], npf)
            P = (block(j * nx, 0, nx) + block(int(yo["path"]) + j * ng, nx, ng)
                 + block(int(yo["integrand"]) + j * nl, nx + ng, nl))
            parts.append(Part(point, library, select(T, n_in, nz), select(P, ny, n_out), ca.DM(n_in, 1)))
        ends = [("x0", "a0", "start", d)] + ([] if radau else [("x1", "a1", "end", d + 1)])
        h_one = ca.DM.triplet([2 * nx + nu], [0], ca.DM(1.0), n_in, 1)
        for xs, xd, out, k in ends:
            T = block(0, zo[xs], nx) + block(nx, zo[xd], nx) + block(2 * nx, zo["u"], nu) + \
                block(2 * nx + nu + 1, zo["p"], npf)
            P = block(int(yo[out]), 0, nx) + block(int(yo["path"]) + k * ng, nx, ng)
            parts.append(Part(point, library, select(T, n_in, nz), select(P, ny, n_out), h_one))
        L = []
        if not radau:  # continuity = x1 - sum_r D[r] x_k(r)
            L = block(int(yo["continuity"]), zo["x1"], nx)
            for r in range(d + 1):
                if scheme.D[r] != 0.0:
                    L += block(int(yo["continuity"]), x_k(r), nx, -float(scheme.D[r]))
        return Composition(tuple(parts), select(L, ny, nz))

    @staticmethod
    def composed_interval_function(phase: Phase, scheme: CollocationScheme, composition: Composition) -> ca.Function:
        """The MX Function of ``composition`` with the inputs and outputs of :meth:`interval_function`."""
        nx, nu, d = phase.nx, phase.nu, scheme.degree
        part = composition.parts[0].function
        npf, ng, nl = part.size1_in(4), part.size1_out(1), part.size1_out(2)
        npts = d + (1 if scheme.end_is_collocated else 2)
        return composition.function(
            f"{phase.name}_interval", ["x0", "xc", "u", "a0", "x1", "a1", "h", "p"],
            [nx, nx * d, nu, nx, nx, nx, 1, npf], ["dynamics", "start", "end", "continuity", "path", "integrand"],
            [nx * d, nx, nx, nx, ng * npts, nl * d])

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
        path: ca.Function | None = None,
        integrand: ca.Function | None = None,
        prefix: str | None = None,
        scales: GridScales | None = None,
        p_constant: np.ndarray | None = None,
        compile: bool = False,
        time_scaled: bool = False,
        duration_scale: float | None = None,
    ) -> PhaseGrid:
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
        path : casadi.Function, optional
            ``path(x, xdot, u, p) -> g`` (ng,), evaluated at every collocation point and
            interval end; the caller bounds :attr:`path_values`.
        integrand : casadi.Function, optional
            ``integrand(x, xdot, u, p) -> l`` (nl,), evaluated at the collocation points.
        prefix : str, optional
            Block-name prefix; default the phase name.
        scales : GridScales, optional
            Typical magnitudes of states, derivatives, inputs and residual rows (IPOPT
            scaling); default 1.
        p_constant : numpy.ndarray, optional
            (np,) values of the entries of ``p`` that are constants, NaN where the entry
            depends on decision variables; the constants are folded into the interval
            Function (they must equal the corresponding entries of ``p``).
        compile : bool
            Use the interval Function compiled to C (:mod:`.kernels`, cached on disk; the
            SX Function when no compiler is found).
        time_scaled : bool
            Collocation rows ``h residual`` instead of ``residual`` (see
            :meth:`interval_function`; needs a residual affine in xdot).
        duration_scale : float, optional
            With ``time_scaled``: a typical duration T [s]; the rows of interval k are then
            scaled by ``scales.residual * duration_scale * fractions[k]`` (a typical h_k).
            None: by ``scales.residual`` alone (h in seconds).
        """
        prefix = prefix or phase.name
        sc = scales or GridScales.unit(phase)
        fractions = np.asarray(fractions, dtype=float)
        N, d, nx, nu = len(fractions), scheme.degree, phase.nx, phase.nu
        xlb, xub = (np.asarray(b, dtype=float) for b in x_bounds)
        ulb, uub = (np.asarray(b, dtype=float) for b in u_bounds)
        radau = scheme.end_is_collocated

        n_mesh_vars = 1 if radau else N + 1
        Xm = nlp.variable(f"{prefix}.X", (nx, n_mesh_vars), np.tile(xlb[:, None], n_mesh_vars),
                          np.tile(xub[:, None], n_mesh_vars), scale=sc.x)
        Xc = nlp.variable(f"{prefix}.Xc", (nx, N * d), np.tile(xlb[:, None], N * d),
                          np.tile(xub[:, None], N * d), scale=sc.x)
        U = nlp.variable(f"{prefix}.U", (nu, N), np.tile(ulb[:, None], N), np.tile(uub[:, None], N),
                         scale=sc.u)
        A0 = nlp.variable(f"{prefix}.A0", (nx, N), scale=sc.xdot)
        A1 = None if radau else nlp.variable(f"{prefix}.A1", (nx, N), scale=sc.xdot)
        if radau:
            # Mesh point k+1 is the last collocation point of interval k.
            X = ca.horzcat(Xm[:, 0], Xc[:, d - 1 :: d])
        else:
            X = Xm
        h = T * ca.DM(fractions).T  # (1, N)

        F, library = _interval_kernel(phase, scheme, path, integrand, p_constant, time_scaled, compile)
        p_free = p[free_parameters(phase.np, p_constant)] if phase.np else p
        dyn, start, end, cont, pv, iv = nlp.kernel_map(
            F, N, [X[:, :N], ca.reshape(Xc, nx * d, N), U, A0, X[:, 1:],
                   A1 if A1 is not None else ca.MX.zeros(nx, N), h, p_free], reduced=[7], library=library)
        dyn_scale = np.tile(sc.residual, d)
        if time_scaled and duration_scale is not None:
            dyn_scale = np.outer(dyn_scale, duration_scale * fractions).ravel(order="F")
        nlp.constraint(f"{prefix}.dynamics", dyn, 0, 0, scale=dyn_scale)
        nlp.constraint(f"{prefix}.start_derivative", start, 0, 0, scale=sc.residual)
        if not radau:
            nlp.constraint(f"{prefix}.end_derivative", end, 0, 0, scale=sc.residual)
            nlp.constraint(f"{prefix}.continuity", cont, 0, 0, scale=sc.x)
        npts = d + (1 if radau else 2)
        path_values = None
        if path is not None:
            ng = path.size1_out(0)
            # (ng npts, N) -> (ng, npts N): point-major within each interval.
            path_values = ca.reshape(pv, ng, npts * N)
        integrand_values = None
        if integrand is not None:
            integrand_values = ca.reshape(iv, integrand.size1_out(0), d * N)
        B = ca.DM(scheme.B[1:]).T  # (1, d)
        weights = ca.reshape(B.T @ h, 1, d * N)
        return cls(phase=phase, scheme=scheme, fractions=fractions, T=T, p=p, X=X, Xc=Xc, U=U, A0=A0,
                   A1=A1, h=h, path_values=path_values, integrand_values=integrand_values,
                   weights=weights)

    # ----- numeric helpers on a solved grid -----
    def times(self, T: float) -> dict[str, np.ndarray]:
        """Times [s] of mesh points (N+1,) and collocation points (N d,) for duration T."""
        edges = np.r_[0.0, np.cumsum(self.fractions)] * T
        h = np.diff(edges)
        tc = (edges[:-1, None] + h[:, None] * self.scheme.tau[None, 1:]).ravel()
        return {"mesh": edges, "collocation": tc}

    def path_point_fractions(self) -> np.ndarray:
        """(npts N,) normalised time t / T of each column of :attr:`path_values`: per interval its
        d collocation points, then its start (then, Legendre, its end)."""
        start = np.r_[0.0, np.cumsum(self.fractions)[:-1]]
        taus = np.r_[self.scheme.tau[1:], 0.0, [] if self.scheme.end_is_collocated else [1.0]]
        return (start[:, None] + np.outer(self.fractions, taus)).ravel()


@cache
def _scheme(cls, scheme: str, degree: int) -> CollocationScheme:
    """:meth:`CollocationScheme.make`, once per process for each (scheme, degree): its arrays are
    read-only and shared."""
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
    # Quadrature on the d collocation points alone (Gauss: exact to degree 2d - 1,
    # Radau: 2d - 2); the start point carries no weight.
    for r in range(1, degree + 1):
        basis = np.poly1d([1.0])
        for s in range(1, degree + 1):
            if s != r:
                basis *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        B[r] = np.polyint(basis)(1.0)
    for a in (tau, C, D, B):
        a.flags.writeable = False
    return cls(scheme=scheme, degree=degree, tau=tau, C=C, D=D, B=B)


#: How many interval Functions :func:`_interval_kernel` keeps.
KERNEL_CACHE_SIZE = 16
_KERNELS: OrderedDict[str, tuple[ca.Function, Path | None]] = OrderedDict()


def _interval_kernel(phase: Phase, scheme: CollocationScheme, path, integrand, p_constant, time_scaled: bool,
                     compile: bool) -> tuple[ca.Function, Path | Composition | None]:
    """:meth:`PhaseGrid.interval_function` and, with ``compile``, its compiled library (else
    None), by content: the phase's residual, ``path`` and ``integrand`` (serialised), the scheme,
    the constant parameters and the flags.  None of them depends on the mesh, so a refined mesh
    or another design value reuses the Function instead of building and hashing it again."""
    h = hashlib.sha1()
    for f in (phase.residual, path, integrand):
        h.update(b"-" if f is None else f.serialize().encode())
        h.update(b"|")
    composed = composed_interval(phase, scheme)
    h.update(f"{phase.name}|{scheme.scheme}|{scheme.degree}|{time_scaled}|{compile}|{composed}|".encode())
    h.update(b"-" if p_constant is None else np.asarray(p_constant, float).tobytes())
    key = h.hexdigest()
    if key in _KERNELS:
        _KERNELS.move_to_end(key)
        return _KERNELS[key]
    if composed:
        composition = _composition(phase, scheme, path, integrand, p_constant, time_scaled, compile, key)
        return _remember(key, (PhaseGrid.composed_interval_function(phase, scheme, composition), composition))
    # a library compiled by an earlier process for the same content: load it without building
    # (and serialising, hashing) the SX interval Function again
    hit = cached_library(key) if compile else None
    if hit is not None:
        F, library = hit
    else:
        F = PhaseGrid.interval_function(phase, scheme, path, integrand, p_constant, time_scaled=time_scaled)
        library = None
        if compile:
            F, info = compiled_kernel(F)
            library = info.path
            if library is not None:
                record_library(key, F.name(), library)
    return _remember(key, (F, library))


def _remember(key: str, kernel: tuple[ca.Function, Path | None]) -> tuple[ca.Function, Path | None]:
    _KERNELS[key] = kernel
    if len(_KERNELS) > KERNEL_CACHE_SIZE:
        _KERNELS.popitem(last=False)
    return kernel


def composed_interval(phase: Phase, scheme: CollocationScheme) -> bool:
    """Whether the phase's interval Function is composed of point Functions: when its SX Function
    would exceed :data:`COMPOSED_INSTRUCTIONS` instructions (estimated as the residual's times the
    points where it is evaluated)."""
    points = scheme.degree + (1 if scheme.end_is_collocated else 2)
    return phase.residual.n_instructions() * points > COMPOSED_INSTRUCTIONS


def _composition(phase, scheme, path, integrand, p_constant, time_scaled, compile, key) -> Composition:
    """:meth:`PhaseGrid.composition` of the point Function, compiled with
    :data:`~.kernels.LARGE_FLAGS` when ``compile`` (recorded in the kernel index under ``key``)."""
    hit = cached_library(key) if compile else None
    if hit is None:
        point = PhaseGrid.point_function(phase, path, integrand, p_constant, time_scaled=time_scaled)
        library = None
        if compile:
            point, info = compiled_kernel(point, LARGE_FLAGS)
            library = info.path
            if library is not None:
                record_library(key, point.name(), library)
        hit = (point, library)
    return PhaseGrid.composition(phase, scheme, *hit)
