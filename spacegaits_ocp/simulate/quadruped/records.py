"""What a hybrid run reports: per stride (:class:`StrideRecord`), a slip (:class:`SlipReport`)
and the whole run (:class:`HybridSimulationResult`).

The report: strides survived and why the run stopped, per stride the drift of the
body state at the reference leg's touchdown from the optimal one, energy and work
per stride (with the energy balance residual), the return-map multipliers at apex
(:mod:`spacegaits_ocp.simulate.quadruped.return_map`), and the Hildebrand duty factors
and phase relationship of the simulated motion beside the optimiser's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from spacegaits_ocp.models.quadruped_controllers import StrideFeedback
from spacegaits_ocp.simulate.quadruped.return_map import ReturnMap
from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings

#: Why a run stopped.
STOP_REASONS = ("completed", "fall", "slip", "no_stance", "stalled", "off_terrain", "integration_failed",
                "apex")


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
        The same of the simulated motion
        (:func:`~spacegaits_ocp.analysis.hildebrand.classify`; None entries when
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


__all__ = ["STOP_REASONS", "HybridSimulationResult", "SlipReport", "StrideRecord"]
