"""Physics checks of the quadruped virtual-leg models (sagittal and coronal).

Seed 001 section 2.4 eq. (1)-(6); reading in shared/spec/quadruped.md.
"""

from __future__ import annotations

import dataclasses
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_coronal import CoronalParameters, coronal_model
from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters, sagittal_model

MODELS = {
    "sagittal": (sagittal_model, SagittalParameters),
    "coronal": (coronal_model, CoronalParameters),
}


# ----------------------------------------------------------------------------- helpers


def _model(name):
    build, params_cls = MODELS[name]
    return build(), params_cls


def _pname(model, role):
    return model.layout.param(role)


def _par(model, params, role):
    return getattr(params, _pname(model, role))


def random_setup(model, params, phase_name, rng):
    """Random state x of a phase and parameters with the stance feet placed
    so that the stance legs are 0.22-0.30 m long (l0 = 0.30 m)."""
    lay = model.layout
    stance = lay.stance_of(phase_name)
    th = rng.uniform(-0.3, 0.3)
    body = np.array([rng.uniform(-0.2, 0.2), rng.uniform(0.26, 0.34)])
    half = _par(model, params, "half_distance")
    axis = np.array([np.cos(th), np.sin(th)])
    q = [body[0], body[1], th]
    changes = {}
    for j in range(2):
        hip = body + (-1 if j == 0 else 1) * half * axis
        gam = rng.uniform(-0.45, 0.45)
        if stance[j]:
            length = rng.uniform(0.22, 0.30)
            foot = hip + length * np.array([np.sin(gam), -np.cos(gam)])
            ab = "ab"[j]
            changes[_pname(model, f"foot_{ab}_h")] = foot[0]
            changes[_pname(model, f"foot_{ab}_v")] = foot[1]
        else:
            q.append(gam)
    qd = list(rng.uniform(-1.0, 1.0, 2)) + list(rng.uniform(-2.0, 2.0, len(q) - 2))
    return np.array(q + qd), dataclasses.replace(params, **changes)


def call(fn, *args):
    """Evaluate a CasADi Function on numpy arrays: dict of name -> flat ndarray."""
    res = fn.call(dict(zip(fn.name_in(), [ca.DM(np.asarray(a, dtype=float)) for a in args])))
    return {k: np.array(v).ravel() for k, v in res.items()}


def ode_eval(phase, x, u, p):
    return call(phase.ode, x, u, p)["xdot"]


def rigid_bodies(model, phase, x, params):
    """(mass, inertia, position, velocity, angular velocity) of body and legs,
    computed here from the state and the leg angles and rates (not from the
    model's own mechanics)."""
    lay = model.layout
    nq = phase.nq
    q, qd = x[:nq], x[nq:]
    xdot = np.zeros_like(x)
    out = call(phase.outputs, x, xdot, np.zeros(2), params.to_vector())
    m, inertia = _par(model, params, "body_mass"), _par(model, params, "body_inertia")
    m_l, i_l = _par(model, params, "leg_mass"), _par(model, params, "leg_inertia")
    l_l, half = _par(model, params, "leg_com"), _par(model, params, "half_distance")
    th, thd = q[2], qd[2]
    items = [(m, inertia, q[:2], qd[:2], thd)]
    for j, leg in enumerate(lay.legs):
        s = -1 if j == 0 else 1
        hip = q[:2] + s * half * np.array([np.cos(th), np.sin(th)])
        hip_dot = qd[:2] + s * half * thd * np.array([-np.sin(th), np.cos(th)])
        g, gd = out[f"leg_angle_{leg}"][0], out[f"leg_angle_rate_{leg}"][0]
        e, n = np.array([np.sin(g), -np.cos(g)]), np.array([np.cos(g), np.sin(g)])
        items.append((m_l, i_l, hip + l_l * e, hip_dot + l_l * gd * n, gd))
    return items


def momenta(items, point):
    """Linear momentum (2,), angular momentum about point, kinetic energy."""
    P = sum(mi * v for mi, _, _, v, _ in items)
    H = sum(ii * w + mi * ((r - point)[0] * v[1] - (r - point)[1] * v[0]) for mi, ii, r, v, w in items)
    T = sum(0.5 * mi * v @ v + 0.5 * ii * w**2 for mi, ii, _, v, w in items)
    return P, H, T


def total_energy(phase, x, p):
    e = call(phase.energy, x, p)
    return e["kinetic"][0] + e["potential_gravity"][0] + e["potential_spring"][0], e


# ----------------------------------------------------------------------------- seed eq. (4)-(6)


