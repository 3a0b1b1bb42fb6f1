"""Hybrid forward simulation of a solved quadruped gait (seed 001 section 5.4.1).

The seed's inner layer: the equations of motion of each phase are integrated,
the phase switches where the transition conditions hold, a controller plays the
hip torques and a PD loop positions the airborne legs to their touchdown angles
during flight, and the run ends after 65 strides (or a fall, or a slip).

Controller (:class:`FeedForwardPD`)
    Per leg, by the leg's block (stance or air) and the normalised block time
    ``s = (t - t_event) / T_block`` (:mod:`spacegaits_ocp.simulate.quadruped_reference`):
    stance legs get the optimal hip torque at s (open loop); airborne legs get
    the optimal torque plus ``K_p (gamma_ref(s) - gamma) + K_d (gammadot_ref(s) - gammadot)``
    onto the optimal leg-angle trajectory, which ends at the optimal touchdown
    angle and is held there (``s > 1``).  The gains come from a natural
    frequency ``omega`` and damping ratio ``zeta`` of the leg about its hip:
    ``K_p = I_h omega^2``, ``K_d = 2 zeta omega I_h``, ``I_h = I_l + m_l l_l^2``.
    Blocks begin at the *simulated* touchdowns and lift-offs.

Stride feedback (:class:`StrideFeedback`, ``settings.stride_feedback``)
    The seed's controller "calculates during each flight phase the leg
    touchdown angles and actuator torques for the upcoming stance phase".
    Here: at each apex of the apex flight, offsets of both legs' touchdown
    angles (blended into the PD reference from that instant) and constant
    offsets of their next stance torques, ``du = -K (z - z*)``, with ``K`` a
    discrete LQR gain on the apex-to-apex map linearised (central differences)
    about the optimal orbit on the optimiser's flat rigid ground.  Without it
    the optimal Earth bound is open-loop unstable (largest multiplier ~5.6:
    feed-forward torques and flight PD alone fall or slip within ~12 strides).

Events (``scipy.integrate.solve_ivp`` event location, terminal)
    touchdown of an airborne foot on the terrain (foot at l0 reaches the
    ground height under it; a foot that lifts off below the surface -- at zero
    axial force a damped leg is shorter than l0 -- is armed once it has risen
    above it, and lands if it sinks below its lift-off height); lift-off where
    the axial leg force ``k (l0 - l) - c ldot`` reaches 0; slip where
    ``|F_t| > mu F_n`` in the local segment frame while the foot carries
    ``F_n >= f_min = slip_tolerance * m_t g`` (the run stops, reporting foot,
    time and ``|F_t| / F_n``; an unloaded foot at the instant of lift-off,
    whose tangential force only accelerates the leg's mass, is not checked;
    ``mu`` within ``friction_tolerance``); fall (body CoM closer to the ground
    than ``fall_height``, or ``|theta| > max_pitch``); the apex of the stride's
    apex flight (system CoM vertical velocity 0, the Poincare section); on a
    soil, the foot's maximum compression (shape-deformation branch switch).

Integration: ``solve_ivp`` per phase, restarted at every jump of a reference
torque (an integrator stepping across a discontinuity wastes its steps on
rejections); the right-hand side is one buffered call of the phase Function
(:class:`~spacegaits_ocp.simulate.fast_function.FastFunction`, ~3 us instead
of ~60 us for a DM call).

Transitions: the model's own maps (plastic touchdown impulse, continuous
lift-off).  On a compliant soil a stance foot is a small mass on the soil law
(:mod:`spacegaits_ocp.simulate.quadruped_dynamics`), landing at rest on the
surface (the model's plastic map has removed its velocity); the soil spot's
memory (seed eq. 19-21) lowers the surface for the next impact on the segment.

Report (:class:`HybridSimulationResult`): strides survived and why the run
stopped, per stride the drift of the body state at the reference leg's
touchdown from the optimal one, energy and work per stride (with the energy
balance residual), the return-map multipliers at apex (central finite
differences of the one-stride map of the apex state and the controller
clocks), and the Hildebrand duty factors and phase relationship of the
simulated motion beside the optimiser's.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.analysis.hildebrand import classify
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.contact import SpotState, contact_law
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES
from spacegaits_ocp.simulate.fast_function import FastFunction
from spacegaits_ocp.simulate.quadruped_dynamics import (
    phase_evaluator,
    transition_evaluator,
)
from spacegaits_ocp.simulate.quadruped_reference import HILDEBRAND_FEET, GaitReference
from spacegaits_ocp.terrain.path import GroundProfile, flat_profile

#: Why a run stopped.
STOP_REASONS = ("completed", "fall", "slip", "no_stance", "stalled", "off_terrain", "integration_failed",
                "apex")

_TOL_EVENT = 1e-10  # [m] / [N]: a second event this close to zero right after the first fires with it


@dataclass
class SimulationSettings:
    """Settings of a hybrid run.

    Attributes
    ----------
    strides : int
        Strides to simulate (seed: 65).
    controller : str
        ``"optimal"`` (feed-forward + PD) or ``"passive"`` (tau = 0).
    pd_frequency : float
        omega of the flight-leg PD loop [rad/s].
    pd_damping : float
        zeta of the PD loop [-].
    rtol, atol : float
        Integrator tolerances.
    method : str
        ``solve_ivp`` method on rigid ground (non-stiff).  ``RK45``: measured
        3900 right-hand sides per stride at rtol 1e-8 against 6900 for DOP853
        (the run restarts at every torque jump, which favours a low order).
    soil_method : str
        Method when a foot stands on a soil (stiff: ``LSODA``, ``Radau``, ``BDF``).
    sample_rate : float
        Rows per second of the recorded motion [Hz] (plus every event, twice).
    fall_height : float or None
        Body CoM height above the ground below which the robot has fallen [m];
        None: half the rear rest length.
    max_pitch : float
        |theta| beyond which the robot has fallen [rad] (default 81 degrees: beyond the
        optimiser's own bound of 60 degrees, which an optimal gait may touch).
    slip_tolerance : float
        f_min / (m_t g) [-]: the friction cone is checked while the foot's normal
        load is at least f_min (an unloaded foot at the instant of lift-off, whose
        tangential force only accelerates the leg's mass, is not a slip).
    friction_tolerance : float
        Relative tolerance on mu [-]: a slip is ``|F_t| > mu (1 + tol) F_n``.  An
        optimal gait often uses the whole cone (the constraint is active), and
        the simulated orbit differs from the collocated one by the collocation
        error (~1e-5), so without a tolerance the optimum itself would "slip"
        on round-off; ``max_friction_ratio`` in the report shows the margin.
    foot_mass : float
        Foot mass on a compliant soil [kg].
    stall_factor : float
        A stride longer than this many optimal stride times stops the run (stalled).
    return_map : bool
        Compute the return-map multipliers.
    return_map_step : float
        Relative finite-difference step of the return map (central differences:
        truncation ~ step^2, integration noise ~ return_map_rtol / step).
    return_map_rtol : float
        rtol of the one-stride runs of the linearisation (atol 100 times smaller).
    return_map_method : str
        ``solve_ivp`` method of those runs on rigid ground.
    record : bool
        Keep the sampled motion (for simulation.csv and plots).
    max_events : int
        Safety cap on phase switches per run.
    stride_feedback : bool
        The seed's per-flight update of the touchdown angles and stance torques
        (:class:`StrideFeedback`): at each apex, offsets of both legs' touchdown
        angles and constant stance-torque offsets for their next stances, from a
        discrete LQR on the numerically linearised apex-to-apex map.  False:
        feed-forward and flight PD only.
    feedback_state_scale : (float, float, float)
        LQR state scales: angles/positions [rad, m], rates [rad/s, m/s], clocks [s].
    feedback_input_scale : (float, float)
        LQR input scales: touchdown-angle offset [rad], stance-torque offset [N m].
    feedback_limits : (float, float)
        Largest |offset| applied: [rad], [N m].
    """

    strides: int = 65
    controller: str = "optimal"
    pd_frequency: float = 40.0
    pd_damping: float = 1.0
    rtol: float = 1e-8
    atol: float = 1e-10
    method: str = "RK45"
    soil_method: str = "LSODA"
    sample_rate: float = 500.0
    fall_height: float | None = None
    max_pitch: float = 0.45 * math.pi
    slip_tolerance: float = 0.02
    friction_tolerance: float = 1e-3
    foot_mass: float = 0.02
    stall_factor: float = 5.0
    return_map: bool = True
    return_map_step: float = 1e-4
    return_map_rtol: float = 1e-10
    return_map_method: str = "RK45"
    record: bool = True
    max_events: int = 100000
    stride_feedback: bool = True
    feedback_state_scale: tuple = (0.01, 0.1, 0.01)
    feedback_input_scale: tuple = (0.05, 1.0)
    feedback_limits: tuple = (0.15, 5.0)

    def validate(self, source: str = "simulation settings") -> None:
        if not (isinstance(self.strides, int) and self.strides >= 1):
            raise InputError(source, "strides", self.strides, "an integer >= 1")
        if self.controller not in ("optimal", "passive"):
            raise InputError(source, "controller", self.controller, "'optimal' or 'passive'")
        for key in ("pd_frequency", "rtol", "atol", "sample_rate", "foot_mass", "stall_factor",
                    "return_map_step", "max_pitch"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(source, key, v, "a number > 0")
        if not (self.friction_tolerance >= 0 and self.slip_tolerance >= 0):
            raise InputError(source, "friction_tolerance", self.friction_tolerance, ">= 0")
        if not self.pd_damping >= 0:
            raise InputError(source, "pd_damping", self.pd_damping, ">= 0")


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
class StrideRecord:
    """One completed stride (between successive touchdowns of the reference leg).

    Attributes
    ----------
    index : int
        1-based.
    t_start, t_end, duration : float
        [s].
    advance : float
        Body x advance [m].
    speed : float
        advance / duration [m/s].
    drift : dict
        Body state at the stride's closing touchdown minus the optimal one:
        ``y`` [m] (above the landing foot), ``theta`` [rad], ``x_dot``, ``y_dot``
        [m/s], ``theta_dot`` [rad/s] (the coronal model's names: z, psi); ``max_abs``
        the largest.
    energy_start, energy_end : float
        Total mechanical energy just after the touchdowns [J].
    actuator_work, actuator_abs_work, damper_work, soil_work, impact_loss : float
        Over the stride [J] (``damper_work`` <= 0).
    energy_balance_error : float
        ``(E_end - E_start) - (W_act + W_damp + W_soil - impact_loss)`` [J].
    touchdown_angles : dict
        leg -> simulated leg angle before its last touchdown in the stride [rad].
    """

    index: int
    t_start: float
    t_end: float
    duration: float
    advance: float
    speed: float
    drift: dict
    energy_start: float
    energy_end: float
    actuator_work: float
    actuator_abs_work: float
    damper_work: float
    soil_work: float
    impact_loss: float
    energy_balance_error: float
    touchdown_angles: dict

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class SlipReport:
    """Where a foot slipped: ``leg``, ``foot`` (Hildebrand name), ``t`` [s], ``force_ratio`` |F_t|/F_n, ``mu``."""

    leg: str
    foot: str
    t: float
    force_ratio: float
    mu: float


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


@dataclass
class HybridSimulationResult:
    """The report of one hybrid run.

    Attributes
    ----------
    strides_requested, strides_completed : int
    stopped_because : str
        One of :data:`STOP_REASONS`.
    stop_detail : str
        Human-readable detail (which foot, which condition).
    stop_time : float
        [s].
    slip : SlipReport or None
    strides : list of StrideRecord
    drift_max : float
        Largest ``drift.max_abs`` over the strides.
    energy_per_stride : dict
        Means over the strides of ``actuator_work``, ``actuator_abs_work``,
        ``damper_work``, ``impact_loss`` [J].
    return_map : ReturnMap or None
    optimal : dict
        The optimiser's ``duty_factor`` (per foot), ``phase_relationship``,
        ``gait`` (from the stored stride, repeated).
    simulated : dict
        The same of the simulated motion (:func:`classify`; None entries when
        undetermined), plus ``steady_from``.
    duty_factor_error : dict
        foot -> |simulated - optimal|.
    samples : dict
        Column name -> numpy.ndarray (the recorded motion; empty if not recorded).
    events : list of dict
        ``t``, ``kind``, ``leg``, ``phase_before``, ``phase_after``.
    wall_time : float
        [s] of the run (without the return map); ``return_map_time`` [s].
    settings : SimulationSettings
    terrain : str
        Name of the terrain.
    notes : list of str
    stride_feedback : StrideFeedback or None
        The stride feedback used (its open-loop and predicted closed-loop
        multipliers), None for feed-forward and PD only.
    feedback_design_time : float
        [s] spent linearising and designing it.
    max_friction_ratio : dict
        foot -> largest |F_t| / F_n of the loaded stance samples (slope-axes forces).
    footprints : list of dict
        Soil spots stepped on (compliant segments): ``segment``, ``x`` [m],
        ``impacts``, ``surface_depth`` [m] (permanent sinkage, soil memory) and the
        ratios ``lambda_c``, ``lambda_r`` of the next impact there.
    """

    strides_requested: int
    strides_completed: int
    stopped_because: str
    stop_detail: str
    stop_time: float
    slip: SlipReport | None
    strides: list
    drift_max: float
    energy_per_stride: dict
    return_map: ReturnMap | None
    optimal: dict
    simulated: dict
    duty_factor_error: dict
    samples: dict
    events: list
    wall_time: float
    return_map_time: float
    settings: SimulationSettings
    terrain: str
    notes: list = field(default_factory=list)
    stride_feedback: StrideFeedback | None = None
    feedback_design_time: float = 0.0
    max_friction_ratio: dict = field(default_factory=dict)
    footprints: list = field(default_factory=list)

    @property
    def survived(self) -> bool:
        return self.stopped_because == "completed"

    def summary(self) -> dict:
        """The ``simulation.json`` content (JSON-ready apart from numpy scalars)."""
        rm = self.return_map
        return {
            "strides_requested": self.strides_requested,
            "strides_completed": self.strides_completed,
            "stopped_because": self.stopped_because,
            "stop_detail": self.stop_detail,
            "stop_time": self.stop_time,
            "slip": None if self.slip is None else dict(self.slip.__dict__),
            "terrain": self.terrain,
            "duty_factor": self.simulated.get("duty_factor"),
            "phase_relationship": self.simulated.get("phase_relationship"),
            "gait": self.simulated.get("gait"),
            "steady_from": self.simulated.get("steady_from"),
            "optimal": self.optimal,
            "duty_factor_error": self.duty_factor_error,
            "return_map_eigenvalues": None if rm is None else [float(m) for m in rm.moduli],
            "return_map": None if rm is None else {
                "state_names": rm.state_names, "stable": rm.stable,
                "eigenvalues_real": [float(e.real) for e in rm.eigenvalues],
                "eigenvalues_imag": [float(e.imag) for e in rm.eigenvalues],
                "fixed_point_residual": rm.fixed_point_residual, "step": rm.step},
            "controller": ("feed-forward + flight PD" if self.settings.controller == "optimal" else "passive")
            + (" + stride feedback (apex LQR on touchdown angles and stance torques)"
               if self.stride_feedback is not None else ""),
            "stride_feedback": None if self.stride_feedback is None else {
                "gain": self.stride_feedback.K.tolist(),
                "open_loop_eigenvalues": [float(m) for m in self.stride_feedback.open_loop_moduli],
                "closed_loop_predicted_eigenvalues": [float(m) for m in self.stride_feedback.closed_loop_moduli],
                "design_time": self.feedback_design_time},
            "max_friction_ratio": self.max_friction_ratio,
            "footprints": self.footprints,
            "drift_max": self.drift_max,
            "energy_per_stride": self.energy_per_stride,
            "strides": [s.to_dict() for s in self.strides],
            "events": len(self.events),
            "wall_time": self.wall_time,
            "return_map_time": self.return_map_time,
            "settings": dict(self.settings.__dict__),
            "notes": list(self.notes),
        }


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


class _Stop(Exception):
    def __init__(self, reason: str, detail: str, slip: SlipReport | None = None):
        super().__init__(detail)
        self.reason, self.detail, self.slip = reason, detail, slip


def _event(fun, direction: float):
    fun.terminal = True
    fun.direction = direction
    return fun


class QuadrupedHybridSimulator:
    """Hybrid simulation of a stored quadruped stride on a terrain.

    Parameters
    ----------
    reference : GaitReference
        The optimal stride (feed-forward, touchdown angles, start state).
    settings : SimulationSettings, optional
    profile : GroundProfile, optional
        The ground in the model's slope axes; default the optimiser's flat
        rigid ground with the model's friction coefficient.
    params : numpy.ndarray, optional
        Parameter vector to simulate with (default the reference's); e.g.
        another gravity for a terrain of another body.
    terrain_name : str
    """

    def __init__(self, reference: GaitReference, settings: SimulationSettings | None = None,
                 profile: GroundProfile | None = None, params: np.ndarray | None = None,
                 terrain_name: str = "flat rigid (the optimiser's ground)"):
        self.ref = reference
        self.settings = settings or SimulationSettings()
        self.settings.validate()
        self.model = reference.model
        self.layout = self.model.layout
        self.legs = tuple(self.layout.legs)
        self.params = np.array(reference.params if params is None else params, float)
        names = list(self.layout.params)
        self._i = {role: PARAM_ROLES.index(role) for role in PARAM_ROLES}
        P = self.params
        self.mu_model = float(P[self._i["friction"]])
        self.profile = profile or flat_profile(self.mu_model)
        self.terrain_name = terrain_name
        m_l, I_l, l_l = P[self._i["leg_mass"]], P[self._i["leg_inertia"]], P[self._i["leg_com"]]
        self.total_mass = float(P[self._i["body_mass"]] + 2 * m_l)
        self.weight = self.total_mass * float(P[self._i["gravity"]])
        I_h = I_l + m_l * l_l**2
        w, z = self.settings.pd_frequency, self.settings.pd_damping
        if self.settings.controller == "passive":
            self.controller = PassiveController()
        else:
            if not I_h > 0:
                raise InputError(reference.source, "leg_mass", float(m_l),
                                 "a leg with inertia about its hip (m_l > 0 or I_l > 0): an airborne massless "
                                 "leg has no dynamics to simulate")
            self.controller = FeedForwardPD(reference, I_h * w**2, 2 * z * w * I_h)
        self.fall_height = (0.5 * float(P[self._i["rest_length_a"]]) if self.settings.fall_height is None
                            else float(self.settings.fall_height))
        self._param_names = names
        self._laws = {}
        self._foot_v = {leg: PARAM_ROLES.index("foot_" + "ab"[j] + "_v") for j, leg in enumerate(self.legs)}
        self._foot_h = {leg: PARAM_ROLES.index("foot_" + "ab"[j] + "_h") for j, leg in enumerate(self.legs)}
        self.spots: dict = {}
        self.feedback: StrideFeedback | None = None
        self._check_slip = True  # off in the linearisation: friction is a check, not part of the map

    # ------------------------------------------------------------------ helpers
    def _apply_offsets(self, st: HybridState, du: np.ndarray) -> None:
        """Set the stride offsets ``du = (d_gamma (2,), d_tau (2,))`` at an apex."""
        st.offsets = {}
        for j, leg in enumerate(self.legs):
            mode, t0 = st.modes[leg]
            s0 = (st.t - t0) / self.ref.legs[leg].air_duration if mode == "air" else 0.0
            st.offsets[leg] = (float(du[j]), float(du[2 + j]), min(max(s0, 0.0), 0.999))

    def _feedback_at_apex(self, st: HybridState) -> None:
        fb = self.feedback
        if fb is None:
            return
        z, _ = self.section_vector(st)
        du = -fb.K @ (z - fb.z_star)
        du[:2] = np.clip(du[:2], -fb.limits[0], fb.limits[0])
        du[2:] = np.clip(du[2:], -fb.limits[1], fb.limits[1])
        self._apply_offsets(st, du)

    def _law(self, name: str):
        if name not in self._laws:
            law = contact_law(name, clip=True)
            self._laws[name] = {"compression": FastFunction(law.compression),
                                "restitution": FastFunction(law.restitution)}
        return self._laws[name]

    def _angle_index(self, phase: str) -> dict:
        names = list(self.model.phase(phase).state_names)
        out = {}
        for leg in self.legs:
            n = f"{self.layout.leg_angle}_{leg}"
            out[leg] = (names.index(n), names.index(n + "_dot")) if n in names else None
        return out

    def initial_state(self) -> HybridState:
        """The optimal stride's start: phase 0 at t = 0, the legs' blocks from the schedule."""
        ref = self.ref
        modes, armed, floor = {}, {}, {}
        for leg, r in ref.legs.items():
            mode, since = r.mode_at(0.0, ref.stride_time)
            modes[leg] = (mode, -since)
            armed[leg], floor[leg] = True, 0.0
        p = self.params.copy()
        for leg in self.legs:
            for role_i in (self._foot_h[leg], self._foot_v[leg]):
                p[role_i] = ref.params[role_i]
        st = HybridState(0.0, ref.start_phase, ref.start_state.copy(), p, modes, armed, floor)
        for leg in self.model.phase(st.phase).stance_legs:
            self._land_on_ground(st, leg)
        return st

    def _land_on_ground(self, st: HybridState, leg: str) -> None:
        """Foot bookkeeping after ``leg`` landed (soil state on a compliant segment)."""
        fx, fy = st.p[self._foot_h[leg]], st.p[self._foot_v[leg]]
        seg = self.profile.segment(fx)
        ground = self.profile.grounds[int(self.profile.ground_index[seg])] if self.profile.bounded \
            else self.profile.grounds[0]
        if ground.rigid:
            return
        spot = self.spots.get(seg) or ground.soil.spot()
        st.feet[leg] = FootOnSoil(segment=seg, surface=float(fy), branch="compression", x_m=0.0, spot=spot)
        st.foot_state[leg] = np.array([float(fy), 0.0])

    def _ground_height(self, x: float, segment_memory: bool = True) -> float:
        h = self.profile.height(x)
        if segment_memory and self.spots:
            s = self.spots.get(self.profile.segment(x))
            if s is not None:
                h -= s.surface
        return h

    def _soil_force(self, st: HybridState, leg: str, yf: float, vf: float) -> float:
        foot = st.feet[leg]
        ground = self.profile.ground_at(st.p[self._foot_h[leg]])
        soil = ground.soil
        branch = "compression" if foot.branch == "compression" else "restitution"
        fn = self._law(ground.law)[branch]
        depth, rate = foot.surface - yf, -vf
        return float(fn(depth, rate, foot.x_m, soil.K, soil.B, soil.n, foot.spot.lambda_c, foot.spot.lambda_r)[0][0])

    # ------------------------------------------------------------------ one continuous segment
    def _integrate(self, st: HybridState, t_max: float, record: bool):
        """Integrate the current phase until the first terminal event or t_max.

        Returns (event name, leg, t, z_end, sol, info dict)."""
        s = self.settings
        phase = st.phase
        ph = self.model.phase(phase)
        soil_legs = tuple(leg for leg in self.legs if leg in st.feet)
        ev = phase_evaluator(self.model, phase, soil_legs, s.foot_mass)
        nx, ns = ph.nx, len(soil_legs)
        aidx = self._angle_index(phase)
        ctrl = self.controller
        p = st.p
        profile = self.profile
        cache = {"key": None}
        no_soil = np.zeros(0)

        def evaluate(t, z):
            key = (t, z.tobytes())
            if cache["key"] == key:
                return cache["val"]
            x = z[:nx]
            yf, vf = z[nx:nx + ns], z[nx + ns:nx + 2 * ns]
            u = ctrl.torque(t, x, aidx, st.modes, st.offsets)
            fs = np.array([self._soil_force(st, leg, yf[k], vf[k]) for k, leg in enumerate(soil_legs)]) \
                if ns else no_soil
            out = ev.call_nocopy(x, yf, vf, u, p, fs)
            val = (u, fs, out)
            cache["key"], cache["val"] = key, val
            return val

        nz = nx + 2 * ns + 4

        def fun(t, z):
            u, fs, out = evaluate(t, z)
            hr = out[2]
            dz = np.empty(nz)
            dz[:nx] = out[0]
            if ns:
                dz[nx:nx + ns] = z[nx + ns:nx + 2 * ns]
                dz[nx + ns:nx + 2 * ns] = out[1]
                dz[nz - 1] = fs @ z[nx + ns:nx + 2 * ns]
            else:
                dz[nz - 1] = 0.0
            p0, p1 = u[0] * hr[0], u[1] * hr[1]
            dz[nz - 4] = p0 + p1
            dz[nz - 3] = abs(p0) + abs(p1)
            dz[nz - 2] = out[3][0]
            return dz

        names, funs = [], []

        def add(name, leg, f, direction):
            names.append((name, leg))
            funs.append(_event(f, direction))

        for j, leg in enumerate(self.legs):
            if leg in ph.airborne_legs:
                def height(t, z, j=j, memory=True):
                    foot = evaluate(t, z)[2][6][2 * j:2 * j + 2]
                    return foot[1] - self._ground_height(foot[0], memory)
                if st.armed[leg]:
                    add("touchdown", leg, height, -1.0)
                else:
                    # armed once above the undisturbed surface (a foot leaving its own footprint
                    # on a soil is not landing on the footprint's rim)
                    add("cleared", leg, lambda t, z, h=height: h(t, z, memory=False), 1.0)
                    add("scuff", leg, lambda t, z, h=height, f0=st.floor[leg]: h(t, z, memory=False) - f0, -1.0)
            else:
                add("liftoff", leg, lambda t, z, j=j: evaluate(t, z)[2][4][j], -1.0)

                def slip(t, z, j=j, leg=leg):
                    grf = evaluate(t, z)[2][5][2 * j:2 * j + 2]
                    fx = p[self._foot_h[leg]]
                    a = profile.angle_at(fx)
                    mu = profile.ground_at(fx).mu
                    ft = grf[0] * math.cos(a) + grf[1] * math.sin(a)
                    fn = -grf[0] * math.sin(a) + grf[1] * math.cos(a)
                    # negative iff outside the cone while the foot carries at least f_min
                    return max(mu * (1.0 + s.friction_tolerance) * fn - abs(ft), s.slip_tolerance * self.weight - fn)
                if self._check_slip:
                    add("slip", leg, slip, -1.0)
        for k, leg in enumerate(soil_legs):
            br = st.feet[leg].branch
            if br == "compression":  # depth rate -vf reaches 0 from above: vf crosses 0 upwards
                add("max_compression", leg, lambda t, z, k=k: z[nx + ns + k], 1.0)
            elif br == "restitution":
                add("reversal", leg, lambda t, z, k=k: z[nx + ns + k], -1.0)
            else:
                add("reloaded", leg, lambda t, z, k=k, leg=leg:
                    (st.feet[leg].surface - z[nx + k]) - st.feet[leg].x_m, 1.0)
        iy, ith = 1, 2

        def low(t, z):
            return z[iy] - self._ground_height(z[0], False) - self.fall_height
        add("fall_low", None, low, -1.0)
        add("fall_pitch", None, lambda t, z: s.max_pitch - abs(z[ith]), -1.0)
        if profile.bounded:
            add("off_terrain", None, lambda t, z: profile.xs[-1] - 0.6 - z[0], -1.0)
        if not ph.stance_legs and st.apex_flight:
            add("apex", None, lambda t, z: evaluate(t, z)[2][8][1], -1.0)

        z0 = np.concatenate([st.x] + [st.foot_state[leg][0:1] for leg in soil_legs]
                            + [st.foot_state[leg][1:2] for leg in soil_legs] + [np.zeros(4)])
        method = s.soil_method if ns else s.method
        pieces = []
        t_cur = st.t
        first_step = None
        while True:
            # integrate up to the next jump of a reference torque: an integrator stepping across a
            # discontinuity wastes most of its steps on rejections
            t_bp = min(ctrl.next_breakpoint(t_cur, st.modes), t_max)
            try:
                sol = solve_ivp(fun, (t_cur, t_bp), z0, method=method, rtol=s.rtol, atol=s.atol, events=funs,
                                dense_output=record,
                                first_step=None if first_step is None else min(first_step, t_bp - t_cur))
            except (ValueError, RuntimeError, np.linalg.LinAlgError) as err:
                raise _Stop("integration_failed", f"{phase}: {err}") from None
            if sol.status == -1:
                raise _Stop("integration_failed", f"{phase}: {sol.message}")
            pieces.append(sol)
            hit = None
            for k, te in enumerate(sol.t_events):
                if len(te) and (hit is None or te[0] < hit[0]):
                    hit = (float(te[0]), k)
            if hit is not None:
                name, leg = names[hit[1]]
                z = np.array(sol.y_events[hit[1]][0], float)
                return name, leg, hit[0], z, pieces, evaluate, soil_legs
            if t_bp >= t_max:
                return None, None, float(sol.t[-1]), sol.y[:, -1].copy(), pieces, evaluate, soil_legs
            t_cur, z0 = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.t.size > 2:  # restart with the last full step
                first_step = float(sol.t[-2] - sol.t[-3]) or None

    # ------------------------------------------------------------------ the run
    def run(self, state: HybridState | None = None, strides: int | None = None, record: bool | None = None,
            stop_at_apex: int | None = None, apex_start: bool = False):
        """Simulate from ``state`` (default :meth:`initial_state`).

        Parameters
        ----------
        strides : int, optional
            Strides to complete (default the settings').
        record : bool, optional
        stop_at_apex : int, optional
            Stop at the n-th apex event (return-map evaluations).
        apex_start : bool
            ``state`` is at an apex: apply the stride feedback there first.

        Returns
        -------
        _RunOutput
        """
        s = self.settings
        strides = s.strides if strides is None else strides
        record = s.record if record is None else record
        if state is None:
            self.spots = {}
            st = self.initial_state()
        else:
            st = state.copy()
        if apex_start:
            self._feedback_at_apex(st)
        out = _RunOutput(record=record, legs=self.legs, layout=self.layout)
        T_ref = self.ref.stride_time
        energy = self._energy(st)
        stride_start = dict(t=st.t, x=float(st.x[0]), energy=energy, work=np.zeros(4), impact=0.0,
                            td_angles={})
        work = np.zeros(4)
        impact_loss = 0.0
        apex_count = 0
        completed = 0
        reason, detail, slip = "completed", "", None
        n_events = 0
        while True:
            t_max = stride_start["t"] + s.stall_factor * T_ref
            try:
                name, leg, t, z, pieces, evaluate, soil_legs = self._integrate(st, t_max, record)
            except _Stop as stop:
                reason, detail, slip = stop.reason, stop.detail, stop.slip
                break
            ph = self.model.phase(st.phase)
            nx, ns = ph.nx, len(soil_legs)
            if record:
                out.sample(self, st, pieces, evaluate, soil_legs, t, z)
            work += z[nx + 2 * ns:]
            st.t = t
            st.x = z[:nx].copy()
            for k, lg in enumerate(soil_legs):
                st.foot_state[lg] = np.array([z[nx + k], z[nx + ns + k]])
            if name is None:
                reason, detail = "stalled", (f"no touchdown of the {self.ref.reference_leg} leg within "
                                             f"{s.stall_factor:g} optimal stride times")
                break
            n_events += 1
            if n_events > s.max_events:
                reason, detail = "stalled", f"more than {s.max_events} events"
                break
            if name == "slip":
                o = evaluate(t, z)[2]
                j = self.legs.index(leg)
                grf = o[5][2 * j:2 * j + 2]
                fx = st.p[self._foot_h[leg]]
                a = self.profile.angle_at(fx)
                ft = grf[0] * math.cos(a) + grf[1] * math.sin(a)
                fn = -grf[0] * math.sin(a) + grf[1] * math.cos(a)
                mu = self.profile.ground_at(fx).mu
                ratio = abs(ft) / fn if fn > 0 else math.inf
                slip = SlipReport(leg, HILDEBRAND_FEET.get(leg, leg), t, float(ratio), mu)
                reason = "slip"
                detail = (f"the {leg} foot ({slip.foot}) slipped at t = {t:.4f} s: |F_t|/F_n = {ratio:.3f} "
                          f"> mu = {mu:g}")
                break
            if name in ("fall_low", "fall_pitch"):
                reason = "fall"
                detail = (f"body CoM within {self.fall_height:.3f} m of the ground" if name == "fall_low"
                          else f"|pitch| reached {s.max_pitch:.3f} rad") + f" at t = {t:.4f} s"
                break
            if name == "off_terrain":
                reason, detail = "off_terrain", f"the robot reached the end of the terrain at t = {t:.4f} s"
                break
            if name == "apex":
                apex_count += 1
                out.apex.append((st.copy(), apex_count))
                st.apex_flight = False
                if stop_at_apex is not None and apex_count >= stop_at_apex:
                    reason, detail = "apex", f"apex {apex_count}"
                    break
                self._feedback_at_apex(st)
                continue
            if name == "cleared":
                st.armed[leg] = True
                continue
            if name in ("max_compression", "reversal", "reloaded"):
                foot = st.feet[leg]
                depth = foot.surface - st.foot_state[leg][0]
                if name == "max_compression":
                    foot.x_m = max(foot.x_m, depth)
                    foot.branch = "restitution"
                elif name == "reversal":
                    foot.branch = "reloading"
                else:
                    foot.branch = "compression"
                foot.max_depth = max(foot.max_depth, depth)
                continue
            # touchdown (or a scuff, which lands the foot where it is) / lift-off
            e_before = self._energy(st)
            queue = [(name, leg)]
            n_batch = 0
            landed_ref = False
            try:
                while queue:
                    kind, lg = queue.pop(0)
                    before = st.phase
                    if kind in ("touchdown", "scuff"):
                        gamma = self._leg_angle(st, lg)
                        self._touchdown(st, lg)
                        stride_start["td_angles"][lg] = gamma
                        landed_ref = landed_ref or lg == self.ref.reference_leg
                    else:
                        self._liftoff(st, lg)
                    out.events.append({"t": t, "kind": kind, "leg": lg, "phase_before": before,
                                       "phase_after": st.phase})
                    n_batch += 1
                    queue += self._simultaneous(st, exclude=lg)
            except _Stop as stop:
                reason, detail, slip = stop.reason, stop.detail, stop.slip
                break
            e_after = self._energy(st)
            impact_loss += e_before - e_after
            # the apex flight: a flight entered from the phase the optimal stride's apex flight follows
            st.apex_flight = (not self.model.phase(st.phase).stance_legs
                              and any(e["phase_before"] == self.ref.apex_after for e in out.events[-n_batch:]))
            if landed_ref:
                completed += 1
                out.strides.append(self._stride_record(completed, stride_start, st, e_after, work, impact_loss))
                stride_start = dict(t=t, x=float(st.x[0]), energy=e_after, work=work.copy(), impact=impact_loss,
                                    td_angles={})
                if completed >= strides:
                    reason, detail = "completed", f"{completed} strides"
                    break
        out.stop = (reason, detail, slip, st.t)
        out.final_state = st
        out.completed = completed
        return out

    # ------------------------------------------------------------------ events
    def _leg_angle(self, st: HybridState, leg: str) -> float:
        idx = self._angle_index(st.phase)[leg]
        return float(st.x[idx[0]]) if idx else float("nan")

    def _energy(self, st: HybridState) -> float:
        soil_legs = tuple(leg for leg in self.legs if leg in st.feet)
        ev = phase_evaluator(self.model, st.phase, soil_legs, self.settings.foot_mass)
        yf = np.array([st.foot_state[leg][0] for leg in soil_legs])
        vf = np.array([st.foot_state[leg][1] for leg in soil_legs])
        return float(ev(st.x, yf, vf, np.zeros(2), st.p, np.zeros(len(soil_legs)))[9][0])

    def _touchdown(self, st: HybridState, leg: str) -> None:
        stance = list(self.layout.stance_of(st.phase))
        stance[self.legs.index(leg)] = True
        target = self.layout.phase_of(tuple(stance))
        fn = transition_evaluator(self.model, st.phase, target)
        res = fn(st.x, st.p)
        st.phase, st.x, st.p = target, res[0], res[1]
        st.modes[leg] = ("stance", st.t)
        self._land_on_ground(st, leg)
        out = self._evaluate_state(st)
        j = self.legs.index(leg)
        F, ldot = float(out[4][j]), float(out[10][j])
        tol = 1e-9 * self.weight
        if F < -tol or (F <= tol and ldot >= 0):  # (with c = 0, F = 0 at touchdown: compressing?)
            raise _Stop("no_stance", f"the {leg} leg touched down at t = {st.t:.4f} s extending "
                                     f"(axial force {F:.3g} N, length rate {ldot:.3g} m/s): no stance")

    def _liftoff(self, st: HybridState, leg: str) -> None:
        stance = list(self.layout.stance_of(st.phase))
        stance[self.legs.index(leg)] = False
        target = self.layout.phase_of(tuple(stance))
        fn = transition_evaluator(self.model, st.phase, target)
        if leg in st.feet:
            foot = st.feet.pop(leg)
            yf = st.foot_state.pop(leg)[0]
            ground = self.profile.ground_at(st.p[self._foot_h[leg]])
            depth = foot.surface - yf
            self.spots[foot.segment] = ground.soil.after_impact(foot.spot, max(depth, 0.0))
        res = fn(st.x, st.p)
        st.phase, st.x, st.p = target, res[0], res[1]
        st.modes[leg] = ("air", st.t)
        st.offsets.pop(leg, None)  # a stride correction holds from one apex to the leg's next lift-off
        h = self._foot_height(st, leg, memory=False)
        st.armed[leg] = h > 0
        st.floor[leg] = min(h, 0.0)

    def _evaluate_state(self, st: HybridState):
        soil_legs = tuple(leg for leg in self.legs if leg in st.feet)
        ev = phase_evaluator(self.model, st.phase, soil_legs, self.settings.foot_mass)
        yf = np.array([st.foot_state[leg][0] for leg in soil_legs])
        vf = np.array([st.foot_state[leg][1] for leg in soil_legs])
        u = self.controller.torque(st.t, st.x, self._angle_index(st.phase), st.modes, st.offsets)
        fs = np.array([self._soil_force(st, leg, yf[k], vf[k]) for k, leg in enumerate(soil_legs)])
        return ev(st.x, yf, vf, u, st.p, fs)

    def _leg_force(self, st: HybridState, leg: str) -> float:
        return float(self._evaluate_state(st)[4][self.legs.index(leg)])

    def _foot_height(self, st: HybridState, leg: str, memory: bool = True) -> float:
        j = self.legs.index(leg)
        foot = self._evaluate_state(st)[6][2 * j:2 * j + 2]
        return float(foot[1] - self._ground_height(foot[0], memory))

    def _simultaneous(self, st: HybridState, exclude: str) -> list:
        """Further events due at the same instant (another foot at the ground, another leg at F = 0)."""
        ph = self.model.phase(st.phase)
        out = []
        for leg in ph.airborne_legs:
            if leg != exclude and st.armed[leg] and self._foot_height(st, leg) < -_TOL_EVENT:
                out.append(("touchdown", leg))
        for leg in ph.stance_legs:
            if leg != exclude and st.modes[leg][1] < st.t and self._leg_force(st, leg) < -_TOL_EVENT:
                out.append(("liftoff", leg))
        return out[:1]

    def _stride_record(self, index, start, st, e_end, work, impact_loss) -> StrideRecord:
        lay = self.layout
        names = list(self.model.phase(st.phase).state_names)
        vals = dict(zip(names, st.x))
        ref_leg = self.ref.reference_leg
        foot_y = st.p[self._foot_v[ref_leg]]
        body = np.array([vals[lay.vertical] - foot_y, vals[lay.angle], vals[f"{lay.horizontal}_dot"],
                         vals[f"{lay.vertical}_dot"], vals[f"{lay.angle}_dot"]])
        diff = body - self.ref.body_states
        keys = (lay.vertical, lay.angle, f"{lay.horizontal}_dot", f"{lay.vertical}_dot", f"{lay.angle}_dot")
        drift = {k: float(v) for k, v in zip(keys, diff)}
        drift["max_abs"] = float(np.max(np.abs(diff)))
        w = work - start["work"]
        imp = impact_loss - start["impact"]
        dE = e_end - start["energy"]
        dur = st.t - start["t"]
        adv = float(st.x[0]) - start["x"]
        return StrideRecord(
            index=index, t_start=start["t"], t_end=st.t, duration=dur, advance=adv,
            speed=adv / dur if dur > 0 else float("nan"), drift=drift,
            energy_start=start["energy"], energy_end=e_end, actuator_work=float(w[0]),
            actuator_abs_work=float(w[1]), damper_work=float(w[2]), soil_work=float(w[3]), impact_loss=float(imp),
            energy_balance_error=float(dE - (w[0] + w[2] + w[3] - imp)),
            touchdown_angles={k: float(v) for k, v in start["td_angles"].items()})

    # ------------------------------------------------------------------ return map
    def section_vector(self, st: HybridState) -> tuple[np.ndarray, list]:
        """z at an apex: the flight state without x, then the controller clocks."""
        names = list(self.model.phase(st.phase).state_names)
        z = np.r_[st.x[1:], [st.t - st.modes[leg][1] for leg in self.legs]]
        return z, names[1:] + [f"clock_{leg}" for leg in self.legs]

    def _from_section(self, base: HybridState, z: np.ndarray) -> HybridState:
        st = base.copy()
        nx = st.x.size
        st.x = np.r_[base.x[0], z[:nx - 1]]
        for k, leg in enumerate(self.legs):
            st.modes[leg] = (st.modes[leg][0], st.t - z[nx - 1 + k])
        st.apex_flight = False
        st.offsets = {}
        return st

    def _image(self, apex_state: HybridState, z: np.ndarray, du: np.ndarray | None, spots: dict):
        """Section state one stride after the apex state ``z`` (None if the stride fails).
        ``du``: open-loop stride offsets applied at the start (feedback off)."""
        self.spots = copy.deepcopy(spots)
        st = self._from_section(apex_state, z)
        fb = self.feedback
        if du is not None:
            self._apply_offsets(st, du)
            self.feedback = None
        try:
            o = self.run(st, strides=10**6, record=False, stop_at_apex=1, apex_start=du is None)
        finally:
            self.feedback = fb
        if o.stop[0] != "apex":
            return None
        return self.section_vector(o.apex[-1][0])[0]

    def linearise(self, apex_state: HybridState, inputs: bool = False):
        """Central differences of the apex-to-apex map: (z0, z1, A, B or None, names), or None.

        With ``inputs`` the stride offsets are perturbed too (B, open loop); A is
        that of the controller in use (with the feedback if one is set and not
        ``inputs``).
        """
        saved = copy.deepcopy(self.spots)
        z0, names = self.section_vector(apex_state)
        tol = (self.settings.rtol, self.settings.atol, self.settings.method)
        self.settings.method = self.settings.return_map_method
        self._check_slip = False
        self.settings.rtol = self.settings.return_map_rtol
        self.settings.atol = 1e-2 * self.settings.return_map_rtol
        try:
            zero = np.zeros(4) if inputs else None
            z1 = self._image(apex_state, z0, zero, saved)
            if z1 is None:
                return None
            n = z0.size
            h = self.settings.return_map_step
            A = np.zeros((n, n))
            for i in range(n):
                dz = h * max(1.0, abs(z0[i]))
                zp, zm = z0.copy(), z0.copy()
                zp[i] += dz
                zm[i] -= dz
                a, b = self._image(apex_state, zp, zero, saved), self._image(apex_state, zm, zero, saved)
                if a is None or b is None:
                    return None
                A[:, i] = (a - b) / (2 * dz)
            B = None
            if inputs:
                B = np.zeros((n, 4))
                for i in range(4):
                    du = np.zeros(4)
                    du[i] = h
                    a, b = self._image(apex_state, z0, du, saved), self._image(apex_state, z0, -du, saved)
                    if a is None or b is None:
                        return None
                    B[:, i] = (a - b) / (2 * du[i])
        finally:
            self.spots = saved
            self.settings.rtol, self.settings.atol, self.settings.method = tol
            self._check_slip = True
        return z0, z1, A, B, names

    def return_map(self, apex_state: HybridState) -> ReturnMap | None:
        """Return map of the controller in use at ``apex_state`` (None if a stride fails)."""
        lin = self.linearise(apex_state)
        if lin is None:
            return None
        z0, z1, J, _, names = lin
        return _return_map(names, z0, z1, J, self.settings.return_map_step)

    def design_feedback(self, apex_state: HybridState) -> StrideFeedback | None:
        """Discrete LQR stride feedback about the optimal orbit's apex ``apex_state``."""
        from scipy.linalg import solve_discrete_are

        lin = self.linearise(apex_state, inputs=True)
        if lin is None:
            return None
        z0, _, A, B, names = lin
        qs, rs = self.settings.feedback_state_scale, self.settings.feedback_input_scale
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
        return StrideFeedback(K=K, z_star=z0, limits=tuple(self.settings.feedback_limits), A=A, B=B,
                              open_loop_moduli=ol, closed_loop_moduli=cl)


def _return_map(names, z0, z1, J, step) -> ReturnMap:
    eig = np.linalg.eigvals(J)
    eig = eig[np.argsort(-np.abs(eig))]
    mod = np.abs(eig)
    return ReturnMap(state_names=list(names), z0=z0, z1=z1, jacobian=J, eigenvalues=eig, moduli=mod,
                     stable=bool(np.all(mod < 1.0)), fixed_point_residual=float(np.max(np.abs(z1 - z0))), step=step)


class _RunOutput:
    """Raw output of :meth:`QuadrupedHybridSimulator.run`."""

    def __init__(self, record: bool, legs, layout):
        self.record = record
        self.legs = legs
        self.layout = layout
        self.rows: dict[str, list] = {}
        self.events: list = []
        self.strides: list = []
        self.apex: list = []
        self.stop = None
        self.final_state = None
        self.completed = 0

    def sample(self, sim: QuadrupedHybridSimulator, st: HybridState, pieces, evaluate, soil_legs, t_end, z_end):
        dt = 1.0 / sim.settings.sample_rate
        t0 = st.t
        k0 = math.floor(t0 / dt) + 1
        k1 = math.ceil(t_end / dt) - 1
        ts = np.r_[t0, np.arange(k0, k1 + 1) * dt, t_end] if k1 >= k0 else np.array([t0, t_end])
        Z = np.empty((pieces[0].y.shape[0], ts.size))
        bounds = [p.t[-1] for p in pieces]
        for i, t in enumerate(ts):
            k = min(int(np.searchsorted(bounds, t, side="left")), len(pieces) - 1)
            Z[:, i] = pieces[k].sol(t)
        Z[:, 0] = pieces[0].y[:, 0]
        Z[:, -1] = z_end
        ph = sim.model.phase(st.phase)
        nx = ph.nx
        names = list(ph.state_names)
        lay = self.layout
        for i, t in enumerate(ts):
            z = Z[:, i]
            u, fs, o = evaluate(float(t), z)
            xv = dict(zip(names, z[:nx]))
            row = {"t": float(t), "phase": st.phase, "phase_indicator": ph.indicator,
                   lay.horizontal: xv[lay.horizontal], lay.vertical: xv[lay.vertical], lay.angle: xv[lay.angle]}
            for n in (lay.horizontal, lay.vertical, lay.angle):
                row[f"{n}_dot"] = xv[f"{n}_dot"]
            for j, leg in enumerate(self.legs):
                row[f"tau_{leg}"] = float(u[j])
            for j, leg in enumerate(self.legs):
                row[f"leg_force_{leg}"] = float(o[4][j])
                row[f"grf_{leg}_{lay.horizontal}"] = float(o[5][2 * j])
                row[f"grf_{leg}_{lay.vertical}"] = float(o[5][2 * j + 1])
                row[f"foot_{leg}_{lay.horizontal}"] = float(o[6][2 * j])
                row[f"foot_{leg}_{lay.vertical}"] = float(o[6][2 * j + 1])
                k = soil_legs.index(leg) if leg in soil_legs else None
                row[f"soil_force_{leg}"] = float(fs[k]) if k is not None else 0.0
                row[f"soil_depth_{leg}"] = float(st.feet[leg].surface - z[nx + k]) if k is not None else 0.0
            row[f"com_{lay.horizontal}"] = float(o[7][0])
            row[f"com_{lay.vertical}"] = float(o[7][1])
            row["energy"] = float(o[9][0])
            for leg in self.legs:
                row[f"contact_{HILDEBRAND_FEET[leg]}"] = 1 if leg in ph.stance_legs else 0
            for key, v in row.items():
                self.rows.setdefault(key, []).append(v)

    def table(self) -> dict:
        return {k: np.array(v) if k != "phase" else list(v) for k, v in self.rows.items()}


def _hildebrand(t, contacts, y, notes, label):
    try:
        res = classify(t, contacts, y)
    except InputError as err:
        notes.append(f"{label}: Hildebrand analysis not possible ({err.message()})")
        return None
    return res


def design_stride_feedback(reference: GaitReference, settings: SimulationSettings | None = None,
                           params: np.ndarray | None = None) -> StrideFeedback | None:
    """The apex LQR stride feedback about the optimal orbit, on the optimiser's ground.

    The orbit is periodic only on the flat rigid ground it was optimised for, so
    the linearisation is made there (with ``params``, e.g. another gravity) and the
    gain is then used on any terrain.
    """
    settings = settings or SimulationSettings()
    sim = QuadrupedHybridSimulator(reference, settings, None, params)
    first = sim.run(record=False, stop_at_apex=1)
    if first.stop[0] != "apex":
        return None
    return sim.design_feedback(first.apex[0][0])


def simulate_gait(reference: GaitReference, settings: SimulationSettings | None = None,
                  profile: GroundProfile | None = None, params: np.ndarray | None = None,
                  terrain_name: str = "flat rigid (the optimiser's ground)",
                  feedback: StrideFeedback | None = None) -> HybridSimulationResult:
    """Run the hybrid simulation of a stored stride and report.

    Parameters
    ----------
    reference : GaitReference
    settings : SimulationSettings, optional
    profile : GroundProfile, optional
        Terrain in slope axes (default flat rigid).
    params : numpy.ndarray, optional
        Parameter vector (default the reference's).
    terrain_name : str
    feedback : StrideFeedback, optional
        A stride feedback designed before (:func:`design_stride_feedback`); default:
        designed here when ``settings.stride_feedback``.

    Returns
    -------
    HybridSimulationResult
    """
    settings = settings or SimulationSettings()
    sim = QuadrupedHybridSimulator(reference, settings, profile, params, terrain_name)
    notes = []
    design_time = 0.0
    if settings.stride_feedback and settings.controller == "optimal" and feedback is None:
        t1 = time.perf_counter()
        feedback = design_stride_feedback(reference, settings, params)
        design_time = time.perf_counter() - t1
        if feedback is None:
            notes.append("stride feedback: not designed (the first stride did not reach an apex, or the "
                         "linearisation or the Riccati equation failed); feed-forward and flight PD only")
    if not settings.stride_feedback or settings.controller != "optimal":
        feedback = None
    sim.feedback = feedback
    t0 = time.perf_counter()
    out = sim.run()
    wall = time.perf_counter() - t0
    reason, detail, slip, t_stop = out.stop
    prof = sim.profile
    footprints = [{"segment": int(seg), "x": float(0.5 * (prof.xs[seg] + prof.xs[seg + 1])),
                   "impacts": int(sp.impact - 1), "surface_depth": float(sp.surface),
                   "lambda_c": float(sp.lambda_c), "lambda_r": float(sp.lambda_r)}
                  for seg, sp in sorted(sim.spots.items())]
    lay = sim.layout
    # Hildebrand: optimiser (the stored stride repeated) and simulation
    t_o, c_o = reference.contact_record()
    opt = _hildebrand(t_o, c_o, None, notes, "optimal stride")
    optimal = {"duty_factor": reference.duty_factors(),
               "phase_relationship": None if opt is None else opt.phase_relationship,
               "gait": None if opt is None else opt.gait}
    simulated = {"duty_factor": None, "phase_relationship": None, "gait": None, "steady_from": None}
    table = out.table() if out.record else {}
    if out.record and out.completed >= 2:
        feet = [HILDEBRAND_FEET[leg] for leg in sim.legs]
        contacts = {f: table[f"contact_{f}"] for f in feet}
        res = _hildebrand(table["t"], contacts, table[f"com_{lay.vertical}"], notes, "simulation")
        if res is not None:
            simulated = {"duty_factor": res.duty_factor, "phase_relationship": res.phase_relationship,
                         "gait": res.gait, "steady_from": res.steady_from,
                         "mean_duty_factor": res.mean_duty_factor, "notes": list(res.notes)}
    elif out.record:
        notes.append("fewer than 2 strides: no Hildebrand analysis of the simulation")
    max_ratio = {}
    if table:
        for leg in sim.legs:
            foot = HILDEBRAND_FEET[leg]
            st_mask = np.asarray(table[f"contact_{foot}"]) == 1
            ft = np.asarray(table[f"grf_{leg}_{lay.horizontal}"])[st_mask]
            fn = np.asarray(table[f"grf_{leg}_{lay.vertical}"])[st_mask]
            loaded = fn > settings.slip_tolerance * sim.weight
            max_ratio[foot] = float(np.max(np.abs(ft[loaded]) / fn[loaded])) if np.any(loaded) else None
    df_err = {}
    if simulated["duty_factor"]:
        for f, v in simulated["duty_factor"].items():
            o = optimal["duty_factor"].get(f)
            df_err[f] = None if (v is None or o is None) else abs(v - o)
    strides = out.strides
    drift_max = max((s.drift["max_abs"] for s in strides), default=float("nan"))
    eps = {}
    if strides:
        for key in ("actuator_work", "actuator_abs_work", "damper_work", "soil_work", "impact_loss",
                    "energy_balance_error"):
            eps[key] = float(np.mean([getattr(s, key) for s in strides]))
        eps["energy_balance_error_max"] = float(max(abs(s.energy_balance_error) for s in strides))
        eps["mean_speed"] = float(np.mean([s.speed for s in strides]))
    rm, rm_time = None, 0.0
    if settings.return_map and out.apex:
        t1 = time.perf_counter()
        rm = sim.return_map(out.apex[0][0])
        rm_time = time.perf_counter() - t1
        if rm is None:
            notes.append("return map: a perturbed stride did not reach the next apex")
    elif settings.return_map:
        notes.append("return map: no apex of the apex flight was reached")
    if rm is not None and profile is not None:
        notes.append(f"return map linearised at the first apex on this terrain, which need not lie on a periodic "
                     f"orbit here (fixed-point residual {rm.fixed_point_residual:.3g})")
    if not sim.profile.rigid:
        notes.append("compliant soil: the stance foot is a small mass on the soil law; the energy balance "
                     "residual includes the foot's velocity missing from the leg's inertial terms")
    return HybridSimulationResult(
        strides_requested=settings.strides, strides_completed=out.completed, stopped_because=reason,
        stop_detail=detail, stop_time=float(t_stop), slip=slip, strides=strides, drift_max=drift_max,
        energy_per_stride=eps, return_map=rm, optimal=optimal, simulated=simulated, duty_factor_error=df_err,
        samples=table, events=out.events, wall_time=wall, return_map_time=rm_time, settings=settings,
        terrain=terrain_name, notes=notes, stride_feedback=feedback, feedback_design_time=design_time,
        max_friction_ratio=max_ratio, footprints=footprints)


__all__ = [
    "STOP_REASONS",
    "FeedForwardPD",
    "HybridSimulationResult",
    "HybridState",
    "PassiveController",
    "QuadrupedHybridSimulator",
    "ReturnMap",
    "SimulationSettings",
    "SlipReport",
    "StrideFeedback",
    "StrideRecord",
    "design_stride_feedback",
    "simulate_gait",
]
