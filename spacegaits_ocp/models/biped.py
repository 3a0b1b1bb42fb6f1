"""Compliant 5-DOF planar biped (seed 000; reading in ``shared/spec/biped.md``).

Six point masses: stance foot (m_foot), stance-leg mass at the midpoint of the
stance leg (m_leg), hip (m_hip), swing-leg mass at the midpoint of the swing
leg (m_leg), swing foot (m_foot), torso mass at ``torso_length`` from the hip
(m_torso).  Prismatic legs with springs ``k`` in parallel to the leg motors.

Coordinates (stance foot pinned at the origin, x forward along the ground, y along
its upward normal, angles from that normal, clockwise positive; on level ground x
is horizontal and y vertical):

=====  ===============================================================
q1     theta - phi_T, stance-leg angle relative to the torso [rad]
q2     theta_w - phi_T, swing-leg angle relative to the torso [rad]
q3     l_st - l0, stance-leg deflection [m]
q4     l_sw - l0, swing-leg deflection [m]
q5     theta, absolute stance-leg angle (foot -> hip) [rad]
=====  ===============================================================

Inputs u = (u1, u2, u3, u4): hip torque torso<->stance leg [N m], hip torque
torso<->swing leg [N m], stance-leg motor force [N], swing-leg motor force [N];
B = [I4; 0].  Equations of motion ``D(q) qdd + C(q, qd) qd + G(q) = B u - K q``,
K = diag(0, 0, k, k, 0).

The parameter vector ``p`` (see :data:`PARAM_NAMES`) holds every physical
constant and the stiffness k, so that k can be a decision variable.  On a slope
phi (uphill positive) gravity acts along -(sin phi, cos phi) in these ground
coordinates: V_g = sum m_i g (x_i sin phi + y_i cos phi).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import ClassVar

import casadi as ca
import numpy as np

from spacegaits_ocp.models.phase import ImplicitTransition, Phase

#: Entries of the parameter vector p, in order.
PARAM_NAMES = (
    "foot_mass",
    "leg_mass",
    "hip_mass",
    "torso_mass",
    "leg_length",
    "torso_length",
    "gravity",
    "slope",
    "stiffness",
)
STATE_NAMES = tuple(f"q{i}" for i in range(1, 6)) + tuple(f"dq{i}" for i in range(1, 6))
INPUT_NAMES = ("u1", "u2", "u3", "u4")
#: Relabelling at impact (legs swap): q' = RELABEL @ q, and the same for velocities.
RELABEL = np.array(
    [
        [0, 1, 0, 0, 0],
        [1, 0, 0, 0, 0],
        [0, 0, 0, 1, 0],
        [0, 0, 1, 0, 0],
        [-1, 1, 0, 0, 1],
    ],
    dtype=float,
)


@dataclass(frozen=True)
class BipedParameters:
    """Physical parameters of the biped (seed 000, Table I).

    Attributes
    ----------
    foot_mass : float
        m1 = m5, each point foot [kg].
    leg_mass : float
        m2 = m4, each leg's mass at the leg's midpoint [kg].
    hip_mass : float
        m3 [kg].
    torso_mass : float
        m6, at ``torso_length`` from the hip [kg].
    leg_length : float
        l0, rest length of both legs [m].
    torso_length : float
        L_T, hip to torso mass [m].
    gravity : float
        g [m/s^2].
    friction : float
        Coulomb friction coefficient mu at the feet [-].
    slope : float
        Ground inclination phi in the walking direction, uphill positive [rad].
    """

    foot_mass: float = 1.0
    leg_mass: float = 4.0
    hip_mass: float = 15.0
    torso_mass: float = 10.0
    leg_length: float = 1.0
    torso_length: float = 0.5
    gravity: float = 9.81
    friction: float = 0.6
    slope: float = 0.0

    #: Units of each field, for documentation and summary.json.
    UNITS: ClassVar[dict[str, str]] = {
        "foot_mass": "kg",
        "leg_mass": "kg",
        "hip_mass": "kg",
        "torso_mass": "kg",
        "leg_length": "m",
        "torso_length": "m",
        "gravity": "m/s^2",
        "friction": "-",
        "slope": "rad",
    }

    @property
    def total_mass(self) -> float:
        """M = 2 m_foot + 2 m_leg + m_hip + m_torso [kg]."""
        return 2 * self.foot_mass + 2 * self.leg_mass + self.hip_mass + self.torso_mass

    def vector(self, stiffness: float) -> np.ndarray:
        """Parameter vector p of :data:`PARAM_NAMES` with leg stiffness ``stiffness`` [N/m]."""
        d = asdict(self)
        return np.array([d[n] for n in PARAM_NAMES[:-1]] + [stiffness], dtype=float)

    def to_dict(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["total_mass"] = self.total_mass
        return out

    @classmethod
    def from_dict(cls, values: dict) -> BipedParameters:
        """The parameters of :meth:`to_dict`'s dict (summary.json's ``model_parameters``; the
        derived ``total_mass`` is ignored)."""
        return cls(**{f.name: values[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class BipedModel:
    """The biped's CasADi Functions.

    Attributes
    ----------
    stance : Phase
        Single-support phase (``ode``, ``residual``, ``outputs``, ``energy``).
    impact : casadi.Function
        ``impact(x, p) -> (x_plus, impulse, lifted_foot_velocity)``: plastic
        impact of the swing foot followed by relabelling.  ``impulse`` (2,) is
        the ground's impulse on the new stance foot [N s]; ``lifted_foot_velocity``
        (2,) the former stance foot's velocity just after impact [m/s].
    impact_residual : casadi.Function
        ``impact_residual(x, dqe_plus, impulse, p) -> res`` (9,): the impact
        equations in implicit form, for transcriptions that keep the post-impact
        extended velocity ``dqe_plus`` (7,) and impulse as decision variables.
    impact_post : casadi.Function
        ``impact_post(x, dqe_plus) -> (x_plus, lifted_foot_velocity)``: the
        relabelled post-impact state from the extended velocity.
    angular_momentum : casadi.Function
        ``angular_momentum(x, point, p) -> H`` about ``point`` (2,) [kg m^2/s],
        counter-clockwise positive, stance foot pinned at the origin.
    kinematics : casadi.Function
        ``kinematics(x, p) -> (stance_foot, stance_leg, hip, swing_leg, swing_foot, torso, com,
        swing_foot_velocity, com_velocity)``, positions (2,) [m] and velocities [m/s].
    forward_dynamics : casadi.Function
        ``forward_dynamics(q, dq, u, p) -> ddq``.
    impact_transition : ImplicitTransition
        The impact as a transition of the stride with its own variables ``dqe_plus`` (7,) and
        ``impulse`` (2,): ``residual(x, dqe_plus, impulse, p)`` (:attr:`impact_residual`) and
        ``post(x, dqe_plus, impulse) -> (x_plus, lifted_foot_velocity)``.
    """

    stance: Phase
    impact: ca.Function
    impact_residual: ca.Function
    impact_post: ca.Function
    angular_momentum: ca.Function
    kinematics: ca.Function
    forward_dynamics: ca.Function
    impact_transition: ImplicitTransition


#: Common-subexpression elimination on the model Functions (about 40 % fewer nodes).
_CSE = {"cse": True}


def _unpack(p):
    return {name: p[i] for i, name in enumerate(PARAM_NAMES)}


def _points(q, par, base=(0, 0)):
    """Positions and masses of the six point masses.

    Returns a list of (name, mass, position (2,) SX) in the order stance foot,
    stance leg, hip, swing leg, swing foot, torso.
    """
    q1, q2, q3, q4, q5 = (q[i] for i in range(5))
    theta = q5
    phi_t = q5 - q1
    theta_w = q2 + phi_t
    l0 = par["leg_length"]
    base = ca.vertcat(base[0], base[1])
    l_st = l0 + q3
    l_sw = l0 + q4
    hip = base + l_st * ca.vertcat(ca.sin(theta), ca.cos(theta))
    swing_foot = hip - l_sw * ca.vertcat(ca.sin(theta_w), ca.cos(theta_w))
    torso = hip + par["torso_length"] * ca.vertcat(ca.sin(phi_t), ca.cos(phi_t))
    return [
        ("stance_foot", par["foot_mass"], base),
        ("stance_leg", par["leg_mass"], (base + hip) / 2),
        ("hip", par["hip_mass"], hip),
        ("swing_leg", par["leg_mass"], (hip + swing_foot) / 2),
        ("swing_foot", par["foot_mass"], swing_foot),
        ("torso", par["torso_mass"], torso),
    ]


def _lagrangian_terms(points, q, dq, g, up):
    """Mass matrix D, velocity terms C qd and gravity vector G for coordinates q; gravity g
    [m/s^2] acts along ``-up`` (2,), the unit vertical in the model's coordinates."""
    n = q.shape[0]
    D = ca.SX.zeros(n, n)
    V = 0
    for _, m, r in points:
        J = ca.jacobian(r, q)
        D += m * (J.T @ J)
        V += m * g * (up[0] * r[0] + up[1] * r[1])
    T = 0.5 * dq.T @ D @ dq
    Cdq = ca.jacobian(D @ dq, q) @ dq - ca.gradient(T, q)
    G = ca.gradient(V, q)
    return D, Cdq, G, T, V