def seed_terms(body, th, vel, thd, legs, m, inertia, k, c, d, g, phi):
    """Right-hand-side terms of the seed's eq. (4), (5), (6) AS PRINTED, in order.

    ``legs`` maps "r" / "f" to (foot (2,), l0, tau) for the stance legs; the
    other leg's terms are dropped (the seed's single-stance rule).  Geometry as
    the printed equations imply: hips at CoM -/+ d (cos th, sin th), gamma the
    foot's angle from the downward vertical (foot ahead positive), so the
    spring pushes the body along (-sin gamma, cos gamma).

    Returns a list of (equation 0/1/2 for xdd/ydd/thdd, term value).  All
    signs are those of the OCR'd text: energy balance (below) confirms every one,
    so no sign is corrected.
    """
    terms = [(0, -m * g * np.sin(phi)), (1, -m * g * np.cos(phi))]
    for side, (foot, l0, tau) in legs.items():
        l, gam, e, hip_dot = seed_leg(side, foot, body, th, vel, thd, d)
        ldot = -hip_dot @ e
        sg, cg = np.sin(gam), np.cos(gam)
        # eq. (4): - k (l0 - l) sin g + c ldot sin g - tau cos g / l
        terms += [(0, -k * (l0 - l) * sg), (0, c * ldot * sg), (0, -tau * cg / l)]
        # eq. (5): + k (l0 - l) cos g - c ldot cos g - tau sin g / l
        terms += [(1, k * (l0 - l) * cg), (1, -c * ldot * cg), (1, -tau * sg / l)]
        # eq. (6)
        cd = np.cos(gam - th)
        if side == "r":
            terms += [(2, -k * d * (l0 - l) * cd), (2, c * d * ldot * cd),
                      (2, (d * np.sin(gam - th) - l) * tau / l)]
        else:
            terms += [(2, k * d * (l0 - l) * cd), (2, -c * d * ldot * cd),
                      (2, -(d * np.sin(gam - th) + l) * tau / l)]
    return terms


def seed_leg(side, foot, body, th, vel, thd, d):
    """Geometry of one seed VLeg with its foot pinned: length l, angle gamma from the
    downward vertical, unit vector e hip -> foot, hip velocity."""
    s = -1 if side == "r" else 1
    hip = body + s * d * np.array([np.cos(th), np.sin(th)])
    hip_dot = vel + s * d * thd * np.array([-np.sin(th), np.cos(th)])
    diff = foot - hip
    l = np.hypot(*diff)
    return l, np.arctan2(diff[0], -diff[1]), diff / l, hip_dot


def seed_accelerations(terms, m, inertia, signs=None):
    acc = np.zeros(3)
    for i, (eq, val) in enumerate(terms):
        acc[eq] += (1.0 if signs is None else signs[i]) * val
    return acc / np.array([m, m, inertia])


def seed_power_mismatch(acc, body, th, vel, thd, legs, m, inertia, k, c, d, g, phi):
    """dE/dt of the seed's massless system minus (-c ldot^2 + tau (gamma_dot - theta_dot))."""
    dE = m * vel @ acc[:2] + inertia * thd * acc[2] + m * g * (np.sin(phi) * vel[0] + np.cos(phi) * vel[1])
    power = 0.0
    for side, (foot, l0, tau) in legs.items():
        l, gam, e, hip_dot = seed_leg(side, foot, body, th, vel, thd, d)
        n = np.array([np.cos(gam), np.sin(gam)])
        ldot, gdot = -hip_dot @ e, -(hip_dot @ n) / l
        dE -= k * (l0 - l) * ldot
        power += -c * ldot**2 + tau * (gdot - thd)
    return dE - power


def _massless(model, params):
    return dataclasses.replace(params, **{_pname(model, "leg_mass"): 0.0, _pname(model, "leg_inertia"): 0.0})


