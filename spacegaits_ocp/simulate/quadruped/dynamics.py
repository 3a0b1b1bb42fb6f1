"""Per-phase numeric Functions of the hybrid quadruped simulator, composed from the model.

One source of the equations: every expression here is a composition of the
model's own phase Functions (``ode``, ``outputs``, ``energy``, ``mass_matrix``)
of :mod:`spacegaits_ocp.models.virtual_leg`; nothing of the dynamics is
written a second time.

Rigid ground
    The phase's ``ode`` with the stance feet pinned (phase constants in p).

Compliant soil (a small foot mass on the soil law)
    A stance leg standing on a soil gets a foot point mass ``m_f`` [kg] that
    moves normal to the slope axes (its position along the slope stays where
    it landed: no slip, checked by Coulomb).  Extra states per such leg:
    ``y_f`` [m] (foot height, slope-normal) and ``v_f`` [m/s].  The model's
    stance equations are evaluated with the foot parameter ``foot_<leg>_v = y_f``
    (so spring length, angle and hip torque act from the foot's current place)
    and corrected for the foot's velocity in the damper: the true leg length
    rate is ``ldot + e_y v_f`` (``e`` unit vector hip -> foot), so the axial
    force changes by ``dF = -c e_y v_f``; it enters the body as the
    generalized force ``dF dl/dq`` (``qdd += M^-1 dl/dq^T dF``, with the
    model's mass matrix and the Jacobian of its ``leg_length`` output).  The
    foot obeys ``m_f vdot_f = F_soil - GRF_y - m_f g cos(phi)`` where ``GRF``
    is the model's ground-reaction output (the force the leg puts on the
    ground) plus ``-dF e``.  Not modelled: the foot's velocity in the leg's
    own inertial terms (with ``m_l > 0`` the leg angle rate misses
    ``e x v_f / l``, a few per cent of the foot's small velocity).

Function signature (both cases): ``(x (nx,), yf (ns,), vf (ns,), u (2,), p, F_soil (ns,))`` ->
``xdot (nx,), vfdot (ns,), hip_rate (2,), damper_power (1,), leg_force (2,), grf (4,),
foot (4,), com (2,), com_velocity (2,), energy (1,), leg_rate (2,)`` where the per-leg
outputs are in leg order (zero for an airborne leg's force and GRF), ``ns``
is the number of stance legs on soil, ``leg_rate`` the stance legs' length rates
[m/s] (0 airborne), and ``energy`` is the model's total
mechanical energy (plus the feet's kinetic and gravitational energy on soil).
"""

from __future__ import annotations

import casadi as ca

from spacegaits_ocp.fast_function import FastFunction
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES, VirtualLegModel

#: Output names of :func:`build_phase_function`, in order.
OUTPUT_NAMES = ("xdot", "vfdot", "hip_rate", "damper_power", "leg_force", "grf", "foot", "com", "com_velocity",
                "energy", "leg_rate")


def _role(layout, role: str, j: int | None = None) -> int:
    if j is not None:
        role = role.replace("_a", "_" + "ab"[j])
    return PARAM_ROLES.index(role)