def build_biped(cache_dir: Path | None = None) -> BipedModel:
    """The biped's Functions (numeric parameters enter through ``p``).

    Parameters
    ----------
    cache_dir : pathlib.Path, optional
        A directory where the Functions are kept serialized between processes
        (:func:`model_cache_path`): read from there when a valid file is present (deserializing
        is about a fifth of building them), else built and written there.  None: always built.
    """
    if cache_dir is None:
        return _model(_functions())
    path = model_cache_path(cache_dir)
    functions = _read_functions(path)
    if functions is None:
        functions = _functions()
        _write_functions(path, functions)
    return _model(functions)


#: First line of a model cache file; the second is the SHA-1 of the serialized Functions after
#: it, the third their names in order.
_CACHE_HEADER = "spacegaits_ocp biped model Functions"


def model_cache_path(cache_dir: Path) -> Path:
    """The cache file of the model under ``cache_dir``, named by a digest of what the Functions
    are built from: this module's source and the CasADi version (a change to either names
    another file, so a stale file is never read)."""
    h = hashlib.sha1(Path(__file__).read_bytes())
    h.update(f"|casadi {ca.__version__}".encode())
    return Path(cache_dir) / f"biped_model_{h.hexdigest()[:20]}.casadi"


def _read_functions(path: Path) -> dict[str, ca.Function] | None:
    """The Functions of a cache file by name; None when it is missing, unreadable, or its
    content does not match its checksum (a damaged file is rebuilt, never trusted)."""
    try:
        header, digest, names, payload = path.read_text().split("\n", 3)
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if header != _CACHE_HEADER or hashlib.sha1(payload.encode()).hexdigest() != digest:
        return None
    try:
        stream = ca.StringDeserializer(payload)
        return {name: stream.unpack() for name in names.split(",")}
    except RuntimeError:
        return None