def _seed_case(model, params, phase_name, rng):
    """A random massless-leg state, torques, and the seed's inputs for it."""
    pars = dataclasses.replace(_massless(model, params), **{_pname(model, "incline"): rng.uniform(-0.3, 0.3)})
    x, pars = random_setup(model, pars, phase_name, rng)
    phase = model.phase(phase_name)
    nq = phase.nq
    u = rng.uniform(-3.0, 3.0, 2)
    stance = model.layout.stance_of(phase_name)
    legs = {}
    for j, side in enumerate("rf"):
        if stance[j]:
            ab = "ab"[j]
            foot = np.array([_par(model, pars, f"foot_{ab}_h"), _par(model, pars, f"foot_{ab}_v")])
            legs[side] = (foot, _par(model, pars, f"rest_length_{ab}"), u[j])
        else:
            u[j] = 0.0  # a massless airborne leg takes no torque (its row reads 0 = tau)
    args = dict(body=x[:2], th=x[2], vel=x[nq:nq + 2], thd=x[nq + 2], legs=legs,
                m=_par(model, pars, "body_mass"), inertia=_par(model, pars, "body_inertia"),
                k=_par(model, pars, "stiffness"), c=_par(model, pars, "damping"),
                d=_par(model, pars, "half_distance"), g=_par(model, pars, "gravity"),
                phi=_par(model, pars, "incline"))
    return phase, x, u, pars, args


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
def test_massless_double_stance_is_seed_eq_4_to_6(name):
    model, params = _model(name)
    rng = np.random.default_rng(1)
    for _ in range(20):
        phase, x, u, pars, args = _seed_case(model, params(), "double_stance", rng)
        terms = seed_terms(**args)
        acc_seed = seed_accelerations(terms, args["m"], args["inertia"])
        acc = ode_eval(phase, x, u, pars.to_vector())[phase.nq:]
        scale = max(np.abs(acc_seed).max(), args["g"])
        np.testing.assert_allclose(acc, acc_seed, rtol=1e-9, atol=1e-9 * scale)


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
@pytest.mark.parametrize("which", [1, 3])
def test_massless_single_stance_is_seed_eq_4_to_6(name, which):
    """Single stance: the seed's equations without the airborne leg's terms.

    The airborne massless leg's angle has no inertia (ode is singular), so the
    check is on the residual: body rows vanish at the seed's accelerations for
    any airborne-leg acceleration, and the leg row reads 0 = tau = 0.
    """
    model, params = _model(name)
    phase_name = model.layout.phases[which]
    rng = np.random.default_rng(2 + which)
    for _ in range(20):
        phase, x, u, pars, args = _seed_case(model, params(), phase_name, rng)
        acc_seed = seed_accelerations(seed_terms(**args), args["m"], args["inertia"])
        nq = phase.nq
        xdot = np.concatenate([x[nq:], acc_seed, rng.uniform(-50, 50, nq - 3)])
        res = call(phase.residual, x, xdot, u, pars.to_vector())["res"]
        scale = args["m"] * max(np.abs(acc_seed).max(), args["g"])
        assert np.abs(res).max() <= 1e-9 * scale, res


def test_seed_eq_4_to_6_signs_by_energy_balance():
    """The printed signs satisfy dE/dt = -c ldot^2 + tau (gamma_dot - theta_dot)
    at random states, and flipping any single printed term breaks it: energy
    balance decides every sign, and none of the OCR'd signs needs correcting."""
    model, params = _model("sagittal")
    rng = np.random.default_rng(7)
    for _ in range(10):
        _, _, _, _, args = _seed_case(model, params(), "double_stance", rng)
        terms = seed_terms(**args)
        scale = args["m"] * args["g"] * np.abs(args["vel"]).sum() + 1.0
        acc = seed_accelerations(terms, args["m"], args["inertia"])
        assert abs(seed_power_mismatch(acc, **args)) <= 1e-12 * scale
        for i in range(len(terms)):
            signs = np.ones(len(terms))
            signs[i] = -1.0
            acc_f = seed_accelerations(terms, args["m"], args["inertia"], signs)
            if abs(terms[i][1]) > 1e-3:
                assert abs(seed_power_mismatch(acc_f, **args)) > 1e-6 * scale


# ----------------------------------------------------------------------------- residual, Jacobians


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
def test_residual_vanishes_at_ode(name):
    model, params = _model(name)
    rng = np.random.default_rng(11)
    for phase_name, phase in model.phases.items():
        assert phase.ode.name_in() == ["x", "u", "p"] and phase.ode.name_out() == ["xdot"]
        assert phase.residual.name_in() == ["x", "xdot", "u", "p"] and phase.residual.name_out() == ["res"]
        assert phase.energy.name_out() == ["kinetic", "potential_gravity", "potential_spring"]
        for _ in range(10):
            pars = dataclasses.replace(params(), **{_pname(model, "incline"): rng.uniform(-0.3, 0.3)})
            x, pars = random_setup(model, pars, phase_name, rng)
            u = rng.uniform(-3, 3, 2)
            p = pars.to_vector()
            xdot = ode_eval(phase, x, u, p)
            res = call(phase.residual, x, xdot, u, p)["res"]
            assert np.abs(res).max() <= 1e-10 * (1 + np.abs(xdot).max()), (phase_name, res)
            # and the residual does see a wrong acceleration
            xdot_bad = xdot.copy()
            xdot_bad[-1] += 1.0
            assert np.abs(call(phase.residual, x, xdot_bad, u, p)["res"]).max() > 1e-4


