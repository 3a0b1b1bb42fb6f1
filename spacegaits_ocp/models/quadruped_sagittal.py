"""Quadruped sagittal-plane virtual-leg model: body pitch on rear and front VLegs.

Seed 001, section 2.4 (eq. 1-6) and Table 3; reading in
``shared/spec/quadruped.md``.  The mechanics (one Lagrangian per phase, the
sign conventions, the impact and lift-off maps) are in
:mod:`spacegaits_ocp.models.virtual_leg`; this module names them.

Coordinates (slope axes: ``x`` along the ground line, ``y`` normal to it):

==========  ================================================================
x, y        body CoM [m]
theta       body pitch [rad], counter-clockwise (nose up) positive
gamma_rear  rear leg angle from the downward normal [rad], foot ahead > 0
gamma_front front leg angle [rad] (coordinates only while the leg is airborne)
==========  ================================================================

Inputs ``tau_rear``, ``tau_front`` [N m]: hip torque on the leg (counter-
clockwise positive), the body takes the reaction.

Phases (the seed's indicator): 1 ``flight``, 2 ``rear_stance``,
3 ``double_stance``, 4 ``front_stance``.  State vectors per phase:
flight ``(x, y, theta, gamma_rear, gamma_front, <rates>)``, rear stance
``(x, y, theta, gamma_front, ...)``, double stance ``(x, y, theta, ...)``,
front stance ``(x, y, theta, gamma_rear, ...)``; rates are named ``<q>_dot``.

In the massless-leg limit (``m_l = I_l = 0``) the stance equations are the
seed's eq. (4)-(6) with the signs as printed (verified by energy balance in
``tests/test_quadruped_models.py``).  With massless legs an airborne leg's
angle has no inertia, so ``ode`` of the phases with an airborne leg is singular
there (its residual row reads ``0 = tau``); use ``m_l > 0`` for those phases.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from spacegaits_ocp.models.virtual_leg import (
    PlaneLayout,
    VirtualLegModel,
    VirtualLegParameters,
    build_virtual_leg_model,
)


@dataclass(frozen=True)
class SagittalParameters(VirtualLegParameters):
    """Physical constants, design variables and phase constants of the sagittal model.

    Defaults are the seed's Table 3 where it gives them; the rest are chosen
    here and marked so.

    Attributes
    ----------
    m : float
        Body mass [kg] (Table 3: 9 kg; the sweep of section 5.4.3 uses 9.22).
    I : float
        Body pitch inertia about its CoM [kg m^2] (Table 3: 0.56).
    m_l : float
        VLeg mass [kg] (Table 3: 0.62; one VLeg stands for a pair of legs).
    I_l : float
        VLeg inertia about its own CoM [kg m^2].  Chosen: a uniform rod of
        length 2 l_l = 0.15 m hanging from the hip, m_l (2 l_l)^2 / 12.
    l_l : float
        Hip to VLeg CoM [m].  Chosen: 0.075 m = l0 / 4 (motor and upper link
        carry the mass, the prismatic lower part is massless).
    k : float
        Leg spring stiffness, both VLegs [N/m] (section 5.4.3 sweep: 4200).
    c : float
        Prismatic-joint viscous damping [N s/m] (Table 3: 10).
    l0_rear, l0_front : float
        Rest (uncompressed) leg lengths [m] (section 5.4.3: 0.30).
    d : float
        CoM to hip distance [m] (Table 3: hip-to-hip 0.50 m, so 0.25).
    g : float
        Gravitational acceleration [m/s^2] (Earth 9.81).
    phi : float
        Ground inclination [rad]; gravity is g (-sin phi, -cos phi) in slope axes.
    mu : float
        Coulomb friction coefficient [-] (not given in the seed; 0.8 chosen).
    foot_rear_x, foot_rear_y, foot_front_x, foot_front_y : float
        Stance foot positions [m] in slope axes (phase constants, set by the
        touchdown maps).
    ground_rear, ground_front : float
        Terrain height normal to the slope under each airborne foot [m], for the
        touchdown conditions.
    """

    m: float = 9.0
    I: float = 0.56
    m_l: float = 0.62
    I_l: float = 0.62 * 0.15**2 / 12.0
    l_l: float = 0.075
    k: float = 4200.0
    c: float = 10.0
    l0_rear: float = 0.30
    l0_front: float = 0.30
    d: float = 0.25
    g: float = 9.81
    phi: float = 0.0
    mu: float = 0.8
    foot_rear_x: float = 0.0
    foot_rear_y: float = 0.0
    foot_front_x: float = 0.0
    foot_front_y: float = 0.0
    ground_rear: float = 0.0
    ground_front: float = 0.0

    _positive: ClassVar[tuple[str, ...]] = ("m", "I", "l0_rear", "l0_front", "d")
    _nonnegative: ClassVar[tuple[str, ...]] = ("m_l", "I_l", "l_l", "k", "c", "g", "mu")
    _incline: ClassVar[str] = "phi"

    #: Units of the fields, for tables and CSV headers.
    units: ClassVar[dict[str, str]] = {
        "m": "kg", "I": "kg m^2", "m_l": "kg", "I_l": "kg m^2", "l_l": "m", "k": "N/m", "c": "N s/m",
        "l0_rear": "m", "l0_front": "m", "d": "m", "g": "m/s^2", "phi": "rad", "mu": "-",
        "foot_rear_x": "m", "foot_rear_y": "m", "foot_front_x": "m", "foot_front_y": "m",
        "ground_rear": "m", "ground_front": "m",
    }

    @property
    def total_mass(self) -> float:
        """Body plus both VLegs [kg]."""
        return self.m + 2.0 * self.m_l


SAGITTAL_LAYOUT = PlaneLayout(
    model="sagittal",
    horizontal="x",
    vertical="y",
    angle="theta",
    leg_angle="gamma",
    legs=("rear", "front"),
    phases=("flight", "rear_stance", "double_stance", "front_stance"),
    params=SagittalParameters.field_names(),
)


def sagittal_model() -> VirtualLegModel:
    """The sagittal model's phases and transitions (built once per process)."""
    return build_virtual_leg_model(SAGITTAL_LAYOUT)


__all__ = ["SAGITTAL_LAYOUT", "SagittalParameters", "sagittal_model"]
