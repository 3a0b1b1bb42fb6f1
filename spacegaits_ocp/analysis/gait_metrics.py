"""Scalar descriptors of a solved biped step (for summary.json and comparisons)."""

from __future__ import annotations

import numpy as np

from spacegaits_ocp.transcription.solution import Solution


def biped_metrics(sol: Solution, samples: int = 401) -> dict:
    """Gait, energy and CoM descriptors of one step.

    Returns
    -------
    dict
        ``step_length`` [m], ``step_time`` [s], ``speed`` [m/s],
        ``max_stance_spring_energy`` [J] (max of k q3^2 / 2),
        ``com_vertical_excursion`` [m] (max - min of the CoM height),
        ``com_mid_step_rise`` [m] (CoM height at T/2 minus at t = 0),
        ``com_rise_above_impact`` / ``com_drop_below_impact`` [m] (max of y - y(0) and of
        y(0) - y over the step), ``com_shape``: "arc" when the CoM rises above its impact
        height more than it sinks below it (an inverted pendulum), else "dip" (a spring-mass
        compression), ``max_grf_y`` [N], ``max_stance_motor_force`` [N],
        ``spring_share_of_stance_leg_force`` [-] (int |k q3| / (int |u3| + int |k q3|)),
        ``J1_total_actuation`` [-] (J1 of u - K q, i.e. with the spring counted as a motor).
    """
    t = np.linspace(0.0, sol.step_time, samples)
    tab = sol.sample(t)
    k = sol.stiffness
    com_y = tab["com_y"]
    mid = float(sol.sample(np.array([0.5 * sol.step_time]))["com_y"][0])
    rise = mid - float(com_y[0])
    spring = np.abs(tab["spring_stance"])
    motor = np.abs(tab["u3"])
    share = float(np.trapezoid(spring, t) / max(np.trapezoid(spring, t) + np.trapezoid(motor, t), 1e-12))
    par = sol.params
    total = np.vstack([tab["u1"], tab["u2"], tab["leg_force_stance"], tab["leg_force_swing"]])
    J1_total = float(np.trapezoid(np.sum(total**2, axis=0), t)
                     / (par.total_mass * par.gravity * sol.step_length))
    return {
        "step_length": sol.step_length,
        "step_time": sol.step_time,
        "speed": sol.speed,
        "max_stance_spring_energy": float(np.max(0.5 * k * tab["q3"] ** 2)),
        "com_vertical_excursion": float(com_y.max() - com_y.min()),
        "com_mid_step_rise": rise,
        "com_rise_above_impact": float(com_y.max() - com_y[0]),
        "com_drop_below_impact": float(com_y[0] - com_y.min()),
        "com_shape": "arc" if com_y.max() - com_y[0] > com_y[0] - com_y.min() else "dip",
        "max_grf_y": float(tab["grf_y"].max()),
        "max_stance_motor_force": float(motor.max()),
        "spring_share_of_stance_leg_force": share,
        "J1_total_actuation": J1_total,
    }