def _fd_check(fn, args, rng):
    """CasADi Jacobians of every output w.r.t. every input vs central differences."""
    syms = [ca.SX.sym(n, fn.size1_in(i)) for i, n in enumerate(fn.name_in())]
    outs = fn.call(syms)
    for oi, out in enumerate(outs):
        for ii, s in enumerate(syms):
            jac = ca.Function("j", syms, [ca.jacobian(out, s)])
            J = np.array(jac(*args))
            h = 1e-6
            J_fd = np.zeros_like(J)
            for k in range(s.numel()):
                ap = [np.array(a, dtype=float).copy() for a in args]
                am = [np.array(a, dtype=float).copy() for a in args]
                ap[ii][k] += h
                am[ii][k] -= h
                J_fd[:, k] = (np.array(fn(*ap)[oi] if len(outs) > 1 else fn(*ap)).ravel()
                              - np.array(fn(*am)[oi] if len(outs) > 1 else fn(*am)).ravel()) / (2 * h)
            scale = 1 + np.abs(J).max()
            np.testing.assert_allclose(J, J_fd, atol=2e-6 * scale, rtol=0,
                                       err_msg=f"{fn.name()} d{fn.name_out(oi)}/d{fn.name_in(ii)}")


def test_jacobians_match_finite_differences():
    model, params = _model("sagittal")
    rng = np.random.default_rng(5)
    for phase_name in ("flight", "rear_stance", "double_stance"):
        phase = model.phase(phase_name)
        pars = dataclasses.replace(params(), phi=0.1)
        x, pars = random_setup(model, pars, phase_name, rng)
        u = rng.uniform(-2, 2, 2)
        p = pars.to_vector()
        _fd_check(phase.ode, [x, u, p], rng)
        xdot = ode_eval(phase, x, u, p) + rng.normal(0, 0.1, x.size)
        _fd_check(phase.residual, [x, xdot, u, p], rng)
    # the touchdown impact map (a transcription differentiates through it)
    x, pars = random_setup(model, params(), "flight", rng)
    _fd_check(model.transition("flight", "rear_stance").map, [x, pars.to_vector()], rng)


# ----------------------------------------------------------------------------- energy


def _integrate(phase, x0, p, t_end):
    u = np.zeros(2)
    f = phase.ode
    sol = solve_ivp(lambda t, x: np.array(f(x, u, p)).ravel(), (0, t_end), x0, method="DOP853",
                    rtol=1e-11, atol=1e-12, dense_output=False, t_eval=np.linspace(0, t_end, 21))
    assert sol.success
    return sol


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
def test_flight_is_ballistic_with_constant_angular_momentum(name):
    """Seed eq. (1)-(3): CoM ballistic under g (-sin phi, -cos phi); angular
    momentum about the CoM constant; T + V constant (c = 0, tau = 0)."""
    model, params = _model(name)
    rng = np.random.default_rng(21)
    pars = dataclasses.replace(params(), **{_pname(model, "incline"): 0.15, _pname(model, "damping"): 0.0})
    x0, pars = random_setup(model, pars, "flight", rng)
    phase = model.phase("flight")
    p = pars.to_vector()
    sol = _integrate(phase, x0, p, 0.3)
    g, phi = _par(model, pars, "gravity"), _par(model, pars, "incline")
    gvec = g * np.array([-np.sin(phi), -np.cos(phi)])
    out0 = call(phase.outputs, x0, np.zeros_like(x0), np.zeros(2), p)
    E0, e0 = total_energy(phase, x0, p)
    scale = abs(e0["kinetic"][0]) + abs(e0["potential_gravity"][0]) + abs(e0["potential_spring"][0])
    for t, x in zip(sol.t, sol.y.T):
        out = call(phase.outputs, x, np.zeros_like(x), np.zeros(2), p)
        com = out0["com"] + out0["com_velocity"] * t + 0.5 * gvec * t**2
        np.testing.assert_allclose(out["com"], com, atol=1e-9)
        np.testing.assert_allclose(out["angular_momentum"], out0["angular_momentum"], atol=1e-9)
        E, _ = total_energy(phase, x, p)
        assert abs(E - E0) <= 1e-8 * scale
    # the legs did swing relative to the body (the test is not trivial)
    assert np.ptp(sol.y[3] - sol.y[2]) > 0.05


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
@pytest.mark.parametrize("which", [1, 2, 3])
def test_stance_conserves_energy_without_damping_and_torque(name, which):
    model, params = _model(name)
    phase_name = model.layout.phases[which]
    rng = np.random.default_rng(30 + which)
    changes = {_pname(model, "incline"): -0.1, _pname(model, "damping"): 0.0}
    x0, pars = random_setup(model, dataclasses.replace(params(), **changes), phase_name, rng)
    phase = model.phase(phase_name)
    p = pars.to_vector()
    sol = _integrate(phase, x0, p, 0.12)
    E0, e0 = total_energy(phase, x0, p)
    scale = abs(e0["kinetic"][0]) + abs(e0["potential_gravity"][0]) + abs(e0["potential_spring"][0])
    Es = np.array([total_energy(phase, x, p)[0] for x in sol.y.T])
    assert np.abs(Es - E0).max() <= 1e-8 * scale
    # energy did move between kinetic, gravity and spring (non-trivial motion)
    Vs = np.array([call(phase.energy, x, p)["potential_spring"][0] for x in sol.y.T])
    assert np.ptp(Vs) > 1e-2 * scale


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
def test_power_balance_damping_and_hip_torque(name):
    """dE/dt = sum(-c ldot^2) + sum(tau (gamma_dot - theta_dot)) in every phase."""
    model, params = _model(name)
    rng = np.random.default_rng(41)
    for phase_name, phase in model.phases.items():
        xs, ps = ca.SX.sym("x", phase.nx), ca.SX.sym("p", phase.np)
        us = ca.SX.sym("u", 2)
        e = phase.energy(xs, ps)
        E = e[0] + e[1] + e[2]
        dE = ca.Function("dE", [xs, us, ps], [ca.jtimes(E, xs, phase.ode(xs, us, ps))])
        for _ in range(10):
            pars = dataclasses.replace(params(), **{_pname(model, "incline"): rng.uniform(-0.3, 0.3),
                                                   _pname(model, "damping"): rng.uniform(5, 40)})
            x, pars = random_setup(model, pars, phase_name, rng)
            u = rng.uniform(-3, 3, 2)
            p = pars.to_vector()
            out = call(phase.outputs, x, ode_eval(phase, x, u, p), u, p)
            c = _par(model, pars, "damping")
            power = 0.0
            for j, leg in enumerate(model.layout.legs):
                ldot = out[f"leg_length_rate_{leg}"][0]
                power += -c * ldot**2 + u[j] * out[f"hip_rate_{leg}"][0]
                assert out[f"damper_power_{leg}"][0] == pytest.approx(-c * ldot**2, rel=1e-12, abs=1e-14)
            got = float(dE(x, u, p))
            scale = 1 + abs(power) + pars.total_mass * _par(model, pars, "gravity") * np.abs(x[phase.nq:]).max()
            assert abs(got - power) <= 1e-9 * scale, (phase_name, got, power)