def _write_functions(path: Path, functions: dict[str, ca.Function]) -> None:
    """Write a cache file (to a temporary name, renamed into place); an unwritable directory
    leaves no file (the next process builds the Functions again)."""
    stream = ca.StringSerializer()
    for fn in functions.values():
        stream.pack(fn)
    payload = stream.encode()
    digest = hashlib.sha1(payload.encode()).hexdigest()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text("\n".join([_CACHE_HEADER, digest, ",".join(functions), payload]))
        os.replace(tmp, path)
    except OSError:
        pass


def _model(fn: dict[str, ca.Function]) -> BipedModel:
    """The model of the Functions :func:`_functions` returns."""
    stance = Phase(
        name="single_support",
        ode=fn["ode"],
        residual=fn["residual"],
        outputs=fn["outputs"],
        energy=fn["energy"],
        state_names=STATE_NAMES,
        input_names=INPUT_NAMES,
        param_names=PARAM_NAMES,
    )
    transition = ImplicitTransition(name="impact", variables=(("dqe_plus", 7), ("impulse", 2)),
                                    residual=fn["impact_residual"], post=fn["impact_transition"])
    return BipedModel(
        stance=stance,
        impact=fn["impact"],
        impact_residual=fn["impact_residual"],
        impact_post=fn["impact_post"],
        angular_momentum=fn["angular_momentum"],
        kinematics=fn["kinematics"],
        forward_dynamics=fn["forward_dynamics"],
        impact_transition=transition,
    )


