"""Physics of the biped model Functions: derivatives, energy, impact, GRF."""

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from spacegaits_ocp.models.biped import RELABEL, BipedParameters, build_biped

MODEL = build_biped()
PAR = BipedParameters()


def random_state(rng, scale=1.0):
    q = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1),
                  rng.uniform(-0.1, 0.1), rng.uniform(-0.4, 0.4)])
    dq = rng.normal(0, scale, 5)
    dq[2:4] *= 0.3
    return np.r_[q, dq]


def fd_jacobian(f, x, eps=1e-6):
    """Central finite differences of a vector function (as trajax's grad_fd)."""
    f0 = np.asarray(f(x), float).ravel()
    J = np.empty((f0.size, x.size))
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        J[:, i] = (np.asarray(f(x + e), float).ravel() - np.asarray(f(x - e), float).ravel()) / (2 * eps)
    return J


@pytest.mark.parametrize("fname", ["ode", "residual", "outputs", "energy"])
def test_casadi_derivatives_match_finite_differences(fname):
    rng = np.random.default_rng(1)
    fn = getattr(MODEL.stance, fname)
    for _ in range(3):
        args = []
        for i in range(fn.n_in()):
            n = fn.size1_in(i)
            name = fn.name_in(i)
            if name == "x":
                args.append(random_state(rng))
            elif name == "p":
                args.append(PAR.vector(rng.uniform(0, 8000)))
            elif name == "u":
                args.append(rng.normal(0, 30, n))
            else:
                args.append(rng.normal(0, 3, n))
        sizes = [a.size for a in args]
        split = np.cumsum(sizes)[:-1]

        def flat(z, fn=fn, split=split):
            out = fn(*np.split(z, split))
            out = out if isinstance(out, (list, tuple)) else [out]
            return np.concatenate([np.asarray(o).ravel() for o in out])

        z = np.concatenate(args)
        zs = ca.SX.sym("z", z.size)
        parts = ca.vertsplit(zs, [0, *split.tolist(), z.size])
        outs = fn(*parts)
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        J_ad = np.array(ca.Function("J", [zs], [ca.jacobian(ca.vertcat(*[ca.vec(o) for o in outs]), zs)])(z))
        J_fd = fd_jacobian(flat, z)
        scale = max(1.0, np.abs(J_ad).max())
        assert np.max(np.abs(J_ad - J_fd)) / scale < 1e-6, fname


def test_residual_vanishes_at_the_explicit_dynamics():
    rng = np.random.default_rng(2)
    for _ in range(20):
        x = random_state(rng)
        u = rng.normal(0, 50, 4)
        p = PAR.vector(rng.uniform(0, 2e4))
        xd = np.array(MODEL.stance.ode(x, u, p)).ravel()
        assert np.max(np.abs(np.array(MODEL.stance.residual(x, xd, u, p)))) < 1e-9
        xd[7] += 1e-3
        assert np.max(np.abs(np.array(MODEL.stance.residual(x, xd, u, p)))) > 1e-5


def energy(x, p):
    return sum(float(e) for e in MODEL.stance.energy(x, p))