# ----------------------------------------------------------------------------- forces and conditions


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
def test_ground_forces_satisfy_newton_euler(name):
    """sum grf + M g = M a_com and dH_com/dt = sum (foot - com) x grf, with the
    massive legs' perpendicular foot force from the leg's rotational balance."""
    model, params = _model(name)
    rng = np.random.default_rng(51)
    for phase_name in model.layout.phases[1:]:
        phase = model.phase(phase_name)
        xs, xds, us, ps = (ca.SX.sym(n, phase.outputs.size1_in(i)) for i, n in enumerate(phase.outputs.name_in()))
        H = phase.outputs(x=xs, xdot=xds, u=us, p=ps)["angular_momentum"]
        dH = ca.Function("dH", [xs, xds, us, ps], [ca.jtimes(H, xs, xds)])
        for _ in range(10):
            pars = dataclasses.replace(params(), **{_pname(model, "incline"): rng.uniform(-0.3, 0.3)})
            x, pars = random_setup(model, pars, phase_name, rng)
            u = rng.uniform(-3, 3, 2)
            p = pars.to_vector()
            xdot = ode_eval(phase, x, u, p)
            out = call(phase.outputs, x, xdot, u, p)
            g, phi = _par(model, pars, "gravity"), _par(model, pars, "incline")
            gvec = g * np.array([-np.sin(phi), -np.cos(phi)])
            M = pars.total_mass
            F = sum(out[f"grf_{leg}"] for leg in model.layout.legs)
            np.testing.assert_allclose(F + M * gvec, M * out["com_acceleration"], atol=1e-9 * M * g)
            torque = 0.0
            for leg in model.layout.legs:
                r = out[f"foot_{leg}"] - out["com"]
                f = out[f"grf_{leg}"]
                torque += r[0] * f[1] - r[1] * f[0]
                # axial component is the leg force, directed foot -> hip
                axis = (out[f"hip_{leg}"] - out[f"foot_{leg}"]) / out[f"leg_length_{leg}"][0]
                if out[f"contact_{leg}"][0] == 1.0:
                    assert f @ axis == pytest.approx(out[f"leg_force_{leg}"][0], abs=1e-9 * M * g)
                else:
                    assert np.all(f == 0.0)
            assert float(dH(x, xdot, u, p)) == pytest.approx(torque, abs=1e-9 * M * g)


