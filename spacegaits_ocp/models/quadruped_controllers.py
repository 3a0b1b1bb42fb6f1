"""Controllers of the quadruped's hip torques: feed-forward + flight PD, passive, stride feedback.

Used by the hybrid simulator (:mod:`spacegaits_ocp.simulate.quadruped.hybrid`); kept here,
beside the models, so that an NLP (stability inside the optimisation) can share them.

Controller (:class:`FeedForwardPD`)
    Per leg, by the leg's block (stance or air) and the normalised block time
    ``s = (t - t_event) / T_block`` (:mod:`spacegaits_ocp.models.quadruped_reference`):
    stance legs get the optimal hip torque at s (open loop); airborne legs get
    the optimal torque plus ``K_p (gamma_ref(s) - gamma) + K_d (gammadot_ref(s) - gammadot)``
    onto the optimal leg-angle trajectory, which ends at the optimal touchdown
    angle and is held there (``s > 1``).  The gains come from a natural
    frequency ``omega`` and damping ratio ``zeta`` of the leg about its hip:
    ``K_p = I_h omega^2``, ``K_d = 2 zeta omega I_h``, ``I_h = I_l + m_l l_l^2``.
    Blocks begin at the *simulated* touchdowns and lift-offs.

Stride feedback (:class:`StrideFeedback`)
    The seed's controller "calculates during each flight phase the leg
    touchdown angles and actuator torques for the upcoming stance phase".
    Here: at each apex of the apex flight, offsets of both legs' touchdown
    angles (blended into the PD reference from that instant) and constant
    offsets of their next stance torques, ``du = -K (z - z*)``, with ``K`` a
    discrete LQR gain (:func:`lqr_stride_feedback`) on the apex-to-apex map
    linearised about the optimal orbit (the linearisation is the simulator's:
    :func:`spacegaits_ocp.simulate.quadruped.run.design_stride_feedback`).  Without it
    the optimal Earth bound is open-loop unstable (largest multiplier ~5.6:
    feed-forward torques and flight PD alone fall or slip within ~12 strides).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from spacegaits_ocp.models.quadruped_reference import GaitReference


class FeedForwardPD:
    """Optimal torques as feed-forward per leg and block time, PD on airborne legs.

    Parameters
    ----------
    reference : GaitReference
    kp, kd : float
        PD gains [N m/rad], [N m s/rad].
    """

    def __init__(self, reference: GaitReference, kp: float, kd: float):
        self.reference = reference
        self.kp, self.kd = float(kp), float(kd)
        self.legs = reference.leg_names
        self._bp = {(leg, mode): reference.legs[leg].breakpoints(mode) for leg in self.legs
                    for mode in ("stance", "air")}
        self._refs = [(leg, reference.legs[leg]) for leg in self.legs]

    def next_breakpoint(self, t: float, modes: dict) -> float:
        """First time after t [s] where a reference torque or rate jumps (inf if none)."""
        best = math.inf
        for leg in self.legs:
            mode, t0 = modes[leg]
            for b in self._bp[(leg, mode)]:
                tb = t0 + b
                if tb > t + 1e-12:
                    best = min(best, tb)
                    break
        return best

    def torque(self, t: float, x: np.ndarray, angle_index: dict, modes: dict, offsets: dict | None = None
               ) -> np.ndarray:
        """(2,) hip torques [N m]; ``angle_index[leg]`` = (i_gamma, i_gamma_dot) in x, or None.

        ``offsets[leg] = (d_gamma, d_tau, s0)`` (stride feedback): ``d_tau`` [N m] is added
        to the stance torque, ``d_gamma`` [rad] to the air reference angle, blended in
        from air-block time ``s0`` to 1 (quintic smoothstep, so the reference stays C2).
        """
        tau = np.zeros(2)
        for j, (leg, ref) in enumerate(self._refs):
            mode, t0 = modes[leg]
            off = offsets.get(leg) if offsets else None
            if mode == "stance":
                tau[j] = ref.stance_torque((t - t0) / ref.stance_duration) + (off[1] if off else 0.0)
                continue
            s = (t - t0) / ref.air_duration
            g_ref, dg_ds = ref.air_angle(s)
            gd_ref = dg_ds / ref.air_duration if s <= 1.0 else 0.0
            if off and off[0]:
                s0 = off[2]
                r = min(max((s - s0) / (1.0 - s0), 0.0), 1.0) if s0 < 1.0 else 1.0
                b = r**3 * (10 - 15 * r + 6 * r * r)
                db = 30 * r * r * (1 - r) ** 2 / ((1.0 - s0) * ref.air_duration) if 0.0 < r < 1.0 else 0.0
                g_ref += off[0] * b
                gd_ref += off[0] * db
            ig, igd = angle_index[leg]
            tau[j] = ref.air_torque(s) + self.kp * (g_ref - x[ig]) + self.kd * (gd_ref - x[igd])
        return tau


class PassiveController:
    """tau = 0 (passive dynamics)."""

    def torque(self, t, x, angle_index, modes, offsets=None) -> np.ndarray:
        return np.zeros(2)

    def next_breakpoint(self, t: float, modes: dict) -> float:
        return math.inf


@dataclass
class StrideFeedback:
    """Discrete LQR on the apex-to-apex map: ``offsets = -K (z - z*)`` at each apex.

    Attributes
    ----------
    K : numpy.ndarray
        (4, n) gain; inputs ``(d_gamma_<leg a>, d_gamma_<leg b>, d_tau_<leg a>, d_tau_<leg b>)``.
    z_star : numpy.ndarray
        (n,) the apex state of the optimal orbit.
    limits : (float, float)
        |d_gamma| [rad], |d_tau| [N m] caps.
    A, B : numpy.ndarray
        The linearisation the gain was designed on.
    open_loop_moduli, closed_loop_moduli : numpy.ndarray
        |eig(A)|, |eig(A - B K)|, descending.
    """

    K: np.ndarray
    z_star: np.ndarray
    limits: tuple
    A: np.ndarray
    B: np.ndarray
    open_loop_moduli: np.ndarray
    closed_loop_moduli: np.ndarray

    def inputs(self, z: np.ndarray) -> np.ndarray:
        """(4,) stride inputs ``du = -K (z - z*)`` at the apex section state z (n,), capped
        at :attr:`limits` ([rad] for the two touchdown-angle offsets, [N m] for the torques)."""
        du = -self.K @ (z - self.z_star)
        du[:2] = np.clip(du[:2], -self.limits[0], self.limits[0])
        du[2:] = np.clip(du[2:], -self.limits[1], self.limits[1])
        return du


def stride_offsets(reference: GaitReference, t: float, modes: dict, du: np.ndarray) -> dict:
    """Per-leg offsets of :meth:`FeedForwardPD.torque` of the stride inputs applied at time t.

    Parameters
    ----------
    reference : GaitReference
    t : float
        Time of the apex [s].
    modes : dict
        leg -> (``"stance"`` | ``"air"``, time the block began [s]).
    du : numpy.ndarray
        (4,) ``(d_gamma (2,) [rad], d_tau (2,) [N m])`` in leg order.

    Returns
    -------
    dict
        leg -> ``(d_gamma, d_tau, s0)``, ``s0`` the air-block time of t (0 in stance),
        clipped to [0, 0.999], from which the angle offset is blended in.
    """
    offsets = {}
    for j, leg in enumerate(reference.leg_names):
        mode, t0 = modes[leg]
        s0 = (t - t0) / reference.legs[leg].air_duration if mode == "air" else 0.0
        offsets[leg] = (float(du[j]), float(du[2 + j]), min(max(s0, 0.0), 0.999))
    return offsets


def lqr_stride_feedback(A: np.ndarray, B: np.ndarray, z_star: np.ndarray, names: list, state_scale: tuple,
                        input_scale: tuple, limits: tuple) -> StrideFeedback | None:
    """Discrete LQR stride feedback on a linearised apex-to-apex map (None if the Riccati
    equation fails).

    Parameters
    ----------
    A : numpy.ndarray
        (n, n) dz1/dz0 of the open-loop map.
    B : numpy.ndarray
        (n, 4) dz1/du of the stride inputs (:meth:`StrideFeedback.inputs`).
    z_star : numpy.ndarray
        (n,) the apex state linearised about.
    names : list of str
        Names of the components of z: ``clock_<leg>`` [s], ``<q>_dot`` rates, else
        angles and positions.
    state_scale : (float, float, float)
        Scales of angles/positions [rad, m], rates [rad/s, m/s], clocks [s]:
        ``Q = diag(1 / scale^2)``.
    input_scale : (float, float)
        Scales of the touchdown-angle offsets [rad] and the stance-torque offsets [N m]:
        ``R = diag(1 / scale^2)``.
    limits : (float, float)
        Largest |offset| applied: [rad], [N m].
    """
    qs, rs = state_scale, input_scale
    q = []
    for n in names:
        if n.startswith("clock_"):
            q.append(qs[2])
        elif n.endswith("_dot"):
            q.append(qs[1])
        else:
            q.append(qs[0])
    Q = np.diag(1.0 / np.square(q))
    R = np.diag(1.0 / np.square([rs[0], rs[0], rs[1], rs[1]]))
    try:
        P = solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        return None
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    ol = np.sort(np.abs(np.linalg.eigvals(A)))[::-1]
    cl = np.sort(np.abs(np.linalg.eigvals(A - B @ K)))[::-1]
    return StrideFeedback(K=K, z_star=z_star, limits=tuple(limits), A=A, B=B,
                          open_loop_moduli=ol, closed_loop_moduli=cl)


__all__ = [
    "FeedForwardPD",
    "PassiveController",
    "StrideFeedback",
    "lqr_stride_feedback",
    "stride_offsets",
]
