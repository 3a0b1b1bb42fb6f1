"""The apex-to-apex return map of a hybrid run, numerically linearised (:class:`ReturnMap`).

Poincare section: the apex of the stride's apex flight (system CoM vertical velocity
0).  Section state ``z``: the flight state without the horizontal position, then the
controller clocks ``clock_<leg>`` (time since each leg's block began [s]).  The map
``z0 -> z1`` is one stride of the simulator from the apex state ``z0`` to the next
apex; its Jacobian comes from central finite differences (truncation ~ step^2,
integration noise ~ rtol / step), with the stride-feedback inputs perturbed too for
the design of the stride feedback (:func:`design_feedback_at`).

The functions take the simulator
(:class:`~spacegaits_ocp.simulate.quadruped.hybrid.QuadrupedHybridSimulator`) as their
first argument (its ``run``, ``spots``, ``feedback``, ``settings``, ``check_slip``); it
offers them as methods (``section_vector``, ``linearise``, ``return_map``,
``design_feedback``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from spacegaits_ocp.models.quadruped_controllers import StrideFeedback, lqr_stride_feedback
from spacegaits_ocp.simulate.quadruped.state import HybridState


@dataclass
class ReturnMap:
    """Numerically linearised stride-to-stride map at apex.

    Attributes
    ----------
    state_names : list of str
        Components of the section state z (flight state without x, then the
        controller clocks ``clock_<leg>`` [s]).
    z0, z1 : numpy.ndarray
        Apex state and its image one stride later.
    jacobian : numpy.ndarray
        (n, n) dz1/dz0.
    eigenvalues : numpy.ndarray
        Complex multipliers.
    moduli : numpy.ndarray
        |eigenvalues|, descending.
    stable : bool
        All moduli < 1 (the section's trivial multiplier near 0 included).
    fixed_point_residual : float
        max |z1 - z0| (how far the linearisation point is from a fixed point).
    step : float
        Finite-difference step used.
    """

    state_names: list
    z0: np.ndarray
    z1: np.ndarray
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    moduli: np.ndarray
    stable: bool
    fixed_point_residual: float
    step: float


def section_vector_of(model, legs: tuple, st: HybridState) -> tuple[np.ndarray, list]:
    """z at an apex: the flight state without x, then the controller clocks.

    Parameters
    ----------
    model : VirtualLegModel
    legs : tuple of str
        The model's legs, in order.
    st : HybridState
        A state in a flight phase.

    Returns
    -------
    (numpy.ndarray, list of str)
        z (nx - 1 + 2,) and the names of its components.
    """
    names = list(model.phase(st.phase).state_names)
    z = np.r_[st.x[1:], [st.t - st.modes[leg][1] for leg in legs]]
    return z, names[1:] + [f"clock_{leg}" for leg in legs]


def state_from_section(base: HybridState, z: np.ndarray, legs: tuple) -> HybridState:
    """The state of section vector ``z`` (:func:`section_vector_of`), with the horizontal position,
    phase, time and feet of ``base``; no stride offsets, not in the apex flight."""
    st = base.copy()
    nx = st.x.size
    st.x = np.r_[base.x[0], z[:nx - 1]]
    for k, leg in enumerate(legs):
        st.modes[leg] = (st.modes[leg][0], st.t - z[nx - 1 + k])
    st.apex_flight = False
    st.offsets = {}
    return st


def _image(sim, apex_state: HybridState, z: np.ndarray, du: np.ndarray | None, spots: dict):
    """Section state one stride after the apex state ``z`` (None if the stride fails).
    ``du``: open-loop stride offsets applied at the start (feedback off)."""
    sim.spots = copy.deepcopy(spots)
    st = state_from_section(apex_state, z, sim.legs)
    fb = sim.feedback
    if du is not None:
        sim.apply_offsets(st, du)
        sim.feedback = None
    try:
        o = sim.run(st, strides=10**6, record=False, stop_at_apex=1, apex_start=du is None)
    finally:
        sim.feedback = fb
    if o.stop[0] != "apex":
        return None
    return sim.section_vector(o.apex[-1][0])[0]


def linearise_return_map(sim, apex_state: HybridState, inputs: bool = False):
    """Central differences of the apex-to-apex map: (z0, z1, A, B or None, names), or None.

    With ``inputs`` the stride offsets are perturbed too (B, open loop); A is
    that of the controller in use (with the feedback if one is set and not
    ``inputs``).  The one-stride runs use ``return_map_rtol`` and ``return_map_method``
    of the simulator's settings and do not check friction (a check, not part of the map).
    """
    saved = copy.deepcopy(sim.spots)
    z0, names = sim.section_vector(apex_state)
    tol = (sim.settings.rtol, sim.settings.atol, sim.settings.method)
    sim.settings.method = sim.settings.return_map_method
    sim.check_slip = False
    sim.settings.rtol = sim.settings.return_map_rtol
    sim.settings.atol = 1e-2 * sim.settings.return_map_rtol
    try:
        zero = np.zeros(4) if inputs else None
        z1 = _image(sim, apex_state, z0, zero, saved)
        if z1 is None:
            return None
        n = z0.size
        h = sim.settings.return_map_step
        A = np.zeros((n, n))
        for i in range(n):
            dz = h * max(1.0, abs(z0[i]))
            zp, zm = z0.copy(), z0.copy()
            zp[i] += dz
            zm[i] -= dz
            a, b = _image(sim, apex_state, zp, zero, saved), _image(sim, apex_state, zm, zero, saved)
            if a is None or b is None:
                return None
            A[:, i] = (a - b) / (2 * dz)
        B = None
        if inputs:
            B = np.zeros((n, 4))
            for i in range(4):
                du = np.zeros(4)
                du[i] = h
                a, b = _image(sim, apex_state, z0, du, saved), _image(sim, apex_state, z0, -du, saved)
                if a is None or b is None:
                    return None
                B[:, i] = (a - b) / (2 * du[i])
    finally:
        sim.spots = saved
        sim.settings.rtol, sim.settings.atol, sim.settings.method = tol
        sim.check_slip = True
    return z0, z1, A, B, names


def return_map_of(names, z0: np.ndarray, z1: np.ndarray, J: np.ndarray, step: float) -> ReturnMap:
    """The :class:`ReturnMap` of a linearisation: multipliers of J (n, n), descending."""
    eig = np.linalg.eigvals(J)
    eig = eig[np.argsort(-np.abs(eig))]
    mod = np.abs(eig)
    return ReturnMap(state_names=list(names), z0=z0, z1=z1, jacobian=J, eigenvalues=eig, moduli=mod,
                     stable=bool(np.all(mod < 1.0)), fixed_point_residual=float(np.max(np.abs(z1 - z0))), step=step)


def return_map_at(sim, apex_state: HybridState) -> ReturnMap | None:
    """Return map of the simulator's controller at ``apex_state`` (None if a stride fails)."""
    lin = linearise_return_map(sim, apex_state)
    if lin is None:
        return None
    z0, z1, J, _, names = lin
    return return_map_of(names, z0, z1, J, sim.settings.return_map_step)


def design_feedback_at(sim, apex_state: HybridState) -> StrideFeedback | None:
    """Discrete LQR stride feedback about the optimal orbit's apex ``apex_state``
    (:func:`~spacegaits_ocp.models.quadruped_controllers.lqr_stride_feedback` on the open-loop
    linearisation; the scales and limits of the simulator's settings)."""
    lin = linearise_return_map(sim, apex_state, inputs=True)
    if lin is None:
        return None
    z0, _, A, B, names = lin
    s = sim.settings
    return lqr_stride_feedback(A, B, z0, names, s.feedback_state_scale, s.feedback_input_scale, s.feedback_limits)


__all__ = [
    "ReturnMap",
    "design_feedback_at",
    "linearise_return_map",
    "return_map_at",
    "return_map_of",
    "section_vector_of",
    "state_from_section",
]