def test_massless_leg_torque_acts_as_perpendicular_foot_force():
    """m_l = I_l = 0: the foot force's perpendicular part is -tau / l (seed)."""
    model, params = _model("sagittal")
    rng = np.random.default_rng(61)
    phase = model.phase("double_stance")
    x, pars = random_setup(model, _massless(model, params()), "double_stance", rng)
    u = np.array([2.0, -1.5])
    p = pars.to_vector()
    out = call(phase.outputs, x, ode_eval(phase, x, u, p), u, p)
    for j, leg in enumerate(("rear", "front")):
        gam, l = out[f"leg_angle_{leg}"][0], out[f"leg_length_{leg}"][0]
        n = np.array([np.cos(gam), np.sin(gam)])
        assert out[f"grf_{leg}"] @ n == pytest.approx(-u[j] / l, rel=1e-10)


def test_touchdown_and_liftoff_conditions():
    model, params = _model("sagittal")
    rng = np.random.default_rng(71)
    pars = dataclasses.replace(params(), ground_rear=0.02, ground_front=-0.01, l0_front=0.28)
    x, pars = random_setup(model, pars, "flight", rng)
    p = pars.to_vector()
    td = call(model.phase("flight").touchdown, x, p)
    th = x[2]
    for leg, s, gam, l0, ground in (("rear", -1, x[3], 0.30, 0.02), ("front", 1, x[4], 0.28, -0.01)):
        hip_y = x[1] + s * pars.d * np.sin(th)
        assert td[f"touchdown_{leg}"][0] == pytest.approx(hip_y - l0 * np.cos(gam) - ground, abs=1e-14)
    assert model.phase("double_stance").touchdown is None and model.phase("flight").liftoff is None
    x, pars = random_setup(model, pars, "rear_stance", rng)
    p = pars.to_vector()
    phase = model.phase("rear_stance")
    lo = call(phase.liftoff, x, p)
    out = call(phase.outputs, x, np.zeros_like(x), np.zeros(2), p)
    l, ldot = out["leg_length_rear"][0], out["leg_length_rate_rear"][0]
    assert list(lo) == ["liftoff_rear"]
    assert lo["liftoff_rear"][0] == pytest.approx(pars.k * (pars.l0_rear - l) - pars.c * ldot, rel=1e-12)
    # leg length and its rate from the geometry
    hip = x[:2] - pars.d * np.array([np.cos(x[2]), np.sin(x[2])])
    hip_dot = x[4:6] - pars.d * x[6] * np.array([-np.sin(x[2]), np.cos(x[2])])
    foot = np.array([pars.foot_rear_x, pars.foot_rear_y])
    assert l == pytest.approx(np.hypot(*(foot - hip)), rel=1e-12)
    assert ldot == pytest.approx(-hip_dot @ (foot - hip) / l, rel=1e-10, abs=1e-12)


# ----------------------------------------------------------------------------- transitions


def _landing_state(model, params, source, landing, rng):
    """A random state of ``source`` with the landing feet on the ground (y = 0)
    by choosing the terrain heights there."""
    x, pars = random_setup(model, params, source, rng)
    phase = model.phase(source)
    out = call(phase.outputs, x, np.zeros_like(x), np.zeros(2), pars.to_vector())
    changes = {}
    for j in landing:
        leg = model.layout.legs[j]
        changes[_pname(model, f"ground_{'ab'[j]}")] = out[f"foot_{leg}"][1]
    return x, dataclasses.replace(pars, **changes)


def _impulse_line(out, leg):
    gam = out[f"leg_angle_{leg}"][0]
    return out[f"foot_{leg}"], np.array([np.cos(gam), np.sin(gam)])


def _intersection(a, da, b, db):
    s = np.linalg.solve(np.column_stack([da, -db]), b - a)
    return a + s[0] * da


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
@pytest.mark.parametrize("source,target", [
    (0, 1), (0, 3), (0, 2), (1, 2), (3, 2)])
