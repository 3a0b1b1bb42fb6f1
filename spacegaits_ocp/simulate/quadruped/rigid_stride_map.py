"""The open-loop apex-to-apex map of the rigid-contact model, linearised numerically.

The independent check of :mod:`spacegaits_ocp.analysis.monodromy`: no collocation equation
and no variational equation enters.  The stride is played open loop on rigid ground exactly as
the multipliers there define it: in each phase of the stride the optimal torques as functions
of the phase time (constant on each of the phase's mesh intervals, the last one held beyond
the phase's optimal duration), the phase's ``ode(x, u, p)`` integrated by scipy's DOP853
(tolerance :data:`RTOL`, restarted at every input jump), and each phase ended where its
transition's event function (``touchdown_<leg>`` or ``liftoff_<leg>``) falls through zero
(located by the integrator), followed by the transition's map; the phase clock restarts there.

Poincare section: the apex of the apex flight (the vertical CoM velocity falls through 0 in
flight phase ``apex_phase``).  Section state ``z``: the flight state without the horizontal
position, then ``clock`` (the phase time of the apex flight at the apex [s]).  The map
``z0 -> z1`` runs from the apex to the next stride's apex; its Jacobian comes from central
differences at steps h and h / 2 combined by Richardson extrapolation (truncation O(h^4): a
strongly unstable stride, multiplier ~840 for the coronal pace, grows a perturbation that much
in one stride, and plain central differences at h = 1e-5 were off by 1 there).  Its multipliers are the stride map's plus two zeros: the section's (the image
lies on it) and the clock's (phase clocks restart at every event).  ``z0`` is the apex reached
by integrating the apex flight from its collocated start.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.fast_function import FastFunction

#: Relative and absolute tolerances of the integration (DOP853).
RTOL = 1e-12
ATOL = 1e-12
#: Relative central-difference step h (times max(1, |z_i|)); h and h / 2 are extrapolated.
STEP = 2e-6
#: A phase may last at most this multiple of its optimal duration (else the stride fails).
MAX_DURATION_FACTOR = 3.0


@dataclass
class RigidStrideMap:
    """Numerically linearised open-loop apex-to-apex map of the rigid-contact model.

    Attributes
    ----------
    state_names : list of str
        Components of z: the apex flight's state names without the horizontal position, then
        ``clock`` [s].
    z0, z1 : numpy.ndarray
        (n,) the apex state and its image one stride later.
    jacobian : numpy.ndarray
        (n, n) dz1/dz0.
    multipliers : numpy.ndarray
        (n,) complex eigenvalues of the Jacobian, by descending modulus.
    fixed_point_residual : float
        max |z1 - z0| (how far the collocated orbit is from the rigid model's periodic orbit).
    step : float
        Relative difference step h (differences at h and h / 2, extrapolated).
    """

    state_names: list
    z0: np.ndarray
    z1: np.ndarray
    jacobian: np.ndarray
    multipliers: np.ndarray
    fixed_point_residual: float
    step: float


class StrideFailed(RuntimeError):
    """A phase did not reach its event (or the apex was not reached)."""


class OpenLoopRigidStride:
    """The stride of a collocated gait played open loop on rigid ground (module docstring).

    Parameters
    ----------
    model : VirtualLegModel
    phases : sequence of VirtualLegPhase
        The stride's phases, in order.
    transitions : sequence of Transition
        The transition at the end of each phase.
    values : sequence
        Per phase ``mesh_times`` (N+1,) [s], ``U`` (nu, N) [N m], ``X`` (nx, N+1) and ``p`` (np,).
    apex_phase : int
        Index of the flight phase whose apex is the section.
    """

    def __init__(self, model, phases, transitions, values, apex_phase: int):
        if phases[apex_phase].stance_legs:
            raise ValueError(f"phase {apex_phase} ({phases[apex_phase].name}) is not a flight phase")
        self.model, self.phases, self.transitions, self.values = model, list(phases), list(transitions), list(values)
        self.apex_phase = apex_phase
        self._ode = [FastFunction(ph.ode) for ph in self.phases]
        self._maps = [FastFunction(tr.map) for tr in self.transitions]
        self._guards = []
        for ph, tr in zip(self.phases, self.transitions):
            fn = ph.touchdown if tr.event == "touchdown" else ph.liftoff
            self._guards.append((FastFunction(fn), fn.name_out().index(f"{tr.event}_{tr.legs[0]}")))
        ph = self.phases[apex_phase]
        x, p = ca.SX.sym("x", ph.nx), ca.SX.sym("p", ph.np)
        vel = ph.outputs(x=x, xdot=ca.SX.zeros(ph.nx), u=ca.SX.zeros(ph.nu), p=p)["com_velocity"]
        self._apex = FastFunction(ca.Function("apex_velocity", [x, p], [vel[model.vertical_axis]]))
        self.horizontal = list(ph.state_names).index(model.layout.horizontal)

    def run_phase(self, j: int, x: np.ndarray, p: np.ndarray, clock: float = 0.0, apex: bool = False):
        """Integrate phase j from phase time ``clock`` to its event (or, with ``apex``, to the
        apex): (state at the end (nx,), phase time at the end [s], ended at the apex)."""
        v = self.values[j]
        t_mesh = np.asarray(v.mesh_times, float)
        N = v.U.shape[1]
        ode = self._ode[j]
        guard, gi = self._guards[j]

        def g_event(t, y):
            return float(guard.call_nocopy(y, p)[gi][0])

        g_event.terminal, g_event.direction = True, -1.0

        def g_apex(t, y):
            return float(self._apex.call_nocopy(y, p)[0][0])

        g_apex.terminal, g_apex.direction = True, -1.0
        events = [g_event, g_apex] if apex else [g_event]
        t_end = t_mesh[-1] * MAX_DURATION_FACTOR
        k = int(np.clip(np.searchsorted(t_mesh, clock, side="right") - 1, 0, N - 1))
        t, y = float(clock), np.asarray(x, float).copy()
        while True:
            u = v.U[:, k]
            stop = t_mesh[k + 1] if k < N - 1 else t_end
            sol = solve_ivp(lambda _t, yy, u=u: ode.call_nocopy(yy, u, p)[0].copy(), (t, stop), y,
                            method="DOP853", rtol=RTOL, atol=ATOL, events=events)
            if sol.status == 1:
                hit = [i for i, te in enumerate(sol.t_events) if te.size]
                i = min(hit, key=lambda i: sol.t_events[i][0])
                return sol.y_events[i][0], float(sol.t_events[i][0]), i == 1
            if not sol.success or k == N - 1:
                raise StrideFailed(f"phase {j} ({self.phases[j].name}) did not reach its event")
            t, y, k = stop, sol.y[:, -1], k + 1

    def jump(self, j: int, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The transition map at the end of phase j: (x_post, p_post)."""
        out = self._maps[j](x, p)
        return out[0], out[1]

    def apex_state(self) -> tuple[np.ndarray, float]:
        """The apex reached from the collocated start of the apex flight: (x (nx,), clock [s])."""
        a = self.apex_phase
        x, clock, at_apex = self.run_phase(a, self.values[a].X[:, 0], np.asarray(self.values[a].p, float), apex=True)
        if not at_apex:
            raise StrideFailed(f"the apex flight (phase {a}) reaches its event before its apex")
        return x, clock

    def section(self, x: np.ndarray, clock: float) -> np.ndarray:
        """z of an apex state: the state without the horizontal position, then the clock."""
        return np.r_[np.delete(x, self.horizontal), clock]

    def stride(self, z: np.ndarray) -> np.ndarray:
        """z one stride after the apex state z (the horizontal position and the feet's entries
        of p as on the collocated orbit; they do not enter the map)."""
        a, n = self.apex_phase, len(self.phases)
        x = np.insert(np.asarray(z[:-1], float), self.horizontal, self.values[a].X[self.horizontal, 0])
        p = np.asarray(self.values[a].p, float).copy()
        x, _, _ = self.run_phase(a, x, p, clock=float(z[-1]))
        for step in range(1, n + 1):
            j_prev = (a + step - 1) % n
            x, p = self.jump(j_prev, x, p)
            j = (a + step) % n
            if j == a:
                x, clock, at_apex = self.run_phase(j, x, p, apex=True)
                if not at_apex:
                    raise StrideFailed(f"phase {a} reaches its event before the apex")
                return self.section(x, clock)
            x, _, _ = self.run_phase(j, x, p)
        raise AssertionError("unreachable")

    def state_names(self) -> list:
        names = list(self.phases[self.apex_phase].state_names)
        del names[self.horizontal]
        return names + ["clock"]


def linearise(stride: OpenLoopRigidStride, step: float = STEP) -> RigidStrideMap:
    """Central differences of the apex-to-apex map at the apex of the collocated orbit, at
    steps h and h / 2 (h = ``step`` max(1, |z_i|)), Richardson-extrapolated: (4 D(h / 2) - D(h)) / 3.

    Raises
    ------
    StrideFailed
        When a perturbed stride does not reach the next apex.
    """
    x, clock = stride.apex_state()
    z0 = stride.section(x, clock)
    z1 = stride.stride(z0)
    n = z0.size
    A = np.zeros((n, n))
    for i in range(n):
        diffs = []
        for dz in (step * max(1.0, abs(z0[i])), 0.5 * step * max(1.0, abs(z0[i]))):
            zp, zm = z0.copy(), z0.copy()
            zp[i] += dz
            zm[i] -= dz
            diffs.append((stride.stride(zp) - stride.stride(zm)) / (2 * dz))
        A[:, i] = (4.0 * diffs[1] - diffs[0]) / 3.0
    lam = np.linalg.eigvals(A)
    lam = lam[np.argsort(-np.abs(lam), kind="stable")]
    return RigidStrideMap(state_names=stride.state_names(), z0=z0, z1=z1, jacobian=A, multipliers=lam,
                          fixed_point_residual=float(np.max(np.abs(z1 - z0))), step=step)


__all__ = ["ATOL", "RTOL", "STEP", "OpenLoopRigidStride", "RigidStrideMap", "StrideFailed", "linearise"]
