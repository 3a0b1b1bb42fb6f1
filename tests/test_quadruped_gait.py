"""Multiphase collocation of the sagittal quadruped (seed 001 section 5.4; spec quadruped.md).

Physics checks of solved strides: re-integration of every phase with the
optimal piecewise-constant torques, periodicity and event conditions recomputed
from the model's maps and from plain geometry, the ballistic apex, exactness of
the |tau| slacks, and a passive conservative pronk (c = 0, massless legs) whose
energy is conserved and which the optimiser finds at zero cost.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters, sagittal_model
from spacegaits_ocp.simulate.reintegrate import reintegrate
from spacegaits_ocp.transcription.multiphase import MultiphaseOCP
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP
from spacegaits_ocp.transcription.quadruped.settings import SEQUENCES, QuadrupedGaitSettings

NAMES = list(SagittalParameters.field_names())
MASSLESS_CONSERVATIVE = SagittalParameters(m_l=0.0, I_l=0.0, c=0.0)

_CACHE: dict = {}


def solved(key: str):
    """(ocp, result) of a named case, solved once per test session from the default guess."""
    if key not in _CACHE:
        cases = {
            "bound_fixed": (QuadrupedGaitSettings(phases="bound", design="fixed"), None),
            "bound_free": (QuadrupedGaitSettings(phases="bound", design="free"), None),
            "pronk_passive": (QuadrupedGaitSettings(phases="pronk", design="fixed", passive=True),
                              MASSLESS_CONSERVATIVE),
            "pronk_massless_actuated": (QuadrupedGaitSettings(phases="pronk", design="fixed"),
                                        MASSLESS_CONSERVATIVE),
        }
        settings, params = cases[key]
        ocp = QuadrupedGaitOCP(settings, params)
        _CACHE[key] = (ocp, ocp.solve())
    return _CACHE[key]


def par(p, name):
    return float(p[NAMES.index(name)])


def call(fn, **kw):
    out = fn.call({k: ca.DM(np.asarray(v, float)) for k, v in kw.items()})
    return {k: np.array(v).ravel() for k, v in out.items()}


def geometry(state_names, x, p, leg):
    """Hip position and velocity of a leg from the state (numpy, not the model)."""
    s = dict(zip(state_names, x))
    th, thd, d = s["theta"], s["theta_dot"], par(p, "d")
    sign = -1.0 if leg == "rear" else 1.0
    hip = np.array([s["x"], s["y"]]) + sign * d * np.array([np.cos(th), np.sin(th)])
    hip_v = np.array([s["x_dot"], s["y_dot"]]) + sign * d * thd * np.array([-np.sin(th), np.cos(th)])
    return hip, hip_v


def axial_force(state_names, x, p, leg):
    """F = k (l0 - l) - c ldot of a stance leg, from the hip geometry and the pinned foot."""
    hip, hip_v = geometry(state_names, x, p, leg)
    foot = np.array([par(p, f"foot_{leg}_x"), par(p, f"foot_{leg}_y")])
    e = (foot - hip) / np.linalg.norm(foot - hip)
    length = np.linalg.norm(foot - hip)
    ldot = -hip_v @ e
    return par(p, "k") * (par(p, f"l0_{leg}") - length) - par(p, "c") * ldot


# ----------------------------------------------------------------------------- input checks


@pytest.mark.parametrize("phases", [
    ("rear_stance", "front_stance"),  # no direct transition between single stances
    ("flight", "flight"),
    ("rear_stance",),
    ("rear_stance", "gallop"),
    "trot",
])
def test_bad_phase_sequence_is_input_error(phases):
    with pytest.raises(InputError):
        QuadrupedGaitSettings(phases=phases).sequence(sagittal_model())


def test_named_sequences_are_valid_cycles():
    model = sagittal_model()
    for name, seq in SEQUENCES.items():
        assert QuadrupedGaitSettings(phases=name).sequence(model) == list(seq)


def test_cyclic_parameters_are_the_feet_read_before_they_are_placed():
    """Bound: only the rear foot (placed at the touchdown that closes the stride).
    Pronk: both feet.  A rotated bound_double starting in double stance: both feet,
    the rear one placed three transitions earlier and carried through the maps."""
    model = sagittal_model()

    def cyclic(seq):
        phases = [model.phase(n) for n in seq]
        maps = [model.transition(a, seq[(j + 1) % len(seq)]).map for j, a in enumerate(seq)]
        return [NAMES[i] for i in MultiphaseOCP.cyclic_entries(phases, maps)]

    assert cyclic(SEQUENCES["bound"]) == ["foot_rear_x", "foot_rear_y"]
    assert cyclic(SEQUENCES["pronk"]) == ["foot_rear_x", "foot_rear_y", "foot_front_x", "foot_front_y"]
    assert cyclic(["double_stance", "front_stance", "flight", "rear_stance"]) == [
        "foot_rear_x", "foot_rear_y", "foot_front_x", "foot_front_y"]


def test_escape_velocity_constraint_is_the_takeoff_speed():
    """On the Moon with the limit on, the group bounds |v_CoM|^2 at the start of each
    flight by (2.4 km/s)^2; its value at the guess is the CoM speed of the guess."""
    ocp = QuadrupedGaitOCP(QuadrupedGaitSettings(phases="bound", body="Moon", escape_limit=True, intervals=3))
    w = ocp.guess()
    g = np.array(ca.Function("g", [ocp.nlp.w_sym()], [ocp.nlp.g_sym()])(w)).ravel()
    groups = {n: (o, s) for n, o, s in ocp.nlp.constraint_groups()}
    vals = ocp.ocp.values(w)
    for j, ph in enumerate(ocp.phases):
        name = f"{ocp.ocp.prefix(j)}.takeoff_speed"
        if ph.stance_legs:
            assert name not in groups
            continue
        o, _ = groups[name]
        v = call(ph.outputs, x=vals[j].X[:, 0], xdot=np.zeros(ph.nx), u=np.zeros(2), p=vals[j].p)["com_velocity"]
        assert g[o] == pytest.approx(v @ v, rel=1e-12)
        ub = next(grp[3] for grp in ocp.nlp._g if grp[0] == name)  # (name, expr, lb, ub, scale)
        assert ub[0] == pytest.approx(2400.0**2)


# ----------------------------------------------------------------------------- the Earth bound


def test_earth_bound_converges_from_default_guess():
    ocp, res = solved("bound_fixed")
    assert res.success, res.status
    assert res.max_violation < 1e-5
    assert res.speed == pytest.approx(1.0, abs=1e-8)
    assert np.all(res.durations >= ocp.settings.duration_bounds[0] * (1 - 1e-6))
    # Table 3 constants are the ones used
    p = res.phases[0].p
    assert par(p, "m") == 9.0 and par(p, "m_l") == 0.62 and par(p, "c") == 10.0 and par(p, "d") == 0.25
    assert par(p, "I") == 0.56 and par(p, "g") == 9.81


def test_bound_reintegration_matches_collocation():
    """Each phase integrated from its collocated start with the optimal piecewise-constant
    torques (DOP853, rtol 1e-11) stays within 1e-4 of the collocated states."""
    ocp, res = solved("bound_fixed")
    for ph, v in zip(ocp.phases, res.phases):
        ri = reintegrate(ph.ode, v.mesh_times, v.X, v.collocation_times, v.Xc, v.U, v.p)
        assert ri.global_error < 1e-4, (v.prefix, ri.global_error)


def test_bound_is_periodic_and_continuous_through_the_model_maps():
    ocp, res = solved("bound_fixed")
    model, vals, n = ocp.model, res.phases, len(res.phases)
    L = res.stride_length
    for j in range(n):
        a, b = vals[j], vals[(j + 1) % n]
        tr = model.transition(a.name, b.name)
        out = call(tr.map, x=a.X[:, -1], p=a.p)
        expect_x = b.X[:, 0].copy()
        expect_p = b.p.copy()
        if j == n - 1:  # the stride closes one stride length further on
            expect_x[list(ocp.phases[0].state_names).index("x")] += L
            for leg in ocp.phases[0].stance_legs:
                expect_p[NAMES.index(f"foot_{leg}_x")] += L
        np.testing.assert_allclose(out["x_post"], expect_x, atol=1e-8)
        for leg in ocp.phases[(j + 1) % n].stance_legs:
            for c in ("x", "y"):
                i = NAMES.index(f"foot_{leg}_{c}")
                assert out["p_post"][i] == pytest.approx(expect_p[i], abs=1e-8)
    assert L > 0.1


def test_bound_touchdown_and_liftoff_conditions():
    """Touchdown: the landing foot is on the ground, l0 from the hip; lift-off: the axial
    force k (l0 - l) - c ldot, recomputed from the geometry, is zero."""
    ocp, res = solved("bound_fixed")
    vals = res.phases
    for j, tr in enumerate(ocp.transitions):
        ph, v = ocp.phases[j], vals[j]
        xe = v.X[:, -1]
        for leg in tr.legs:
            if tr.event == "touchdown":
                foot = call(tr.map, x=xe, p=v.p)[f"foot_{leg}"]
                hip, _ = geometry(ph.state_names, xe, v.p, leg)
                assert foot[1] == pytest.approx(0.0, abs=1e-7)
                assert np.linalg.norm(foot - hip) == pytest.approx(par(v.p, f"l0_{leg}"), abs=1e-9)
            else:
                assert abs(axial_force(ph.state_names, xe, v.p, leg)) < 1e-5
    # and in stance the force is never negative, the foot force inside the cone
    d = ocp.scheme.degree
    for ph, v in zip(ocp.phases, vals):
        for leg in ph.stance_legs:
            assert min(axial_force(ph.state_names, x, v.p, leg) for x in v.Xc.T) > -1e-5
            mu = par(v.p, "mu")
            for k in range(v.Xc.shape[1]):
                u = v.U[:, k // d]
                xdot = np.array(ph.ode(v.Xc[:, k], u, v.p)).ravel()
                grf = call(ph.outputs, x=v.Xc[:, k], xdot=xdot, u=u, p=v.p)[f"grf_{leg}"]
                assert mu * grf[1] - abs(grf[0]) > -1e-5


def test_bound_ground_force_vanishes_at_liftoff():
    """At the end of each stance phase the lifting foot's whole ground force is zero (the
    axial force by the lift-off event, the perpendicular one by the friction cone), and the
    foot force of the last interval falls to it."""
    ocp, res = solved("bound_fixed")
    weight = SagittalParameters().total_mass * 9.81
    seen = 0
    for j, tr in enumerate(ocp.transitions):
        if tr.event != "liftoff":
            continue
        ph, v = ocp.phases[j], res.phases[j]
        xe, u = v.X[:, -1], v.U[:, -1]
        xdot = np.array(ph.ode(xe, u, v.p)).ravel()
        for leg in tr.legs:
            grf = call(ph.outputs, x=xe, xdot=xdot, u=u, p=v.p)[f"grf_{leg}"]
            assert np.linalg.norm(grf) < 1e-6 * weight, (v.prefix, grf)
            seen += 1
    assert seen == 2


def test_bound_apex_is_the_reintegrated_flight_maximum():
    """The constrained apex (closed-form ballistic CoM) is the maximum CoM height of the
    re-integrated apex flight, 0.32 m, and no collocated CoM height exceeds it."""
    ocp, res = solved("bound_fixed")
    a = ocp.apex_index
    ph, v = ocp.phases[a], res.phases[a]
    ri = reintegrate(ph.ode, v.mesh_times, v.X, v.collocation_times, v.Xc, v.U, v.p, dense_points=200)
    yc = [call(ph.outputs, x=x, xdot=np.zeros(ph.nx), u=np.zeros(2), p=v.p)["com"][1] for x in ri.x_dense.T]
    assert max(yc) == pytest.approx(0.32, abs=2e-5)
    assert res.apex_height == pytest.approx(0.32, abs=1e-9)
    for ph_j, v_j in zip(ocp.phases, res.phases):
        for x in v_j.Xc.T:
            y = call(ph_j.outputs, x=x, xdot=np.zeros(ph_j.nx), u=np.zeros(2), p=v_j.p)["com"][1]
            assert y <= 0.32 + 1e-7


def test_bound_seed_cost_slacks_are_exact():
    """The minimised M^2 (M from the |tau| slacks) equals (1/T sum h |tau|)^2 of the torques."""
    _ocp, res = solved("bound_fixed")
    total = sum(v.duration / v.U.shape[1] * np.abs(v.U).sum() for v in res.phases)
    mean_abs = total / res.stride_time
    assert res.nlp.f == pytest.approx(mean_abs**2, rel=1e-6)
    assert res.cost == pytest.approx(mean_abs**2, rel=1e-12)
    heat = sum(v.duration / v.U.shape[1] * (v.U**2).sum() for v in res.phases)
    weight = SagittalParameters().total_mass * 9.81
    assert res.costs["J1"] == pytest.approx(heat / (weight * res.stride_length), rel=1e-12)
    assert mean_abs > 0.1  # the damper (c = 10 N s/m) takes energy: a bound needs torque


def test_free_design_bound_stays_in_seed_bounds_and_beats_fixed_design():
    """k, l0, d free within the seed's eq. (24); the fixed design (k = 4200, l0 = 0.30,
    d = 0.25) is feasible there, so the free optimum is no worse."""
    _, fixed = solved("bound_fixed")
    _ocp, res = solved("bound_free")
    assert res.success, res.status
    assert 100 - 1e-4 <= res.k <= 20000 + 1e-3
    assert 0.20 - 1e-8 <= res.l0 <= 0.40 + 1e-8
    assert 0.20 - 1e-8 <= res.d <= 0.30 + 1e-8
    assert res.l0 + 0.01 - 1e-7 <= res.apex_height <= res.l0 + 0.10 + 1e-7
    assert res.cost <= fixed.cost * (1 + 1e-6)


# ----------------------------------------------------------------------------- passive pronk


def test_passive_massless_pronk_exists_and_conserves_energy():
    """c = 0, tau = 0, m_l = I_l = 0 (pronk: double stance + flight; an airborne massless
    leg has no dynamics, its torque row reads 0 = tau): a periodic solution exists, at zero
    cost; the total energy is the same at every mesh and collocation point of the stride
    (no damper, no torque, no impact loss with massless legs)."""
    ocp, res = solved("pronk_passive")
    assert res.success, res.status
    assert res.cost == 0.0
    assert res.costs["seed"] < 1e-14 and res.costs["J1"] < 1e-14
    energies = []
    for ph, v in zip(ocp.phases, res.phases):
        for X in (v.X, v.Xc):
            for x in X.T:
                e = call(ph.energy, x=x, p=v.p)
                energies.append(e["kinetic"][0] + e["potential_gravity"][0] + e["potential_spring"][0])
    energies = np.array(energies)
    assert np.ptp(energies) < 1e-6 * energies.mean()
    # a damper of the Table 3 value would dissipate c int ldot^2 dt per stride: far more
    ph, v = ocp.phases[0], res.phases[0]
    ldot = [call(ph.outputs, x=x, xdot=np.zeros(ph.nx), u=np.zeros(2), p=v.p)["leg_length_rate_rear"][0]
            for x in v.Xc.T]
    weights = np.tile(ocp.scheme.B[1:], v.U.shape[1]) * v.duration / v.U.shape[1]  # quadrature [s]
    loss = 10.0 * 2 * np.sum(weights * np.square(ldot))  # two legs, the same motion
    assert loss > 1e3 * np.ptp(energies)


def test_passive_pronk_reintegrates_and_flies_ballistically():
    """Double stance re-integrated with tau = 0 matches; the flight's body states are the
    closed-form ballistic motion; both legs lift off at zero force (at l0, since c = 0);
    the stride repeats one stride length further on."""
    ocp, res = solved("pronk_passive")
    ds, fl = res.phases
    ri = reintegrate(ocp.phases[0].ode, ds.mesh_times, ds.X, ds.collocation_times, ds.Xc, ds.U, ds.p)
    assert ri.global_error < 1e-4
    names = list(ocp.phases[1].state_names)
    s0 = dict(zip(names, fl.X[:, 0]))
    g = 9.81
    for t, x in zip(np.r_[fl.mesh_times, fl.collocation_times], np.hstack([fl.X, fl.Xc]).T):
        s = dict(zip(names, x))
        assert s["x"] == pytest.approx(s0["x"] + s0["x_dot"] * t, abs=1e-8)
        assert s["y"] == pytest.approx(s0["y"] + s0["y_dot"] * t - 0.5 * g * t**2, abs=1e-8)
        assert s["theta"] == pytest.approx(s0["theta"] + s0["theta_dot"] * t, abs=1e-8)
        assert s["y_dot"] == pytest.approx(s0["y_dot"] - g * t, abs=1e-8)
    for leg in ("rear", "front"):
        assert abs(axial_force(ocp.phases[0].state_names, ds.X[:, -1], ds.p, leg)) < 1e-6
    # independent hybrid closure: integrate double stance, lift off, fly ballistically, land
    sol = solve_ivp(lambda _t, x: np.array(ocp.phases[0].ode(x, [0, 0], ds.p)).ravel(), (0, ds.duration),
                    ds.X[:, 0], method="DOP853", rtol=1e-11, atol=1e-11)
    s_lo = dict(zip(names, call(ocp.transitions[0].map, x=sol.y[:, -1], p=ds.p)["x_post"]))
    Tf = fl.duration
    s_td = dict(s_lo)
    s_td["x"] = s_lo["x"] + s_lo["x_dot"] * Tf
    s_td["y"] = s_lo["y"] + s_lo["y_dot"] * Tf - 0.5 * g * Tf**2
    s_td["y_dot"] = s_lo["y_dot"] - g * Tf
    s_td["theta"] = s_lo["theta"] + s_lo["theta_dot"] * Tf
    for n in ("gamma_rear", "gamma_front", "gamma_rear_dot", "gamma_front_dot"):
        s_td[n] = fl.X[names.index(n), -1]  # massless legs: placed as collocated
    back = call(ocp.transitions[1].map, x=[s_td[n] for n in names], p=fl.p)["x_post"]
    back[0] -= res.stride_length
    np.testing.assert_allclose(back, ds.X[:, 0], atol=1e-5)


def test_optimiser_finds_the_passive_pronk_at_zero_cost():
    """With the torques free (seed cost) the conservative massless pronk needs none:
    IPOPT ends at zero cost."""
    _, res = solved("pronk_massless_actuated")
    assert res.success, res.status
    assert res.cost < 1e-10
    assert res.mean_abs_torque < 1e-5
    _, passive = solved("pronk_passive")
    assert res.speed == pytest.approx(passive.speed, abs=1e-8)


def test_seeded_random_guesses_differ_and_converge():
    ocp = QuadrupedGaitOCP(QuadrupedGaitSettings(phases="pronk", design="fixed"), MASSLESS_CONSERVATIVE)
    w_a = ocp.guess(ocp.random_shape(np.random.default_rng(1)))
    w_b = ocp.guess(ocp.random_shape(np.random.default_rng(1)))
    w_c = ocp.guess(ocp.random_shape(np.random.default_rng(2)))
    np.testing.assert_array_equal(w_a, w_b)
    assert np.max(np.abs(w_a - w_c)) > 1e-3
    res = ocp.solve(w_c)
    assert res.success, res.status
    assert res.cost < 1e-10


def test_a_stride_the_integrator_cannot_follow_fails_its_checks_with_the_reason():
    """An unphysical iterate (a failed solve's) is reported as failed checks naming the phase,
    not as a traceback; the phases that integrate keep their numbers."""
    import dataclasses

    from spacegaits_ocp.solve.checks.quadruped import check_stride

    ocp, res = solved("bound_fixed")
    tol = {"state_tolerance": 1e-4, "energy_tolerance": 1e-6, "force_tolerance": 1e-3}
    assert all(c.passed for c in check_stride(ocp, res, tol).checks.values())
    broken = res.phases[1]
    X = broken.X.copy()
    X[:, 0] = np.nan
    bad = dataclasses.replace(res, phases=[res.phases[0], dataclasses.replace(broken, X=X), *res.phases[2:]])
    report = check_stride(ocp, bad, tol)
    assert not report.checks["reintegration"].passed
    assert not report.checks["passive_energy"].passed
    assert f"integration failed in {broken.prefix}" in report.checks["reintegration"].note
    per_phase = report.details["checks_per_phase"]
    assert per_phase[1]["compared"] == "integration failed"
    assert per_phase[0]["reintegration_error"] < 1e-4