def test_touchdown_impact_conservation(name, source, target):
    """Plastic impulse at the landing foot, normal to the leg (the massless
    axial spring takes none):

    * angular momentum of the whole system about the point where the impulse
      lines cross (any point on the line for one impulse) is conserved;
    * one landing foot in flight: linear momentum along the leg axis is
      conserved, and so is the angular momentum of everything but the landing
      leg about the landing hip and of the other (airborne) leg about its own
      hip;
    * positions are continuous, the landing leg starts at l0, and kinetic
      energy is lost, never gained.
    """
    model, params = _model(name)
    lay = model.layout
    src, dst = lay.phases[source], lay.phases[target]
    landing = [j for j in range(2) if lay.stance_of(dst)[j] and not lay.stance_of(src)[j]]
    tr = model.transition(src, dst)
    assert tr.event == "touchdown" and tr.legs == tuple(lay.legs[j] for j in landing)
    rng = np.random.default_rng(81 + 7 * source + target)
    for _ in range(5):
        x, pars = _landing_state(model, params(), src, landing, rng)
        p = pars.to_vector()
        res = call(tr.map, x, p)
        x_post = res["x_post"]
        pars_post = type(pars).from_vector(res["p_post"])
        pre, post = model.phase(src), model.phase(dst)
        assert x_post.size == post.nx
        out_pre = call(pre.outputs, x, np.zeros_like(x), np.zeros(2), p)
        out_post = call(post.outputs, x_post, np.zeros_like(x_post), np.zeros(2), res["p_post"])
        for j in landing:
            leg = lay.legs[j]
            np.testing.assert_allclose(res[f"foot_{leg}"], out_pre[f"foot_{leg}"], atol=1e-14)
            np.testing.assert_allclose(out_post[f"foot_{leg}"], out_pre[f"foot_{leg}"], atol=1e-14)
            assert out_post[f"leg_length_{leg}"][0] == pytest.approx(_par(model, pars, f"rest_length_{'ab'[j]}"))
            assert out_post[f"leg_angle_{leg}"][0] == pytest.approx(out_pre[f"leg_angle_{leg}"][0], abs=1e-12)
        for leg in lay.legs:
            np.testing.assert_allclose(out_post[f"hip_{leg}"], out_pre[f"hip_{leg}"], atol=1e-14)
        np.testing.assert_allclose(x_post[:3], x[:3], atol=0)
        b_pre, b_post = rigid_bodies(model, pre, x, pars), rigid_bodies(model, post, x_post, pars_post)
        # the test's own kinetic energy agrees with the model's
        assert momenta(b_pre, np.zeros(2))[2] == pytest.approx(call(pre.energy, x, p)["kinetic"][0], rel=1e-12)
        assert momenta(b_post, np.zeros(2))[2] == pytest.approx(
            call(post.energy, x_post, res["p_post"])["kinetic"][0], rel=1e-12)
        lines = [_impulse_line(out_pre, lay.legs[j]) for j in range(2)
                 if lay.stance_of(src)[j] or j in landing]
        point = lines[0][0] if len(lines) == 1 else _intersection(*lines[0], *lines[1])
        P0, H0, T0 = momenta(b_pre, point)
        P1, H1, T1 = momenta(b_post, point)
        scale = pars.total_mass * (1 + np.abs(x[pre.nq:]).max())
        assert H1 == pytest.approx(H0, abs=1e-11 * scale)
        assert T1 <= T0 + 1e-12 * T0
        assert T0 - T1 > 1e-6 * T0  # the impact did something
        if source == 0 and len(landing) == 1:
            j = landing[0]
            leg = lay.legs[j]
            _foot, n = _impulse_line(out_pre, leg)
            e = np.array([n[1], -n[0]])
            assert (P1 - P0) @ e == pytest.approx(0.0, abs=1e-11 * scale)
            assert np.linalg.norm(P1 - P0) > 1e-4 * scale
            hip = out_pre[f"hip_{leg}"]
            rest = [b for i, b in enumerate(b_pre) if i != j + 1], [b for i, b in enumerate(b_post) if i != j + 1]
            assert momenta(rest[1], hip)[1] == pytest.approx(momenta(rest[0], hip)[1], abs=1e-11 * scale)
            other = 1 - j
            hip_o = out_pre[f"hip_{lay.legs[other]}"]
            assert momenta([b_post[other + 1]], hip_o)[1] == pytest.approx(
                momenta([b_pre[other + 1]], hip_o)[1], abs=1e-11 * scale)
            # and the landing leg's own angular momentum about its hip does change
            assert abs(momenta([b_post[j + 1]], hip)[1] - momenta([b_pre[j + 1]], hip)[1]) > 1e-8


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
@pytest.mark.parametrize("source", [0, 1, 3])
def test_touchdown_is_identity_for_massless_legs(name, source):
    """m_l = I_l = 0: no impact, the body's velocities pass unchanged."""
    model, params = _model(name)
    lay = model.layout
    src, dst = lay.phases[source], lay.phases[2]
    tr = model.transition(src, dst)
    rng = np.random.default_rng(91 + source)
    landing = [j for j in range(2) if not lay.stance_of(src)[j]]
    x, pars = _landing_state(model, _massless(model, params()), src, landing, rng)
    x_post = call(tr.map, x, pars.to_vector())["x_post"]
    nq = model.phase(src).nq
    np.testing.assert_allclose(x_post, np.concatenate([x[:3], x[nq:nq + 3]]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["sagittal", "coronal"])
@pytest.mark.parametrize("source,target", [(1, 0), (3, 0), (2, 1), (2, 3), (2, 0)])
def test_liftoff_is_continuous(name, source, target):
    model, params = _model(name)
    lay = model.layout
    src, dst = lay.phases[source], lay.phases[target]
    tr = model.transition(src, dst)
    assert tr.event == "liftoff"
    rng = np.random.default_rng(101 + source + 10 * target)
    x, pars = random_setup(model, params(), src, rng)
    p = pars.to_vector()
    res = call(tr.map, x, p)
    np.testing.assert_array_equal(res["p_post"], p)
    pre, post = model.phase(src), model.phase(dst)
    out_pre = call(pre.outputs, x, np.zeros_like(x), np.zeros(2), p)
    out_post = call(post.outputs, res["x_post"], np.zeros(post.nx), np.zeros(2), p)
    for leg in lay.legs:
        for key in ("hip_", "leg_angle_", "leg_angle_rate_"):
            np.testing.assert_allclose(out_post[key + leg], out_pre[key + leg], atol=1e-12)
    np.testing.assert_allclose(out_post["com_velocity"], out_pre["com_velocity"], atol=1e-12)
    assert call(post.energy, res["x_post"], p)["kinetic"][0] == pytest.approx(
        call(pre.energy, x, p)["kinetic"][0], rel=1e-12)
    for point in (np.zeros(2), np.array([0.3, -0.2])):
        assert momenta(rigid_bodies(model, post, res["x_post"], pars), point)[1] == pytest.approx(
            momenta(rigid_bodies(model, pre, x, pars), point)[1], rel=1e-12)


# ----------------------------------------------------------------------------- parameters, names


def test_parameters_vector_names_and_validation():
    par = SagittalParameters()
    assert par.names == sagittal_model().param_names == sagittal_model().phase("flight").param_names
    assert SagittalParameters.from_vector(par.to_vector()) == par
    assert par.d == 0.25 and par.m == 9.0 and par.m_l == 0.62 and par.c == 10.0 and par.I == 0.56
    assert set(par.units) == set(par.names)
    cor = CoronalParameters()
    assert cor.names == coronal_model().param_names
    assert set(cor.units) == set(cor.names)
    with pytest.raises(InputError):
        SagittalParameters(m=-1.0)
    with pytest.raises(InputError):
        SagittalParameters(phi=2.0)
    with pytest.raises(InputError):
        CoronalParameters(k=float("nan"))
    model = sagittal_model()
    assert model.phase_by_indicator(3).name == "double_stance"
    assert model.phase("front_stance").state_names == (
        "x", "y", "theta", "gamma_rear", "x_dot", "y_dot", "theta_dot", "gamma_rear_dot")
    assert coronal_model().phase("left_stance").state_names[:4] == ("z", "y", "psi", "delta_right")
    names = [set(ph.outputs.name_out()) for ph in model.phases.values()]
    assert all(n == names[0] for n in names)
    with pytest.raises(InputError):
        model.phase("trot")


def test_touchdown_map_with_massless_legs_is_finite_and_the_identity_on_rates():
    """m_l = I_l = 0: a touchdown while the other leg stays airborne takes no impulse (massless
    legs), so every rate, the airborne leg's included, is continuous; with leg mass the
    map is the plastic impact (body velocities change)."""
    import numpy as np

    from spacegaits_ocp.models.quadruped_sagittal import (
        SagittalParameters,
        sagittal_model,
    )

    model = sagittal_model()
    rng = np.random.default_rng(3)
    for source, target in (("flight", "front_stance"), ("flight", "rear_stance")):
        tr = model.transition(source, target)
        ph = model.phase(source)
        x = np.r_[0.0, 0.28, 0.05, -0.2, 0.3, rng.normal(size=ph.nq)]
        for params, identity in ((SagittalParameters(m_l=0.0, I_l=0.0), True), (SagittalParameters(), False)):
            out = tr.map(x=x, p=params.to_vector())
            x_post = np.array(out["x_post"]).ravel()
            assert np.all(np.isfinite(x_post))
            keep = [i for i, n in enumerate(ph.state_names) if n in model.phase(target).state_names]
            rates_pre = x[ph.nq:][[i for i in keep if i < ph.nq]]
            nq_post = model.phase(target).nq
            if identity:
                np.testing.assert_allclose(x_post[nq_post:], rates_pre, atol=1e-12)
            else:
                assert np.max(np.abs(x_post[nq_post:] - rates_pre)) > 1e-6