def build_phase_function(model: VirtualLegModel, phase: str, soil_legs: tuple[str, ...] = (),
                         foot_mass: float = 0.02) -> ca.Function:
    """The simulator's Function of one phase (see the module docstring).

    Parameters
    ----------
    model : VirtualLegModel
    phase : str
        Phase name.
    soil_legs : tuple of str
        Stance legs of this phase standing on a compliant soil (in leg order).
    foot_mass : float
        m_f [kg] of a foot on soil, > 0.
    """
    layout = model.layout
    ph = model.phase(phase)
    nq = ph.nq
    x = ca.SX.sym("x", ph.nx)
    ns = len(soil_legs)
    yf = ca.SX.sym("yf", ns)
    vf = ca.SX.sym("vf", ns)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", ph.np)
    fs = ca.SX.sym("F_soil", ns)
    pe = ca.SX(p)
    for k, leg in enumerate(soil_legs):
        if leg not in ph.stance_legs:
            raise ValueError(f"{phase}: leg {leg} on soil is not a stance leg")
        j = layout.legs.index(leg)
        pe[_role(layout, "foot_a_v", j)] = yf[k]
    c = p[PARAM_ROLES.index("damping")]
    g = p[PARAM_ROLES.index("gravity")]
    phi = p[PARAM_ROLES.index("incline")]
    xd = ph.ode(x=x, u=u, p=pe)["xdot"]
    out0 = ph.outputs(x=x, xdot=xd, u=u, p=pe)
    dqdd = ca.SX.zeros(nq)
    dF = {}
    e_of = {}
    if ns:
        M = ph.mass_matrix(x=x, p=pe)["M"]
        for k, leg in enumerate(soil_legs):
            hip, foot = out0[f"hip_{leg}"], out0[f"foot_{leg}"]
            length = out0[f"leg_length_{leg}"]
            e = (foot - hip) / length
            e_of[leg] = e
            dF[leg] = -c * e[1] * vf[k]
            dl_dq = ca.jacobian(length, x)[:, :nq]
            dqdd += ca.solve(M, dl_dq.T * dF[leg])
    xd_true = ca.vertcat(xd[:nq], xd[nq:] + dqdd)
    out = ph.outputs(x=x, xdot=xd_true, u=u, p=pe)
    hip_rate = ca.vertcat(*[out[f"hip_rate_{leg}"] for leg in layout.legs])
    damper = 0
    forces, grfs, feet, rates = [], [], [], []
    soil_grf = {}
    for leg in layout.legs:
        F = out[f"leg_force_{leg}"]
        grf = out[f"grf_{leg}"]
        ldot = out[f"leg_length_rate_{leg}"]
        if leg in dF:
            F = F + dF[leg]
            grf = grf - dF[leg] * e_of[leg]
            ldot = ldot + e_of[leg][1] * vf[soil_legs.index(leg)]
            soil_grf[leg] = grf
        if leg in ph.stance_legs:
            damper = damper - c * ldot**2
        forces.append(F)
        rates.append(ldot)
        grfs.append(grf)
        feet.append(out[f"foot_{leg}"])
    vfdot = ca.vertcat(*[(fs[k] - soil_grf[leg][1]) / foot_mass - g * ca.cos(phi)
                         for k, leg in enumerate(soil_legs)]) if ns else ca.SX.zeros(0)
    en = ph.energy(x=x, p=pe)
    energy = en["kinetic"] + en["potential_gravity"] + en["potential_spring"]
    for k in range(ns):
        # the foot moves along the slope normal only: gravity's normal component does work on it
        energy += 0.5 * foot_mass * vf[k] ** 2 + foot_mass * g * ca.cos(phi) * yf[k]
    fn = ca.Function(
        f"sim_{layout.model}_{phase}" + ("_soil_" + "_".join(soil_legs) if ns else ""),
        [x, yf, vf, u, p, fs],
        [xd_true, vfdot, hip_rate, damper, ca.vertcat(*forces), ca.vertcat(*grfs), ca.vertcat(*feet),
         out["com"], out["com_velocity"], energy, ca.vertcat(*rates)],
        ["x", "yf", "vf", "u", "p", "F_soil"], list(OUTPUT_NAMES))
    return fn


#: Built evaluators by (id(model), ...); the models themselves are cached per process.
_EVALUATORS: dict = {}


def phase_evaluator(model: VirtualLegModel, phase: str, soil_legs: tuple[str, ...] = (),
                    foot_mass: float = 0.02) -> FastFunction:
    """Buffered :func:`build_phase_function` (built once per process and arguments)."""
    key = ("phase", id(model), phase, tuple(soil_legs), float(foot_mass))
    if key not in _EVALUATORS:
        _EVALUATORS[key] = (model, FastFunction(build_phase_function(model, phase, tuple(soil_legs), foot_mass)))
    return _EVALUATORS[key][1]


def transition_evaluator(model: VirtualLegModel, source: str, target: str) -> FastFunction:
    """Buffered transition map of the model (``x, p -> x_post, p_post[, foot_<leg>]``)."""
    key = ("transition", id(model), source, target)
    if key not in _EVALUATORS:
        _EVALUATORS[key] = (model, FastFunction(model.transition(source, target).map))
    return _EVALUATORS[key][1]


__all__ = ["OUTPUT_NAMES", "build_phase_function", "phase_evaluator", "transition_evaluator"]