@pytest.mark.parametrize("k", [0.0, 3000.0, 20000.0])
def test_passive_stance_conserves_energy(k):
    p = PAR.vector(k)
    rng = np.random.default_rng(int(k) + 3)
    x0 = random_state(rng, 0.5)
    f = lambda t, x: np.array(MODEL.stance.ode(x, np.zeros(4), p)).ravel()
    sol = solve_ivp(f, (0, 0.4), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    E = [energy(sol.sol(t), p) for t in np.linspace(0, 0.4, 40)]
    assert np.max(np.abs(np.array(E) - E[0])) / abs(E[0]) < 1e-9
    # The energy actually moved between its forms: the test is not trivially satisfied.
    kin = [float(MODEL.stance.energy(sol.sol(t), p)[0]) for t in np.linspace(0, 0.4, 40)]
    assert np.ptp(kin) > 1.0


def test_motor_power_is_the_energy_rate():
    """dE/dt = sum_i u_i dq_i: the inputs act on q1..q4 with B = [I4; 0]."""
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = random_state(rng)
        u = rng.normal(0, 40, 4)
        p = PAR.vector(5000.0)
        xd = np.array(MODEL.stance.ode(x, u, p)).ravel()
        h = 1e-6
        dE = (energy(x + h * xd, p) - energy(x - h * xd, p)) / (2 * h)
        power = float(np.sum(np.array(MODEL.stance.outputs(x, xd, u, p)[-1]).ravel()))
        assert dE == pytest.approx(power, rel=1e-6, abs=1e-6)


def test_grf_is_total_mass_times_com_acceleration():
    """F = M (a_com + g e_y), checked against the CoM velocity's finite-difference derivative."""
    rng = np.random.default_rng(5)
    M, g = PAR.total_mass, PAR.gravity
    for _ in range(5):
        x = random_state(rng)
        u = rng.normal(0, 40, 4)
        p = PAR.vector(4000.0)
        f = lambda xx, p=p: np.array(MODEL.kinematics(x=xx, p=p)["com_velocity"]).ravel()
        xd = np.array(MODEL.stance.ode(x, u, p)).ravel()
        h = 1e-6
        a_com = (f(x + h * xd) - f(x - h * xd)) / (2 * h)
        grf = np.array(MODEL.stance.outputs(x=x, xdot=xd, u=u, p=p)["grf"]).ravel()
        np.testing.assert_allclose(grf, M * (a_com + np.array([0, g])), rtol=1e-6, atol=1e-5)


def test_impact_conserves_angular_momentum_about_the_new_stance_foot():
    rng = np.random.default_rng(6)
    for _ in range(20):
        x = random_state(rng, 1.0)
        p = PAR.vector(rng.uniform(0, 1e4))
        x_plus, _impulse, _lifted = (np.array(v).ravel() for v in MODEL.impact(x, p))
        swing = np.array(MODEL.kinematics(x=x, p=p)["swing_foot"]).ravel()
        H_pre = float(MODEL.angular_momentum(x, swing, p))
        H_post = float(MODEL.angular_momentum(x_plus, np.zeros(2), p))
        assert abs(H_post - H_pre) <= 1e-12 * max(1.0, abs(H_pre))


def test_impact_linear_momentum_change_is_the_impulse():
    rng = np.random.default_rng(7)
    M = PAR.total_mass
    for _ in range(10):
        x = random_state(rng, 1.0)
        p = PAR.vector(2000.0)
        x_plus, impulse, _lifted = (np.array(v).ravel() for v in MODEL.impact(x, p))
        v_pre = np.array(MODEL.kinematics(x=x, p=p)["com_velocity"]).ravel()
        v_post = np.array(MODEL.kinematics(x=x_plus, p=p)["com_velocity"]).ravel()
        np.testing.assert_allclose(M * (v_post - v_pre), impulse, atol=1e-10)
        # Plastic: kinetic energy is lost, never gained.
        T_pre = float(MODEL.stance.energy(x, p)[0])
        T_post = float(MODEL.stance.energy(x_plus, p)[0])
        assert T_post <= T_pre + 1e-12


def test_relabelling_is_the_same_configuration_seen_from_the_other_foot():
    rng = np.random.default_rng(8)
    names = ["stance_foot", "stance_leg", "hip", "swing_leg", "swing_foot", "torso"]
    swapped = ["swing_foot", "swing_leg", "hip", "stance_leg", "stance_foot", "torso"]
    for _ in range(10):
        x = random_state(rng)
        p = PAR.vector(0.0)
        kin = MODEL.kinematics(x=x, p=p)
        x_new = np.r_[RELABEL @ x[:5], RELABEL @ x[5:]]
        kin_new = MODEL.kinematics(x=x_new, p=p)
        origin = np.array(kin["swing_foot"]).ravel()
        for a, b in zip(names, swapped):
            np.testing.assert_allclose(np.array(kin_new[a]).ravel(), np.array(kin[b]).ravel() - origin,
                                       atol=1e-12)


def test_impact_residual_agrees_with_the_explicit_map():
    rng = np.random.default_rng(9)
    x = random_state(rng)
    p = PAR.vector(1000.0)
    x_plus, impulse, lifted = (np.array(v).ravel() for v in MODEL.impact(x, p))
    dq_plus = np.linalg.solve(RELABEL, x_plus[5:])
    dqe = np.r_[dq_plus, lifted]
    assert np.max(np.abs(np.array(MODEL.impact_residual(x, dqe, impulse, p)))) < 1e-9
    xp2, _lifted2 = (np.array(v).ravel() for v in MODEL.impact_post(x, dqe))
    np.testing.assert_allclose(xp2, x_plus, atol=1e-12)
    # With the new stance foot at rest, the relabelled state moves the former stance foot
    # (now the swing foot) exactly as the extended coordinates say.
    v_lifted = np.array(MODEL.kinematics(x=x_plus, p=p)["swing_foot_velocity"]).ravel()
    np.testing.assert_allclose(v_lifted, lifted, atol=1e-10)