def _functions() -> dict[str, ca.Function]:
    """Every Function of the model, built from its equations, by name."""
    q = ca.SX.sym("q", 5)
    dq = ca.SX.sym("dq", 5)
    ddq = ca.SX.sym("ddq", 5)
    u = ca.SX.sym("u", 4)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    par = _unpack(p)
    g = par["gravity"]
    k = par["stiffness"]
    # the vertical in ground coordinates on a slope phi (uphill positive): (sin phi, cos phi)
    up = ca.vertcat(ca.sin(par["slope"]), ca.cos(par["slope"]))
    x = ca.vertcat(q, dq)
    xdot = ca.vertcat(ca.SX.sym("xdot_q", 5), ddq)

    pts = _points(q, par)
    D, Cdq, G, T, Vg = _lagrangian_terms(pts, q, dq, g, up)
    Bu = ca.vertcat(u, 0)
    Kq = ca.vertcat(0, 0, k * q[2], k * q[3], 0)
    Vs = 0.5 * k * (q[2] ** 2 + q[3] ** 2)

    rhs = Bu - Kq - Cdq - G
    res = ca.vertcat(xdot[:5] - dq, D @ ddq - rhs)
    residual = ca.Function(
        "biped_stance_residual", [x, xdot, u, p], [res], ["x", "xdot", "u", "p"], ["res"], _CSE
    )
    qdd_explicit = ca.solve(D, rhs)
    forward = ca.Function(
        "biped_forward_dynamics", [q, dq, u, p], [qdd_explicit], ["q", "dq", "u", "p"], ["ddq"], _CSE
    )
    ode = ca.Function(
        "biped_stance_ode", [x, u, p], [ca.vertcat(dq, qdd_explicit)], ["x", "u", "p"], ["xdot"], _CSE
    )

    # Kinematics and ground reaction force of the stance foot.
    pos = {name: r for name, _, r in pts}
    masses = [m for _, m, _ in pts]
    M = sum(masses)
    com = sum(m * r for _, m, r in pts) / M
    vel = {name: ca.jacobian(r, q) @ dq for name, _, r in pts}
    acc = {name: ca.jacobian(vel[name], q) @ dq + ca.jacobian(r, q) @ ddq for name, _, r in pts}
    grf = sum(m * (acc[name] + g * up) for name, m, _ in pts)
    com_vel = sum(m * vel[name] for name, m, _ in pts) / M
    spring = ca.vertcat(-k * q[2], -k * q[3])
    leg_force = ca.vertcat(u[2], u[3]) + spring
    power = u * dq[:4]

    out_names = [
        "grf", "swing_foot", "swing_foot_velocity", "hip", "torso", "com", "com_velocity",
        "spring_force", "leg_force", "power",
    ]
    out_exprs = [
        grf, pos["swing_foot"], vel["swing_foot"], pos["hip"], pos["torso"], com, com_vel,
        spring, leg_force, power,
    ]
    outputs = ca.Function(
        "biped_stance_outputs", [x, xdot, u, p], out_exprs, ["x", "xdot", "u", "p"], out_names, _CSE
    )
    energy = ca.Function(
        "biped_energy", [x, p], [T, Vg, Vs], ["x", "p"],
        ["kinetic", "potential_gravity", "potential_spring"],
    )
    kin_names = ["stance_foot", "stance_leg", "hip", "swing_leg", "swing_foot", "torso"]
    kinematics = ca.Function(
        "biped_kinematics", [x, p],
        [pos[n] for n in kin_names] + [com, vel["swing_foot"], com_vel],
        ["x", "p"], kin_names + ["com", "swing_foot_velocity", "com_velocity"],
    )

    point = ca.SX.sym("point", 2)
    H = 0
    for name, m, r in pts:
        rel = r - point
        H += m * (rel[0] * vel[name][1] - rel[1] * vel[name][0])
    angular_momentum = ca.Function(
        "biped_angular_momentum", [x, point, p], [H], ["x", "point", "p"], ["H"]
    )

    # Impact in extended coordinates q_e = (q, x1, y1): stance foot free.
    base = ca.SX.sym("base", 2)
    qe = ca.vertcat(q, base)
    pts_e = _points(q, par, base=(base[0], base[1]))
    De = ca.SX.zeros(7, 7)
    for _, m, r in pts_e:
        J = ca.jacobian(r, qe)
        De += m * (J.T @ J)
    swing_e = {n: r for n, _, r in pts_e}["swing_foot"]
    E = ca.jacobian(swing_e, qe)
    De = ca.substitute(De, base, ca.DM.zeros(2))
    E = ca.substitute(E, base, ca.DM.zeros(2))
    dqe_minus = ca.vertcat(dq, 0, 0)
    dqe_plus = ca.SX.sym("dqe_plus", 7)
    impulse = ca.SX.sym("impulse", 2)
    imp_res = ca.vertcat(De @ (dqe_plus - dqe_minus) - E.T @ impulse, E @ dqe_plus)
    impact_residual = ca.Function(
        "biped_impact_residual", [x, dqe_plus, impulse, p], [imp_res],
        ["x", "dqe_plus", "impulse", "p"], ["res"],
    )
    R = ca.DM(RELABEL)
    x_plus = ca.vertcat(R @ q, R @ dqe_plus[:5])
    lifted = dqe_plus[5:7]
    impact_post = ca.Function(
        "biped_impact_post", [x, dqe_plus], [x_plus, lifted],
        ["x", "dqe_plus"], ["x_plus", "lifted_foot_velocity"],
    )
    impact_transition = ca.Function("biped_impact_transition", [x, dqe_plus, impulse], [x_plus, lifted],
                                    ["x", "dqe_plus", "impulse"], ["x_plus", "lifted_foot_velocity"])
    KKT = ca.blockcat([[De, -E.T], [E, ca.SX.zeros(2, 2)]])
    sol = ca.solve(KKT, ca.vertcat(De @ dqe_minus, 0, 0))
    impact = ca.Function(
        "biped_impact", [x, p],
        [ca.vertcat(R @ q, R @ sol[:5]), sol[7:9], sol[5:7]],
        ["x", "p"], ["x_plus", "impulse", "lifted_foot_velocity"],
    )

    return {"ode": ode, "residual": residual, "outputs": outputs, "energy": energy, "impact": impact,
            "impact_residual": impact_residual, "impact_post": impact_post, "impact_transition": impact_transition,
            "angular_momentum": angular_momentum, "kinematics": kinematics, "forward_dynamics": forward}
