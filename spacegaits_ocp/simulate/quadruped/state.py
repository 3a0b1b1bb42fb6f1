"""What a hybrid run carries from one event to the next (:class:`HybridState`, :class:`FootOnSoil`)."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.models.contact import SpotState


@dataclass
class FootOnSoil:
    """A stance foot on a compliant soil.

    Attributes
    ----------
    segment : int
        The segment (soil spot) it stands on.
    surface : float
        Height [m] of the spot's surface when the foot landed (slope axes).
    branch : str
        ``"compression"``, ``"restitution"`` or ``"reloading"``.
    x_m : float
        Depth [m] at maximum compression (restitution law).
    spot : SpotState
        The spot's memory before this impact.
    max_depth : float
        Deepest point of this impact [m].
    """

    segment: int
    surface: float
    branch: str
    x_m: float
    spot: SpotState
    max_depth: float = 0.0


@dataclass
class HybridState:
    """Everything the run carries from one event to the next.

    Attributes
    ----------
    t : float
        Time [s].
    phase : str
    x : numpy.ndarray
        (nx,) state of the phase.
    p : numpy.ndarray
        (np,) parameter vector (stance feet in place).
    modes : dict
        leg -> (``"stance"`` | ``"air"``, time the block began [s]).
    armed : dict
        leg -> whether an airborne foot has been above the ground since lift-off.
    floor : dict
        leg -> foot height above the undisturbed ground at lift-off [m] (<= 0).
    feet : dict
        leg -> FootOnSoil for stance feet on a soil; their ``(y_f, v_f)`` in ``foot_state``.
    foot_state : dict
        leg -> numpy.ndarray (2,) ``(y_f [m], v_f [m/s])``.
    apex_flight : bool
        The current flight is the stride's apex flight (its apex is the return map's section).
    offsets : dict
        leg -> stride-feedback offsets ``(d_gamma [rad], d_tau [N m], s0)`` of
        :meth:`~spacegaits_ocp.models.quadruped_controllers.FeedForwardPD.torque`.
    """

    t: float
    phase: str
    x: np.ndarray
    p: np.ndarray
    modes: dict
    armed: dict
    floor: dict
    feet: dict = field(default_factory=dict)
    foot_state: dict = field(default_factory=dict)
    apex_flight: bool = False
    offsets: dict = field(default_factory=dict)

    def copy(self) -> HybridState:
        return copy.deepcopy(self)


__all__ = ["FootOnSoil", "HybridState"]
