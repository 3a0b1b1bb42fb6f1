"""Settings of one quadruped gait problem (:class:`QuadrupedGaitSettings`) and their named values.

Defaults: the seed's section 5.4 (eq. 24-25, Table 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.bodies import get_body
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.virtual_leg import VirtualLegModel
from spacegaits_ocp.transcription.multiphase import validate_sequence

#: Named phase sequences of one stride (the last phase is followed by the first).
SEQUENCES: dict[str, tuple[str, ...]] = {
    "bound": ("rear_stance", "flight", "front_stance", "flight"),
    "bound_double": ("rear_stance", "double_stance", "front_stance", "flight"),
    "pronk": ("double_stance", "flight"),
}
#: Named sequences of the coronal model (left / right VLegs).
CORONAL_SEQUENCES: dict[str, tuple[str, ...]] = {
    "pace": ("left_stance", "flight", "right_stance", "flight"),
    "pace_double": ("left_stance", "double_stance", "right_stance", "flight"),
    "pronk": ("double_stance", "flight"),
}
#: Named sequences of the 3D model (phases named by the feet in contact, see
#: :mod:`spacegaits_ocp.models.quadruped_3d`).  Walk: a lateral-sequence walk (footfalls LH, LF,
#: RH, RF) with four-foot stances between the three-foot ones; half-bound: the fore pair together,
#: the hind pair apart (LH lands first, RH leads); gallops with one flight, footfalls LH, RH, LF, RF
#: (transverse) and LH, RH, RF, LF (rotary).
SEQUENCES_3D: dict[str, tuple[str, ...]] = {
    "trot": ("LH_RF", "flight", "LF_RH", "flight"),
    "pace": ("LH_LF", "flight", "RH_RF", "flight"),
    "bound": ("LH_RH", "flight", "LF_RF", "flight"),
    "pronk": ("LH_LF_RH_RF", "flight"),
    "half_bound": ("LH", "LH_RH", "RH", "flight", "LF_RF", "flight"),
    "walk": ("LF_RH_RF", "LH_LF_RH_RF", "LH_RH_RF", "LH_LF_RH_RF", "LH_LF_RF", "LH_LF_RH_RF", "LH_LF_RH",
             "LH_LF_RH_RF"),
    "transverse_gallop": ("LH", "LH_RH", "RH", "LF_RH", "LF", "LF_RF", "RF", "flight"),
    "rotary_gallop": ("LH", "LH_RH", "RH", "RH_RF", "RF", "LF_RF", "LF", "flight"),
}
MODELS = ("sagittal", "coronal", "3d")
COSTS = ("seed", "J1", "J2", "J3")
DESIGN_MODES = ("free", "fixed")
DESIGN_NAMES = ("k", "l0", "d")
COMPILE_MODES = ("auto", "never")
#: Seed eq. (24): bounds of the design variables.
STIFFNESS_BOUNDS = (100.0, 20000.0)  # [N/m]
REST_LENGTH_BOUNDS = (0.20, 0.40)  # [m]
HALF_DISTANCE_BOUNDS = (0.20, 0.30)  # [m]
#: Seed eq. (24): l0 + 0.01 <= h_des <= l0 + 0.10 [m].
APEX_ABOVE_REST_LENGTH = (0.01, 0.10)
#: Seed eq. (24): 0.1 <= xdot_des <= 5.0 [m/s].
SPEED_BOUNDS = (0.1, 5.0)
#: Seed eq. (25): start of the design variables (k [N/m], l0 [m], d [m]).
SEED_DESIGN_START = (6000.0, 0.25, 0.20)


def mirrored_halves(model, sequence: list[str], source: str = "command line", key: str = "symmetric") -> dict:
    """The leg exchange of ``model.mirrors`` that maps the first half of ``sequence`` onto its second
    half (phase j + n/2 has the contacts of phase j with the legs exchanged); a sequence with no
    such mirror raises :class:`InputError`.

    Parameters
    ----------
    model : Quadruped3DModel
        A model with ``legs``, ``stance_flags(name)`` and ``mirrors`` ({name: {leg: leg}}).
    sequence : list of str
        Phase names of one stride.
    """
    n = len(sequence)
    legs = model.legs

    def mirrored(j, perm):
        flags = dict(zip(legs, model.stance_flags(sequence[j])))
        return tuple(flags[perm[leg]] for leg in legs)

    if n % 2 == 0:
        for perm in model.mirrors.values():
            if all(mirrored(j, perm) == model.stance_flags(sequence[j + n // 2]) for j in range(n // 2)):
                return perm
    raise InputError(source, key, list(sequence), "a sequence whose second half is its first with the legs swapped "
                     "(" + ", ".join(model.mirrors) + ")")


@dataclass
class QuadrupedGaitSettings:
    """Settings of one quadruped gait problem (defaults: the seed's section 5.4).

    Attributes
    ----------
    phases : str or tuple of str
        A name of :data:`SEQUENCES` or an explicit cyclic list of phase names.
    model : str
        ``"sagittal"`` (pitch, rear / front VLegs) or ``"coronal"`` (roll, left /
        right VLegs; the stride is laterally periodic, stride length 0, and
        ``speed`` is the out-of-plane forward speed that turns the costs into
        per-distance values).
    body : str
        Celestial body (:mod:`spacegaits_ocp.bodies`); sets g.
    gravity : float or None
        g [m/s^2] overriding the body's (None: the body's).
    slope : float or None
        Ground inclination [rad] overriding the parameters' phi / omega.
    ground_compliance : tuple of float or None
        (k_g [N/m], c_g [N s/m]) of a linearised soil: the dynamics use the leg
        and the ground in series, k_eq = k k_g / (k + k_g), c_eq likewise
        (spec contact.md, seed 3.4.5).  None: rigid ground.
    fixed_design : tuple of str
        With ``design = "free"``: names among ``k``, ``l0``, ``d`` held at their
        ``design_start`` values (the others stay free).
    gamma : float
        Weight of J1 in J3 = gamma J1 + J2 [-].
    speed : float or None
        Mean forward speed L / T [m/s]; None: free within ``speed_bounds``.
    speed_bounds : tuple of float
        [m/s] (seed eq. 24: 0.1 .. 5.0).
    apex_height : float or None
        CoM apex height in the apex flight [m] (Table 3: 0.32); None: free within
        ``l0 + apex_above_rest_length``.
    apex_phase : int or None
        Index in the sequence of the flight phase whose apex is constrained;
        None: the first flight phase (no apex constraint if there is none).
    apex_above_rest_length : tuple of float
        (low, high) [m]: l0 + low <= apex <= l0 + high (seed eq. 24).
    design : str
        ``"free"``: k, l0, d are decision variables within the bounds below;
        ``"fixed"``: the values of the parameters (k, l0_rear, d).
    stiffness_bounds, rest_length_bounds, half_distance_bounds : tuple of float
        Seed eq. (24) [N/m], [m], [m].
    design_start : tuple of float
        (k, l0, d) initial guess when free (seed eq. 25).
    cost : str
        ``"seed"`` (mean |tau| summed over the hips, squared), ``"J1"``, ``"J2"``
        or ``"J3"`` (see :mod:`spacegaits_ocp.transcription.quadruped.nlp`).
    passive : bool
        Fix tau = 0 (a passive gait; the cost is then identically 0).
    torque_max : float
        |tau| bound per VLeg [N m].
    escape_limit : bool
        Bound the take-off speed by the body's escape velocity.
    clearance : bool
        Airborne feet stay above the terrain.
    clearance_height : float
        With ``clearance``: an airborne foot stays at or above h 4 s (1 - s) above the
        terrain [m], s the fraction of its swing (lift-off to touchdown, over the phases it
        spans) elapsed.
    mu_margin : float
        Every stance foot's ground force stays in the cone of mu_margin * mu [-].
    normal_force_min : float
        Least normal ground force of each stance foot as a fraction of the weight m_t g [-],
        inside its stance: outside the fraction ``normal_force_edge`` of each stance phase
        next to the leg's touchdown and next to its lift-off (where the force must go to 0).
    normal_force_edge : float
        See ``normal_force_min`` [-].
    use_max : float
        |tau| <= use_max * torque_max [-].
    intervals : int or dict
        Mesh intervals per phase (a dict maps phase names to counts, default 8).
    symmetric : bool
        Equal durations of phase j and phase j + n/2 (the two half strides mirror each
        other: a symmetrical pace or bound); needs an even sequence whose second half
        is the first with the legs swapped.
    fractions : dict or None
        Non-uniform meshes: phase index j in the sequence -> (N_j,) interval lengths as
        fractions of the phase duration (overrides ``intervals`` for that phase).
    scheme, degree : str, int
        Collocation scheme and degree.  Default Radau, degree 4 with 8 intervals:
        on the Earth bound (fixed design) re-integrating each phase with the
        optimal torques differs from the collocated states by 1.1e-5 at most
        (Radau 3 with 10 intervals: 1.4e-4; with 12: 6.5e-5).
    duration_bounds : tuple of float
        (min, max) duration of every phase [s].
    ipopt : dict
        Extra IPOPT options (override the defaults: ``max_iter`` 1000; for a
        passive problem ``bound_relax_factor`` 0).
    compile : str
        ``"auto"``: the phases' interval Functions compiled to C when gcc is found
        (:mod:`~spacegaits_ocp.transcription.kernels`, cached on disk; the first use of a
        phase's model structure compiles it once); ``"never"``: the SX Functions.
    """

    phases: str | tuple[str, ...] = "bound"
    model: str = "sagittal"
    body: str = "Earth"
    gravity: float | None = None
    slope: float | None = None
    ground_compliance: tuple[float, float] | None = None
    fixed_design: tuple[str, ...] = ()
    gamma: float = 0.0032
    speed: float | None = 1.0
    speed_bounds: tuple[float, float] = SPEED_BOUNDS
    apex_height: float | None = 0.32
    apex_phase: int | None = None
    apex_above_rest_length: tuple[float, float] = APEX_ABOVE_REST_LENGTH
    design: str = "free"
    stiffness_bounds: tuple[float, float] = STIFFNESS_BOUNDS
    rest_length_bounds: tuple[float, float] = REST_LENGTH_BOUNDS
    half_distance_bounds: tuple[float, float] = HALF_DISTANCE_BOUNDS
    design_start: tuple[float, float, float] = SEED_DESIGN_START
    cost: str = "seed"
    passive: bool = False
    torque_max: float = 30.0
    escape_limit: bool = False
    clearance: bool = True
    clearance_height: float = 0.0
    mu_margin: float = 1.0
    normal_force_min: float = 0.0
    normal_force_edge: float = 0.2
    use_max: float = 1.0
    intervals: int | dict = 8
    fractions: dict | None = None
    symmetric: bool = False
    scheme: str = "radau"
    degree: int = 4
    duration_bounds: tuple[float, float] = (0.005, 2.0)
    ipopt: dict = field(default_factory=dict)
    compile: str = "auto"

    def named_sequences(self) -> dict[str, tuple[str, ...]]:
        """The named sequences of this settings' model."""
        return {"coronal": CORONAL_SEQUENCES, "3d": SEQUENCES_3D}.get(self.model, SEQUENCES)

    def sequence(self, model: VirtualLegModel, source: str = "command line", key: str = "phases") -> list[str]:
        """The validated phase sequence."""
        names = self.phases
        named = self.named_sequences()
        if isinstance(names, str):
            if names not in named:
                raise InputError(source, key, names, "one of " + ", ".join(named) + " or a list of phases")
            names = named[names]
        return validate_sequence(list(names), list(model.phase_names), model.has_transition, source=source,
                                 key=key)

    def validate(self, source: str = "command line") -> None:
        """Raise :class:`InputError` for a bad setting."""
        if self.cost not in COSTS:
            raise InputError(source, "cost", self.cost, ", ".join(COSTS))
        if self.model not in MODELS:
            raise InputError(source, "model", self.model, ", ".join(MODELS))
        if self.model == "coronal" and self.speed is None:
            raise InputError(source, "speed", "free", "a forward speed > 0 m/s for the coronal model "
                             "(it only normalises the costs: the motion is out of the plane)")
        for n in self.fixed_design:
            if n not in DESIGN_NAMES:
                raise InputError(source, "fixed_design", n, ", ".join(DESIGN_NAMES))
        if self.gravity is not None and not (np.isfinite(self.gravity) and self.gravity > 0):
            raise InputError(source, "gravity", self.gravity, "> 0 m/s^2")
        if self.design not in DESIGN_MODES:
            raise InputError(source, "design", self.design, ", ".join(DESIGN_MODES))
        if self.compile not in COMPILE_MODES:
            raise InputError(source, "compile", self.compile, ", ".join(COMPILE_MODES))
        if self.speed is not None and not (np.isfinite(self.speed) and self.speed > 0):
            raise InputError(source, "speed", self.speed, "a speed > 0 m/s, or free")
        if self.apex_height is not None and not (np.isfinite(self.apex_height) and self.apex_height > 0):
            raise InputError(source, "apex_height", self.apex_height, "a height > 0 m, or free")
        if not self.torque_max > 0:
            raise InputError(source, "torque_max", self.torque_max, "> 0 N m")
        lo, hi = self.duration_bounds
        if not 0 < lo < hi:
            raise InputError(source, "duration_bounds", self.duration_bounds, "0 < min < max [s]")
        get_body(self.body, source=source)


__all__ = [
    "APEX_ABOVE_REST_LENGTH",
    "COMPILE_MODES",
    "CORONAL_SEQUENCES",
    "COSTS",
    "DESIGN_MODES",
    "DESIGN_NAMES",
    "HALF_DISTANCE_BOUNDS",
    "MODELS",
    "REST_LENGTH_BOUNDS",
    "SEED_DESIGN_START",
    "SEQUENCES",
    "SEQUENCES_3D",
    "SPEED_BOUNDS",
    "STIFFNESS_BOUNDS",
    "QuadrupedGaitSettings",
    "mirrored_halves",
]
