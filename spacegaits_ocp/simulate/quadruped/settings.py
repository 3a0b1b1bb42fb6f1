"""Settings of a hybrid run of a stored quadruped stride (:class:`SimulationSettings`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacegaits_ocp.errors import InputError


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
        (:class:`~spacegaits_ocp.models.quadruped_controllers.StrideFeedback`): at each
        apex, offsets of both legs' touchdown angles and constant stance-torque offsets
        for their next stances, from a discrete LQR on the numerically linearised
        apex-to-apex map.  False: feed-forward and flight PD only.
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
        for key in ("friction_tolerance", "slip_tolerance"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and v >= 0):
                raise InputError(source, key, v, "a number >= 0")
        if not self.pd_damping >= 0:
            raise InputError(source, "pd_damping", self.pd_damping, ">= 0")


__all__ = ["SimulationSettings"]
