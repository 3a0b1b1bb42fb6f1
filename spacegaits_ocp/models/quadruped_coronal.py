"""Quadruped coronal-plane virtual-leg model: body roll on left and right VLegs.

Seed 001, section 2.4 (Fig. 2b, Table 1); reading in
``shared/spec/quadruped.md``.  The same mechanics as the sagittal model
(:mod:`spacegaits_ocp.models.virtual_leg`) in the coronal plane, seen from
behind the robot:

===========  ===============================================================
z, y         body CoM [m], z along the lateral slope (to the robot's right),
             y normal to it
psi          body roll [rad], counter-clockwise as seen from behind (right
             hip up) positive
delta_left   left leg angle from the downward normal [rad], foot towards +z > 0
delta_right  right leg angle [rad] (coordinates only while airborne)
===========  ===============================================================

The left hip is at ``(z, y) - v (cos psi, sin psi)``, the right one at ``+v``.
Inputs ``tau_left``, ``tau_right`` [N m], on the leg, counter-clockwise
positive.  Phases (indicator): 1 ``flight``, 2 ``left_stance``,
3 ``double_stance``, 4 ``right_stance``.  The terrain heights under the two
feet (``ground_left``, ``ground_right``) may differ: the roll stabilisation
problem on rough terrain.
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
class CoronalParameters(VirtualLegParameters):
    """Physical constants, design variables and phase constants of the coronal model.

    The seed gives no coronal numbers beyond the sagittal ones; the choices
    below are marked.

    Attributes
    ----------
    m : float
        Body mass [kg] (Table 3: 9 kg).
    I_x : float
        Body roll inertia [kg m^2].  Chosen: a 9 kg box 0.25 m wide and 0.10 m
        high, m (0.25^2 + 0.10^2) / 12 = 0.054.
    m_l : float
        VLeg mass [kg] (0.62, a pair of legs of one side).
    I_lx : float
        VLeg inertia about its own CoM, x axis [kg m^2] (as the sagittal I_l).
    l_l : float
        Hip to VLeg CoM [m] (as the sagittal model).
    k : float
        Leg spring stiffness [N/m].
    c : float
        Prismatic-joint viscous damping [N s/m].
    l0_left, l0_right : float
        Rest leg lengths [m].
    v : float
        CoM to hip distance in the coronal plane [m].  Chosen: half the 0.25 m
        body width.
    g : float
        Gravitational acceleration [m/s^2].
    omega : float
        Lateral ground inclination [rad]; gravity g (-sin omega, -cos omega).
    mu : float
        Coulomb friction coefficient [-] (chosen 0.8).
    foot_left_z, foot_left_y, foot_right_z, foot_right_y : float
        Stance foot positions [m] (phase constants).
    ground_left, ground_right : float
        Terrain height under each airborne foot [m] (touchdown conditions).
    """

    m: float = 9.0
    I_x: float = 9.0 * (0.25**2 + 0.10**2) / 12.0
    m_l: float = 0.62
    I_lx: float = 0.62 * 0.15**2 / 12.0
    l_l: float = 0.075
    k: float = 4200.0
    c: float = 10.0
    l0_left: float = 0.30
    l0_right: float = 0.30
    v: float = 0.125
    g: float = 9.81
    omega: float = 0.0
    mu: float = 0.8
    foot_left_z: float = 0.0
    foot_left_y: float = 0.0
    foot_right_z: float = 0.0
    foot_right_y: float = 0.0
    ground_left: float = 0.0
    ground_right: float = 0.0

    _positive: ClassVar[tuple[str, ...]] = ("m", "I_x", "l0_left", "l0_right", "v")
    _nonnegative: ClassVar[tuple[str, ...]] = ("m_l", "I_lx", "l_l", "k", "c", "g", "mu")
    _incline: ClassVar[str] = "omega"

    units: ClassVar[dict[str, str]] = {
        "m": "kg", "I_x": "kg m^2", "m_l": "kg", "I_lx": "kg m^2", "l_l": "m", "k": "N/m", "c": "N s/m",
        "l0_left": "m", "l0_right": "m", "v": "m", "g": "m/s^2", "omega": "rad", "mu": "-",
        "foot_left_z": "m", "foot_left_y": "m", "foot_right_z": "m", "foot_right_y": "m",
        "ground_left": "m", "ground_right": "m",
    }

    @property
    def total_mass(self) -> float:
        """Body plus both VLegs [kg]."""
        return self.m + 2.0 * self.m_l


CORONAL_LAYOUT = PlaneLayout(
    model="coronal",
    horizontal="z",
    vertical="y",
    angle="psi",
    leg_angle="delta",
    legs=("left", "right"),
    phases=("flight", "left_stance", "double_stance", "right_stance"),
    params=CoronalParameters.field_names(),
)


def coronal_model() -> VirtualLegModel:
    """The coronal model's phases and transitions (built once per process)."""
    return build_virtual_leg_model(CORONAL_LAYOUT)


__all__ = ["CORONAL_LAYOUT", "CoronalParameters", "coronal_model"]
