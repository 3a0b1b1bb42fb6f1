"""Floquet multipliers of a collocated planar quadruped stride played open loop.

The gait is played open loop: in every phase the optimal torques are the NLP's own inputs as
functions of the phase time (constant on each mesh interval), and a phase ends at the event of
its transition (a touchdown: ``touchdown_<leg>(x, p) = 0``; a lift-off: ``liftoff_<leg>(x, p) =
0``, the model's :class:`~spacegaits_ocp.models.virtual_leg.VirtualLegPhase` Functions), where the
phase clock restarts.  The multipliers are the eigenvalues of the linearised stride map, computed
from the variational equations along the collocated trajectory.

Notation
--------
xi_j = (x_j, f)     augmented state of phase j: the phase's state x_j (nx_j,) and the four foot
                    entries f = (foot_a_h, foot_a_v, foot_b_h, foot_b_v) [m] of the parameter
                    vector p (constant within a phase, written by a touchdown map).
Phi_j               (n_j, n_j) state-transition matrix of phase j over its duration T_j, the
                    product of its intervals' matrices.  Each interval's matrix is the implicit
                    function theorem applied to the interval's collocation equations with the
                    input held (``G(Xc; x0, f) = [x0, Xc] C - h ode(Xc, u, p) = 0``,
                    ``x1 = [x0, Xc] D``): ``dXc = -G_Xc^-1 (G_x0 dx0 + G_f df)``.  This is the
                    exact derivative of the discretised dynamics that the NLP solved (the
                    collocation's residual form and this explicit form have the same solutions),
                    so it stays a smooth function of the NLP's variables (what a stability
                    constraint inside the NLP needs); an integrator's forward sensitivities would
                    linearise the continuous dynamics along a re-integrated trajectory instead.
J_j, G_j            Jacobian (n_{j+1}, n_j) of the transition map ``(x_post, p_post) =
                    map(x, p)`` at the end of phase j and gradient (1, n_j) of its event function,
                    both in augmented coordinates.
f-_j, f+_j          the vector fields (ode with the interval's input; 0 for the feet) just before
                    and just after the event.
S                   saltation matrix ``S = J + (f+ - J f-) G / (G f-)`` (:func:`saltation_matrix`):
                    a perturbation at a fixed time across an event.  With the phase clock
                    restarting at each event, the stride map compares states at the events,
                    where the next phase is at phase time 0: the event-to-event factor is S with
                    f+ = 0, ``E_j = J_j (I - f-_j G_j / (G_j f-_j))``.

Poincare section: the closing event's surface (the pre-event state of the transition that ends
the stride, last phase j = n - 1), so the stride map linearised on it is

    P = Pi_{n-1} Phi_{n-1} E_{n-2} Phi_{n-2} ... E_0 Phi_0 J_{n-1},
    Pi = I - f- G / (G f-),

on the coordinates that matter there (the last phase's state and its stance feet; an airborne
leg's foot entries are rewritten at its touchdown before anything reads them).  P maps into
ker G (the section's tangent space, dimension n - 1: the time shift is gone exactly), and the
translation along the ground (the horizontal coordinate and every stance foot's along-slope
entry) is an exact eigenvector of P with multiplier 1 (flat terrain in slope axes); both are
removed by writing P in an orthonormal basis of ker G whose first vector is the translation
(:func:`nontrivial_multipliers`).  The remaining n - 2 multipliers are those of any section of
the same orbit (an apex-to-apex map has them plus the multiplier 0 of the clock reset, see
:mod:`spacegaits_ocp.simulate.quadruped.rigid_stride_map`).

Not defined (:attr:`StrideMultipliers.reason` says why, the multipliers are None): a transition
with several legs at once (a pronk's double touchdown: a perturbation separates the events and
the stride map is only piecewise differentiable there), massless legs (an airborne leg without
inertia has no open-loop dynamics), a grazing event (the flow tangent to the event surface) and
models other than the planar two-VLeg ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.linalg import null_space
from scipy.optimize import linear_sum_assignment

from spacegaits_ocp.models.phase import Phase
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES, VirtualLegModel
from spacegaits_ocp.transcription.collocation import CollocationScheme

#: Entries of p carried as states of the augmented stride state (the stance feet) [m].
FOOT_ROLES = ("foot_a_h", "foot_a_v", "foot_b_h", "foot_b_v")
FOOT_INDEX = np.array([PARAM_ROLES.index(r) for r in FOOT_ROLES])

_INTERVAL_FUNCTIONS: dict = {}


@dataclass
class StrideMultipliers:
    """Multipliers of a stride's open-loop stride map (module docstring).

    Attributes
    ----------
    multipliers : numpy.ndarray or None
        (n - 2,) complex nontrivial multipliers, by descending modulus; None when not defined.
    reason : str
        Why they are not defined ("" when they are).
    section : str
        The Poincare section.
    map_matrix : numpy.ndarray or None
        (n - 2, n - 2) the stride map in the basis of the section without the translation.
    translation_residual : float
        max |P e - e| of the translation e (0 up to rounding: a check of the linearisation).
    phase_matrices, event_matrices : list of numpy.ndarray
        Phi_j (n_j, n_j) and E_j (n_{j+1}, n_j) per phase, in augmented coordinates.
    """

    multipliers: np.ndarray | None
    reason: str = ""
    section: str = ""
    map_matrix: np.ndarray | None = None
    translation_residual: float = float("nan")
    phase_matrices: list = field(default_factory=list, repr=False)
    event_matrices: list = field(default_factory=list, repr=False)

    @property
    def moduli(self) -> np.ndarray | None:
        """(n - 2,) |multipliers|, descending (None when not defined)."""
        return None if self.multipliers is None else np.abs(self.multipliers)

    @property
    def max_modulus(self) -> float | None:
        """Spectral radius of the stride map (None when not defined)."""
        return None if self.multipliers is None else float(np.abs(self.multipliers).max())

    def to_dict(self) -> dict:
        """``multipliers`` as [re, im] pairs, ``moduli``, ``max_modulus``, ``stable`` (all < 1),
        ``section``, ``method`` and ``reason`` (JSON-ready)."""
        m = self.multipliers
        return {
            "multipliers": None if m is None else [[float(z.real), float(z.imag)] for z in m],
            "moduli": None if m is None else [float(a) for a in np.abs(m)],
            "max_modulus": self.max_modulus,
            "stable": None if m is None else bool(self.max_modulus < 1.0),
            "section": self.section,
            "method": "variational equations of the collocated stride (implicit function theorem on each "
                      "interval's collocation equations, saltation at every event), inputs open loop by phase time",
            "reason": self.reason,
        }


def saltation_matrix(jump_jacobian: np.ndarray, f_minus: np.ndarray, f_plus: np.ndarray,
                     guard_gradient: np.ndarray) -> np.ndarray:
    """Saltation matrix ``S = J + (f+ - J f-) G / (G f-)`` of an event ``g(x) = 0``, ``x+ = Delta(x-)``.

    Parameters
    ----------
    jump_jacobian : numpy.ndarray
        (n+, n-) J = dDelta/dx at the pre-event state.
    f_minus, f_plus : numpy.ndarray
        (n-,) vector field before and (n+,) after the event [state units / s].
    guard_gradient : numpy.ndarray
        (n-,) G = dg/dx at the pre-event state.

    Returns
    -------
    numpy.ndarray
        (n+, n-): a perturbation just before the event at a fixed time, mapped to just after it.

    Raises
    ------
    ValueError
        When the flow is tangent to the guard (G f- = 0).
    """
    J = np.atleast_2d(np.asarray(jump_jacobian, float))
    fm, fp, G = (np.asarray(v, float).ravel() for v in (f_minus, f_plus, guard_gradient))
    rate = float(G @ fm)
    if abs(rate) <= 1e-14 * max(np.linalg.norm(G) * np.linalg.norm(fm), 1e-300):
        raise ValueError("the flow is tangent to the event surface (G f- = 0): no saltation matrix")
    return J + np.outer(fp - J @ fm, G) / rate


def _interval_function(phase: Phase, scheme: CollocationScheme) -> ca.Function:
    """``jac(x0, xc, u, p, h) -> (G_xc, G_x0, G_p)`` of one interval's collocation equations
    ``G = [x0, Xc] C[:, 1:] - h ode(Xc, u, p)`` (columns of Xc stacked), once per phase and scheme."""
    key = (id(phase.ode), scheme.scheme, scheme.degree)
    hit = _INTERVAL_FUNCTIONS.get(key)
    if hit is not None and hit[0] is phase.ode:
        return hit[1]
    nx, nu, np_, d = phase.nx, phase.nu, phase.np, scheme.degree
    x0, xc = ca.SX.sym("x0", nx), ca.SX.sym("xc", nx * d)
    u, p, h = ca.SX.sym("u", nu), ca.SX.sym("p", np_), ca.SX.sym("h")
    Xc = ca.reshape(xc, nx, d)
    D = ca.horzcat(x0, Xc) @ ca.DM(scheme.C[:, 1:])
    G = ca.vertcat(*[D[:, j] - h * phase.ode(Xc[:, j], u, p) for j in range(d)])
    fn = ca.Function(f"{phase.name}_interval_variations", [x0, xc, u, p, h],
                     [ca.jacobian(G, xc), ca.jacobian(G, x0), ca.jacobian(G, p)],
                     ["x0", "xc", "u", "p", "h"], ["G_xc", "G_x0", "G_p"])
    _INTERVAL_FUNCTIONS[key] = (phase.ode, fn)
    return fn


def phase_transition_matrix(phase: Phase, scheme: CollocationScheme, mesh_times: np.ndarray, X: np.ndarray,
                            Xc: np.ndarray, U: np.ndarray, p: np.ndarray,
                            carried: np.ndarray = FOOT_INDEX) -> np.ndarray:
    """State-transition matrix of a collocated phase over its duration, inputs held per interval.

    Parameters
    ----------
    phase : Phase
        Its ``ode(x, u, p)``.
    scheme : CollocationScheme
    mesh_times : numpy.ndarray
        (N+1,) phase-local mesh times [s].
    X, Xc : numpy.ndarray
        (nx, N+1) collocated states at the mesh points, (nx, N d) at the collocation points.
    U : numpy.ndarray
        (nu, N) inputs, constant per interval.
    p : numpy.ndarray
        (np,) the phase's parameter vector.
    carried : numpy.ndarray
        Indices of the entries of p carried as constant states (default the four foot entries).

    Returns
    -------
    numpy.ndarray
        (nx + nc, nx + nc) d(x(T), p_c) / d(x(0), p_c), nc = len(carried).
    """
    nx, d = phase.nx, scheme.degree
    N = U.shape[1]
    nc = len(carried)
    h = np.diff(np.asarray(mesh_times, float))
    fn = _interval_function(phase, scheme).map(N)
    xc = np.column_stack([Xc[:, k * d:(k + 1) * d].ravel(order="F") for k in range(N)])
    out = fn(X[:, :N], xc, U, np.tile(np.asarray(p, float)[:, None], N), h[None, :])
    G_xc, G_x0, G_p = (np.asarray(o) for o in out)
    nG = nx * d
    Dcoef = np.asarray(scheme.D, float)
    Phi = np.eye(nx + nc)
    for k in range(N):
        A = G_xc[:, k * nG:(k + 1) * nG]
        rhs = np.hstack([G_x0[:, k * nx:(k + 1) * nx], G_p[:, k * len(p):(k + 1) * len(p)][:, carried]])
        dXc = -np.linalg.solve(A, rhs)  # (nx d, nx + nc), collocation points stacked
        step = np.eye(nx + nc)
        step[:nx, :nx] = Dcoef[0] * np.eye(nx)
        step[:nx, nx:] = 0.0
        for j in range(d):
            step[:nx, :] += Dcoef[j + 1] * dXc[j * nx:(j + 1) * nx, :]
        Phi = step @ Phi
    return Phi


def _augmented(fn_jac: np.ndarray, nx: int, carried: np.ndarray) -> np.ndarray:
    """Columns (x, p[carried]) of a Jacobian with respect to (x, p)."""
    return np.hstack([fn_jac[:, :nx], fn_jac[:, nx:][:, carried]])


def _event_parts(phase, transition, vals):
    """(J, G, f-) of the transition at the end of a phase, in augmented coordinates."""
    nx, nc = phase.nx, len(FOOT_INDEX)
    x_end, u_end, p = vals.X[:, -1], vals.U[:, -1], np.asarray(vals.p, float)
    xs, ps = ca.SX.sym("x", nx), ca.SX.sym("p", phase.np)
    xp, pp = transition.map(xs, ps)[:2]
    jac = ca.Function("jump_jacobian", [xs, ps], [ca.jacobian(ca.vertcat(xp, pp[list(FOOT_INDEX)]),
                                                              ca.vertcat(xs, ps))])
    J = _augmented(np.asarray(jac(x_end, p)), nx, FOOT_INDEX)
    event_fn = phase.touchdown if transition.event == "touchdown" else phase.liftoff
    g = event_fn(x=xs, p=ps)[f"{transition.event}_{transition.legs[0]}"]
    G = _augmented(np.asarray(ca.Function("guard_gradient", [xs, ps], [ca.jacobian(g, ca.vertcat(xs, ps))])(
        x_end, p)), nx, FOOT_INDEX).ravel()
    f_minus = np.r_[np.asarray(phase.ode(x_end, u_end, p)).ravel(), np.zeros(nc)]
    return J, G, f_minus


def undefined_reason(model, phases: Sequence[Phase], transitions: Sequence) -> str:
    """Why the open-loop stride map has no multipliers ("" when it has)."""
    if not isinstance(model, VirtualLegModel):
        return f"model {getattr(model, 'name', model)!r}: the multipliers are computed for the planar models only"
    for j, tr in enumerate(transitions):
        if len(tr.legs) > 1:
            return (f"the {tr.event} of {' and '.join(tr.legs)} at the end of phase {j} ({phases[j].name}) is "
                    "simultaneous: a perturbation separates the events, so the stride map is not differentiable")
    return ""


def translation_vector(model: VirtualLegModel, phase) -> np.ndarray:
    """(nx + 4,) unit translation along the ground in augmented coordinates of ``phase``: the
    horizontal coordinate and the along-slope entries of its stance feet."""
    e = np.zeros(phase.nx + len(FOOT_INDEX))
    e[list(phase.state_names).index(model.layout.horizontal)] = 1.0
    for leg in phase.stance_legs:
        e[phase.nx + FOOT_ROLES.index(f"foot_{'ab'[model.legs.index(leg)]}_h")] = 1.0
    return e / np.linalg.norm(e)


def relevant_coordinates(model: VirtualLegModel, phase) -> np.ndarray:
    """Indices of the augmented coordinates of ``phase`` that the dynamics read: its state and
    its stance feet (an airborne leg's foot entries are rewritten at its touchdown)."""
    idx = list(range(phase.nx))
    for leg in phase.stance_legs:
        ab = "ab"[model.legs.index(leg)]
        idx += [phase.nx + FOOT_ROLES.index(f"foot_{ab}_h"), phase.nx + FOOT_ROLES.index(f"foot_{ab}_v")]
    return np.array(idx)


def nontrivial_multipliers(P: np.ndarray, G: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Multipliers of a stride map on a section without the time shift and the translation.

    Parameters
    ----------
    P : numpy.ndarray
        (n, n) the linearised stride map of the section's states, with range in ker G.
    G : numpy.ndarray
        (n,) normal of the section (the guard gradient).
    e : numpy.ndarray
        (n,) unit translation, in ker G and an eigenvector of P with multiplier 1.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, float)
        The (n - 2,) multipliers by descending modulus, the (n - 2, n - 2) map in the basis
        of ker G orthogonal to e, and max |P e - e|.
    """
    N = null_space(np.atleast_2d(G))  # (n, n - 1)
    rest = null_space(np.atleast_2d(e @ N))  # coordinates in N orthogonal to e
    W = N @ rest  # (n, n - 2), orthonormal, orthogonal to e and G
    A = W.T @ P @ W
    lam = np.linalg.eigvals(A)
    return lam[np.argsort(-np.abs(lam), kind="stable")], A, float(np.max(np.abs(P @ e - e)))


def stride_multipliers(model, scheme: CollocationScheme, phases: Sequence[Phase], transitions: Sequence,
                       values: Sequence) -> StrideMultipliers:
    """Multipliers of a collocated stride played open loop (module docstring).

    Parameters
    ----------
    model : VirtualLegModel
        The sagittal or coronal model.
    scheme : CollocationScheme
        The collocation of the solve.
    phases : sequence of VirtualLegPhase
        The stride's phases, in order.
    transitions : sequence of Transition
        The transition at the end of each phase (the last one closes the stride).
    values : sequence
        Per phase its numeric trajectory with ``mesh_times``, ``X``, ``Xc``, ``U``, ``p``
        (:class:`~spacegaits_ocp.transcription.multiphase.PhaseValues` or a stored
        ``PhaseRecord``).

    Returns
    -------
    StrideMultipliers
    """
    n = len(phases)
    last = phases[-1]
    section = (f"{transitions[-1].event} of {', '.join(transitions[-1].legs)} closing the stride "
               f"(end of phase {n - 1}, {last.name}); phase clocks restart at every event")
    reason = undefined_reason(model, phases, transitions)
    if not reason and all(float(values[0].p[PARAM_ROLES.index(r)]) == 0.0 for r in ("leg_mass", "leg_inertia")):
        reason = "massless legs: an airborne leg's angle has no open-loop dynamics (it is placed, not integrated)"
    if reason:
        return StrideMultipliers(None, reason=reason, section=section)
    try:
        Phis = [phase_transition_matrix(ph, scheme, v.mesh_times, v.X, v.Xc, v.U, v.p)
                for ph, v in zip(phases, values)]
    except np.linalg.LinAlgError as err:
        return StrideMultipliers(None, reason=f"singular collocation equations: {err}", section=section)
    Es = []
    for j in range(n):
        J, G, fm = _event_parts(phases[j], transitions[j], values[j])
        try:
            Es.append(saltation_matrix(J, fm, np.zeros(J.shape[0]), G))
        except ValueError as err:
            return StrideMultipliers(None, reason=f"event at the end of phase {j} ({phases[j].name}): {err}",
                                     section=section)
        if j == n - 1:
            J_close, G_close, f_close = J, G, fm
    # P = Pi_{n-1} Phi_{n-1} E_{n-2} ... E_0 Phi_0 J_{n-1}
    P = Phis[0] @ J_close
    for j in range(1, n):
        P = Phis[j] @ Es[j - 1] @ P
    P = (np.eye(P.shape[0]) - np.outer(f_close, G_close) / float(G_close @ f_close)) @ P
    r = relevant_coordinates(model, last)
    lam, A, res = nontrivial_multipliers(P[np.ix_(r, r)], G_close[r], translation_vector(model, last)[r])
    return StrideMultipliers(lam, section=section, map_matrix=A, translation_residual=res,
                             phase_matrices=Phis, event_matrices=Es)


def match_multipliers(reference: np.ndarray, other: np.ndarray) -> tuple[float, np.ndarray]:
    """Pair each reference multiplier with one of ``other`` (least total distance in the complex
    plane; ``other`` may have more, e.g. the zeros of a section's clock).

    Returns
    -------
    (float, numpy.ndarray)
        The largest |reference_i - other_match(i)| and the unmatched entries of ``other``.
    """
    a, b = np.asarray(reference, complex), np.asarray(other, complex)
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    if len(rows) < len(a):
        raise ValueError(f"{len(a)} reference multipliers, only {len(b)} to match")
    unmatched = np.delete(b, cols)
    return float(cost[rows, cols].max()) if len(a) else 0.0, unmatched


__all__ = [
    "FOOT_INDEX",
    "FOOT_ROLES",
    "StrideMultipliers",
    "match_multipliers",
    "nontrivial_multipliers",
    "phase_transition_matrix",
    "relevant_coordinates",
    "saltation_matrix",
    "stride_multipliers",
    "translation_vector",
    "undefined_reason",
]
