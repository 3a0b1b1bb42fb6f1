"""``spacegaits solve`` for the quadruped models: multistart, checks, result files.

Back end ``("quadruped", "collocation")`` of :data:`spacegaits_ocp.commands.solve.BACKENDS`.
:func:`solve_and_write` builds the :class:`~spacegaits_ocp.transcription.quadruped_gait.QuadrupedGaitOCP`
of a problem file, solves it from ``starts`` guesses (the default SLIP-like guess,
then seeded variations; best IPOPT success kept), re-integrates every phase with
the optimal piecewise-constant torques (refining the mesh, warm-started, while the
error exceeds ``checks.state_tolerance``), checks energy conservation of a
passive phase, and writes into the result directory:

``summary.json``   problem, model, cost, success, status, costs, design, gait,
                   solver, checks, hildebrand (see :func:`summary_dict`);
``trajectory.csv`` ``t``, ``phase``, the model's coordinates and rates, hip
                   torques, leg forces (:func:`trajectory_columns` has the units);
``solution.json``  everything a forward simulator needs (read back with
                   :func:`load_result`);
PNG plots          :mod:`spacegaits_ocp.plots.quadruped`.

The file ``solution.json`` (format ``spacegaits-quadruped-solution/1``)
-------------------------------------------------------------------------
A JSON object; arrays are nested lists, row-major (``X[i][k]`` is state i at
mesh point k).  Keys:

``format``          "spacegaits-quadruped-solution/1"
``problem``         problem name; ``problem_file`` its path (or null)
``model``           "quadruped_sagittal" or "quadruped_coronal"
``success``         the solve's verdict (IPOPT and every check)
``parameters``      {name: value} of the model's parameter vector (the
                    ``SagittalParameters`` / ``CoronalParameters`` fields, SI
                    units; ``k`` and ``c`` are the values the dynamics used, i.e.
                    the series leg-soil equivalents when a soil is given; the
                    foot entries are those of phase 0)
``parameter_names`` the order of the parameter vector p
``design``          {"k" [N/m], "l0" [m], "d" [m]} (d is v in the coronal plane;
                    "k_leg" [N/m] the leg's own spring before any soil series)
``sequence``        phase names of one stride, e.g. ["rear_stance", "flight",
                    "front_stance", "flight"]; the stride is cyclic
``durations``       [s] per phase; ``stride_time`` [s], ``stride_length`` [m]
                    (advance of the shift coordinate x over a stride; 0 in the
                    coronal plane), ``speed`` [m/s] (forward speed; coronal: the
                    out-of-plane speed used to normalise costs), ``apex_height``
                    [m] or null
``scheme``          {"name": "radau"|"legendre", "degree": int}
``phases``          one object per phase of the stride, in order:
                    ``name``, ``t_start`` [s] (in the stride), ``duration`` [s],
                    ``state_names`` (nx), ``input_names`` (nu = 2: hip torques
                    [N m]), ``stance_legs``, ``airborne_legs``,
                    ``mesh_times`` (N+1) and ``collocation_times`` (N d) [s,
                    phase-local], ``X`` (nx x N+1) states at the mesh points,
                    ``Xc`` (nx x N d) at the collocation points, ``U`` (nu x N)
                    torques, constant on mesh interval k = [mesh_times[k],
                    mesh_times[k+1]), ``p`` (np) the phase's parameter vector
                    (stance feet in place), ``event`` ("touchdown" | "liftoff")
                    and ``event_legs`` of the transition that ends the phase
``touchdown_angles`` {leg: absolute leg angle [rad] at its touchdown} (angle
                    from the downward slope normal, foot ahead positive; the
                    value just before the touchdown transition)
``liftoff_angles``   {leg: leg angle [rad] at lift-off}
``initial_state``   {"phase": name of phase 0, "x": its state at t = 0}

:func:`load_result` returns these as a :class:`QuadrupedResultRecord`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.errors import InputError

SOLUTION_FORMAT = "spacegaits-quadruped-solution/1"


@dataclass
class PhaseRecord:
    """One collocated phase of a stored stride (see the module docstring).

    Attributes
    ----------
    name : str
        Phase name (``flight``, ``rear_stance``, ``double_stance``, ``front_stance``;
        coronal: ``left_stance`` / ``right_stance``).
    t_start, duration : float
        Start within the stride and duration [s].
    state_names, input_names : list of str
    stance_legs, airborne_legs : list of str
    mesh_times : numpy.ndarray
        (N+1,) phase-local times of the mesh points [s].
    collocation_times : numpy.ndarray
        (N d,) phase-local times of the collocation points [s].
    X : numpy.ndarray
        (nx, N+1) states at the mesh points.
    Xc : numpy.ndarray
        (nx, N d) states at the collocation points.
    U : numpy.ndarray
        (nu, N) hip torques [N m], constant on each mesh interval.
    p : numpy.ndarray
        (np,) parameter vector of the phase.
    event : str
        ``"touchdown"`` or ``"liftoff"``: the transition that ends the phase.
    event_legs : list of str
        Legs that land / lift off there.
    """

    name: str
    t_start: float
    duration: float
    state_names: list
    input_names: list
    stance_legs: list
    airborne_legs: list
    mesh_times: np.ndarray
    collocation_times: np.ndarray
    X: np.ndarray
    Xc: np.ndarray
    U: np.ndarray
    p: np.ndarray
    event: str
    event_legs: list

    def torque(self, t: float) -> np.ndarray:
        """(nu,) hip torques [N m] at phase-local time t (piecewise constant)."""
        k = int(np.clip(np.searchsorted(self.mesh_times, t, side="right") - 1, 0, self.U.shape[1] - 1))
        return self.U[:, k].copy()


@dataclass
class QuadrupedResultRecord:
    """A solved quadruped stride as read from ``solution.json`` (:func:`load_result`).

    Attributes
    ----------
    problem : str
    problem_file : str or None
    model : str
        ``"quadruped_sagittal"`` or ``"quadruped_coronal"``.
    success : bool
    parameters : dict
        {name: value} of the parameter vector, SI units (k, c as used by the dynamics).
    parameter_names : list of str
        Order of the parameter vector.
    design : dict
        ``k`` [N/m], ``l0`` [m], ``d`` [m], ``k_leg`` [N/m].
    sequence : list of str
        Phase names of one (cyclic) stride.
    durations : numpy.ndarray
        (n,) phase durations [s].
    stride_time, stride_length, speed : float
        [s], [m], [m/s].
    apex_height : float or None
        [m].
    scheme : dict
        ``name``, ``degree`` of the collocation.
    phases : list of PhaseRecord
    touchdown_angles, liftoff_angles : dict
        {leg: angle [rad]}.
    initial_state : dict
        ``phase`` (name) and ``x`` (numpy.ndarray) at t = 0.
    path : pathlib.Path
        The result directory.
    """

    problem: str
    problem_file: str | None
    model: str
    success: bool
    parameters: dict
    parameter_names: list
    design: dict
    sequence: list
    durations: np.ndarray
    stride_time: float
    stride_length: float
    speed: float
    apex_height: float | None
    scheme: dict
    phases: list = field(default_factory=list)
    touchdown_angles: dict = field(default_factory=dict)
    liftoff_angles: dict = field(default_factory=dict)
    initial_state: dict = field(default_factory=dict)
    path: Path | None = None

    def parameter_vector(self) -> np.ndarray:
        """(np,) base parameter vector in :attr:`parameter_names` order."""
        return np.array([self.parameters[n] for n in self.parameter_names], float)

    def model_parameters(self):
        """The parameters as a ``SagittalParameters`` / ``CoronalParameters``."""
        from spacegaits_ocp.models.quadruped_coronal import CoronalParameters
        from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters

        cls = SagittalParameters if self.model == "quadruped_sagittal" else CoronalParameters
        return cls.from_vector(self.parameter_vector())

    def virtual_leg_model(self):
        """The model's phases and transitions (:class:`~spacegaits_ocp.models.virtual_leg.VirtualLegModel`)."""
        from spacegaits_ocp.models.quadruped_coronal import coronal_model
        from spacegaits_ocp.models.quadruped_sagittal import sagittal_model

        return sagittal_model() if self.model == "quadruped_sagittal" else coronal_model()


def load_result(result_dir) -> QuadrupedResultRecord:
    """Read ``solution.json`` of a quadruped result directory.

    Parameters
    ----------
    result_dir : str or pathlib.Path
        A directory written by ``spacegaits solve problems/quadruped_*.toml`` (or
        the ``solution.json`` file itself).

    Returns
    -------
    QuadrupedResultRecord

    Raises
    ------
    InputError
        When the directory has no ``solution.json`` or it is not of format
        :data:`SOLUTION_FORMAT`.
    """
    path = Path(result_dir)
    file = path if path.suffix == ".json" else path / "solution.json"
    if not file.is_file():
        raise InputError(str(path), "solution.json", str(file),
                         "a quadruped result directory (written by spacegaits solve)")
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(str(file), "JSON", str(err), "a solution.json written by spacegaits solve") from None
    if not isinstance(data, dict) or data.get("format") != SOLUTION_FORMAT:
        raise InputError(str(file), "format", data.get("format") if isinstance(data, dict) else None,
                         repr(SOLUTION_FORMAT))
    phases = []
    for ph in data["phases"]:
        phases.append(PhaseRecord(
            name=ph["name"], t_start=float(ph["t_start"]), duration=float(ph["duration"]),
            state_names=list(ph["state_names"]), input_names=list(ph["input_names"]),
            stance_legs=list(ph["stance_legs"]), airborne_legs=list(ph["airborne_legs"]),
            mesh_times=np.array(ph["mesh_times"], float), collocation_times=np.array(ph["collocation_times"], float),
            X=np.array(ph["X"], float), Xc=np.array(ph["Xc"], float), U=np.array(ph["U"], float),
            p=np.array(ph["p"], float), event=ph["event"], event_legs=list(ph["event_legs"])))
    init = dict(data["initial_state"])
    init["x"] = np.array(init["x"], float)
    return QuadrupedResultRecord(
        problem=data["problem"], problem_file=data.get("problem_file"), model=data["model"],
        success=bool(data["success"]), parameters={k: float(v) for k, v in data["parameters"].items()},
        parameter_names=list(data["parameter_names"]), design={k: float(v) for k, v in data["design"].items()},
        sequence=list(data["sequence"]), durations=np.array(data["durations"], float),
        stride_time=float(data["stride_time"]), stride_length=float(data["stride_length"]),
        speed=float(data["speed"]), apex_height=None if data.get("apex_height") is None else float(data["apex_height"]),
        scheme=dict(data["scheme"]), phases=phases,
        touchdown_angles={k: float(v) for k, v in data["touchdown_angles"].items()},
        liftoff_angles={k: float(v) for k, v in data["liftoff_angles"].items()},
        initial_state=init, path=file.parent)


# =========================================================================== problem -> OCP
#: Named soils of ``environment.soil`` (``custom`` reads the ``[soil]`` table).  ``seed_demo``:
#: the seed's impact demonstration (Fig. 9: K = 30000, B = 1.5 * 0.5 * K, Hertzian n = 3/2).
NAMED_SOILS = {"seed_demo": {"K": 30000.0, "B": 0.75 * 30000.0, "n": 1.5}}


@dataclass
class QuadrupedSetup:
    """A problem file turned into the transcription's inputs.

    Attributes
    ----------
    settings : QuadrupedGaitSettings
    params : SagittalParameters or CoronalParameters
        Constants (k, l0, d as fixed or as the file's values).
    soil : dict or None
        ``K``, ``B``, ``n`` of the soil and its linearisation ``k_ground`` [N/m],
        ``c_ground`` [N s/m], ``depth`` [m] under half the weight; None on rigid ground.
    """

    settings: object
    params: object
    soil: dict | None = None


def quadruped_setup(prob) -> QuadrupedSetup:
    """The :class:`QuadrupedGaitSettings` and parameters of a quadruped problem file."""
    import math

    from spacegaits_ocp.bodies import get_body
    from spacegaits_ocp.models.contact import Soil, linearise_ground
    from spacegaits_ocp.models.quadruped_coronal import CoronalParameters
    from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters
    from spacegaits_ocp.transcription.quadruped_gait import QuadrupedGaitSettings

    source = str(prob.path or "<problem>")
    coronal = prob.model == "quadruped_coronal"
    rb, ds, gt, env, act = prob["robot"], prob["design"], prob["gait"], prob["environment"], prob["actuators"]
    tr, sv = prob["transcription"], prob["solver"]
    body = get_body(env["body"], source=source, key="environment.body")
    g = env["gravity"] if env["gravity"] is not None else body.g
    common = dict(m=rb["body_mass"], m_l=rb["leg_mass"], l_l=rb["leg_com"], k=ds["k"], c=rb["damping"],
                  g=g, mu=rb["friction"])
    try:
        if coronal:
            params = CoronalParameters(I_x=rb["body_inertia"], I_lx=rb["leg_inertia"], l0_left=ds["l0"],
                                       l0_right=ds["l0"], v=ds["d"], omega=math.radians(env["slope"]), **common)
        else:
            params = SagittalParameters(I=rb["body_inertia"], I_l=rb["leg_inertia"], l0_rear=ds["l0"],
                                        l0_front=ds["l0"], d=ds["d"], phi=math.radians(env["slope"]), **common)
    except InputError as err:
        raise InputError(source, err.key, err.value, err.allowed) from None
    soil = None
    if env["soil"] != "rigid":
        data = NAMED_SOILS[env["soil"]] if env["soil"] in NAMED_SOILS else dict(prob["soil"])
        ground = Soil(K=data["K"], B=data["B"], n=data["n"])
        lin = linearise_ground(ground, 0.5 * params.total_mass * g)
        soil = dict(name=env["soil"], K=ground.K, B=ground.B, n=ground.n, k_ground=lin.k, c_ground=lin.c,
                    depth=lin.depth)
    intervals = tr["intervals"]
    if tr["flight_intervals"] is not None:
        phase_names = ("flight", "left_stance", "double_stance", "right_stance") if coronal else (
            "flight", "rear_stance", "double_stance", "front_stance")
        intervals = {n: (tr["flight_intervals"] if n == "flight" else tr["intervals"]) for n in phase_names}
    modes = {v: ds[f"{v}_mode"] for v in ("k", "l0", "d")}
    all_fixed = all(m == "fixed" for m in modes.values())
    settings = QuadrupedGaitSettings(
        phases=gt["sequence"] if isinstance(gt["sequence"], str) else tuple(gt["sequence"]),
        model="coronal" if coronal else "sagittal",
        body=body.name, gravity=env["gravity"], slope=None,
        ground_compliance=None if soil is None else (soil["k_ground"], soil["c_ground"]),
        fixed_design=tuple(v for v, m in modes.items() if m == "fixed"),
        gamma=prob[""]["gamma"],
        speed=gt["speed"], speed_bounds=(gt["speed_min"], gt["speed_max"]),
        apex_height=gt["apex_height"], apex_phase=gt["apex_phase"],
        apex_above_rest_length=(gt["apex_above_l0_min"], gt["apex_above_l0_max"]),
        design="fixed" if all_fixed else "free",
        stiffness_bounds=(ds["k_min"], ds["k_max"]), rest_length_bounds=(ds["l0_min"], ds["l0_max"]),
        half_distance_bounds=(ds["d_min"], ds["d_max"]), design_start=(ds["k"], ds["l0"], ds["d"]),
        cost=prob.cost, passive=act["passive"], torque_max=act["torque_max"], escape_limit=gt["escape_limit"],
        clearance=gt["clearance"], symmetric=gt["symmetric"], intervals=intervals, scheme=tr["scheme"], degree=tr["degree"],
        duration_bounds=(gt["duration_min"], gt["duration_max"]),
        ipopt={"max_iter": sv["max_iter"], "tol": sv["tol"]},
        # solver.compile ("auto" / "never") as for the biped, once the quadruped schema has the key
        compile=sv["compile"],
    )
    from spacegaits_ocp.models.quadruped_coronal import coronal_model
    from spacegaits_ocp.models.quadruped_sagittal import sagittal_model

    seq = settings.sequence(coronal_model() if coronal else sagittal_model(), source, key="gait.sequence")
    if gt["symmetric"]:
        a, b = ("left_stance", "right_stance") if coronal else ("rear_stance", "front_stance")
        swap = {a: b, b: a}
        n = len(seq)
        if n % 2 or any(swap.get(seq[j], seq[j]) != seq[j + n // 2] for j in range(n // 2)):
            raise InputError(source, "gait.symmetric", True, "false, or a gait.sequence whose second half is "
                             f"its first with the legs swapped (not {seq})")
    return QuadrupedSetup(settings=settings, params=params, soil=soil)


# =========================================================================== physics checks
def phase_rhs(ph, massless: bool):
    """``rhs(x, u, p) -> xdot`` of a phase for integration.

    The model's ``ode``, except for massless legs (``m_l = I_l = 0``) in a phase with an
    airborne leg: there the airborne leg's rows of the mass matrix vanish (its angle is
    placed, not integrated), so ``ode`` is singular.  Then the body's accelerations solve
    the body rows ``M_bb qdd_b = Q_b - h_b`` exactly (``M`` has no body-leg coupling), and
    the leg angle is given ``qdd = tau`` (its residual row reads ``0 = tau``) so that the
    system stays regular; only the body states are physical in that case.
    """
    import casadi as ca

    if not (massless and ph.airborne_legs):
        return ph.ode
    nq = ph.nq
    x, u, p = ca.SX.sym("x", ph.nx), ca.SX.sym("u", ph.nu), ca.SX.sym("p", ph.np)
    M = ph.mass_matrix(x, p)
    r = ph.residual(x, ca.vertcat(x[nq:], ca.SX.zeros(nq)), u, p)[nq:]  # h - Q
    mask = ca.diag(ca.DM([0.0, 0.0, 0.0] + [1.0] * (nq - 3)))
    qdd = ca.solve(M + mask, -r)
    return ca.Function(f"{ph.name}_body_rhs", [x, u, p], [ca.vertcat(x[nq:], qdd)], ["x", "u", "p"], ["xdot"])


def body_rows(ph) -> np.ndarray:
    """Indices of the body coordinates and their rates in a phase's state vector."""
    nq = ph.nq
    return np.r_[0:3, nq:nq + 3]


@dataclass
class QuadrupedChecks:
    """Physical checks of a solved stride (each ``{value, tolerance, passed, unit, note}``).

    Attributes
    ----------
    checks : dict
        ``reintegration`` (max state error over phases), ``passive_energy`` (relative
        T + V drift with c = 0, tau = 0), ``dense_leg_force`` (most negative axial force
        on the re-integrated dense grid / weight).
    per_phase : list of dict
        Re-integration error and energy drift of each phase.
    local_error : list of numpy.ndarray
        (N_j,) per-interval re-integration errors.
    """

    checks: dict
    per_phase: list
    local_error: list

    @property
    def passed(self) -> bool:
        return all(c["passed"] for c in self.checks.values())

    def failed(self) -> list[str]:
        return [n for n, c in self.checks.items() if not c["passed"]]


def _check(value: float, tol: float, unit: str = "-", note: str = "") -> dict:
    value = float(value)
    return {"value": value, "tolerance": float(tol), "passed": bool(np.isfinite(value) and value <= tol),
            "unit": unit, "note": note}


def check_stride(ocp, res, tolerances: dict) -> QuadrupedChecks:
    """Re-integrate every phase with its optimal torques, check passive energy and stance forces.

    Parameters
    ----------
    ocp : QuadrupedGaitOCP
    res : QuadrupedGaitResult
    tolerances : dict
        ``state_tolerance``, ``energy_tolerance``, ``force_tolerance`` (the problem's [checks]).
    """
    from spacegaits_ocp.simulate.reintegrate import integrate_passive, reintegrate

    massless = ocp.massless_legs
    W = ocp.weight
    ic = ocp.names.index("c")
    per_phase, local, worst_force = [], [], 0.0
    worst_state, worst_energy = 0.0, 0.0
    for ph, v in zip(ocp.phases, res.phases):
        rhs = phase_rhs(ph, massless)
        rows = body_rows(ph) if (massless and ph.airborne_legs) else np.arange(ph.nx)
        ri = reintegrate(rhs, v.mesh_times, v.X, v.collocation_times, v.Xc, v.U, v.p)
        if len(rows) < ph.nx:
            # massless airborne leg: compare the body states (at the mesh points, integrating
            # the whole phase from x(0); interval-local errors on the body rows)
            glob = float(np.max(np.abs(ri.mesh_states[rows] - v.X[rows])))
            loc = np.array([float(np.max(np.abs(ri.mesh_states[rows, k + 1] - v.X[rows, k + 1])))
                            for k in range(v.U.shape[1])])
        else:
            glob, loc = ri.global_error, ri.local_error
        if ph.stance_legs:  # axial force on the dense re-integrated grid
            n = ri.x_dense.shape[1]
            out = ph.liftoff.map(n)(x=ri.x_dense, p=np.tile(v.p[:, None], n))
            for leg in ph.stance_legs:
                worst_force = max(worst_force, float(-np.min(np.array(out[f"liftoff_{leg}"]).ravel())) / W)
        # passive energy: c = 0, tau = 0 from the phase's collocated start
        p0 = v.p.copy()
        p0[ic] = 0.0
        _, X = integrate_passive(rhs, v.X[:, 0], v.duration, ph.nu, p0, samples=50)
        E = []
        for x in X.T:
            e = ph.energy(x=x, p=p0)
            E.append(float(e["kinetic"]) + float(e["potential_gravity"]) + float(e["potential_spring"]))
        E = np.array(E)
        scale = max(abs(E[0]), 1e-12)
        drift = float(np.max(np.abs(E - E[0])) / scale)
        worst_state = max(worst_state, glob)
        worst_energy = max(worst_energy, drift)
        per_phase.append({"phase": v.prefix, "reintegration_error": glob, "passive_energy_drift": drift,
                          "compared": "body states" if len(rows) < ph.nx else "all states"})
        local.append(np.asarray(loc))
    note = ("massless legs: airborne leg angles are placed, not integrated; body states compared"
            if massless else "")
    checks = {
        "reintegration": _check(worst_state, tolerances["state_tolerance"], "m, rad, m/s, rad/s",
                                "DOP853 (rtol 1e-11) per phase with the optimal piecewise-constant torques; "
                                + note),
        "passive_energy": _check(worst_energy, tolerances["energy_tolerance"], "-",
                                 "relative drift of T + V, c = 0 and tau = 0, each phase from its start"),
        "dense_leg_force": _check(worst_force, tolerances["force_tolerance"], "-",
                                  "most negative axial stance force on the dense grid / weight"),
    }
    return QuadrupedChecks(checks=checks, per_phase=per_phase, local_error=local)


# =========================================================================== trajectory table
def trajectory_columns(ocp) -> list[tuple[str, str, str]]:
    """(name, unit, meaning) of the columns of ``trajectory.csv`` for the OCP's model."""
    lay = ocp.layout
    h, v, a, g = lay.horizontal, lay.vertical, lay.angle, lay.leg_angle
    ang = "roll" if ocp.coronal else "pitch"
    cols = [
        ("t", "s", "time in the stride"),
        ("phase", "-", "contact phase (" + ", ".join(lay.phases) + ")"),
        (h, "m", "body CoM along the ground line" + (" (lateral)" if ocp.coronal else "")),
        (v, "m", "body CoM normal to the ground line"),
        (a, "rad", f"body {ang}, counter-clockwise positive"),
        (f"{h}_dot", "m/s", f"rate of {h}"), (f"{v}_dot", "m/s", f"rate of {v}"),
        (f"{a}_dot", "rad/s", f"rate of {a}"),
    ]
    for leg in lay.legs:
        cols += [
            (f"{g}_{leg}", "rad", (f"{leg} leg angle from the downward normal (state in flight, from the "
             "geometry in stance)")),
            (f"{g}_{leg}_dot", "rad/s", f"rate of {g}_{leg}"),
            (f"contact_{leg}", "-", f"1 when the {leg} foot is on the ground"),
            (f"leg_length_{leg}", "m", f"{leg} leg length (l0 in flight)"),
            (f"leg_length_rate_{leg}", "m/s", f"rate of leg_length_{leg}"),
            (f"tau_{leg}", "N m", f"{leg} hip torque on the leg"),
            (f"leg_force_{leg}", "N", f"{leg} axial leg force k (l0 - l) - c ldot (0 in flight)"),
            (f"grf_{leg}_{h}", "N", f"ground reaction force on the {leg} foot, along the ground"),
            (f"grf_{leg}_{v}", "N", f"ground reaction force on the {leg} foot, normal"),
            (f"foot_{leg}_{h}", "m", f"{leg} foot position"), (f"foot_{leg}_{v}", "m", ""),
            (f"hip_{leg}_{h}", "m", f"{leg} hip position"), (f"hip_{leg}_{v}", "m", ""),
            (f"hip_power_{leg}", "W", f"{leg} hip power tau (d{g}/dt - d{a}/dt)"),
        ]
    cols += [("com_" + h, "m", "system CoM (body and legs)"), ("com_" + v, "m", "")]
    return cols


def trajectory_table(ocp, res) -> dict[str, np.ndarray]:
    """Samples of the stride at every mesh and collocation point of every phase.

    At a mesh point shared by two intervals the later interval's torque is used; the
    phase end uses the last interval's.  xdot (for the ground reaction forces) comes from
    the model's dynamics (:func:`phase_rhs`).
    """
    lay = ocp.layout
    h, v, a, g = lay.horizontal, lay.vertical, lay.angle, lay.leg_angle
    names = [c for c, _, _ in trajectory_columns(ocp)]
    rows: dict[str, list] = {n: [] for n in names}
    massless = ocp.massless_legs
    for ph, val in zip(ocp.phases, res.phases):
        rhs = phase_rhs(ph, massless)
        t_loc = np.r_[val.mesh_times, val.collocation_times]
        X = np.hstack([val.X, val.Xc])
        order = np.argsort(t_loc, kind="stable")
        t_loc, X = t_loc[order], X[:, order]
        keep = np.r_[True, np.diff(t_loc) > 1e-12]
        t_loc, X = t_loc[keep], X[:, keep]
        N = val.U.shape[1]
        k = np.clip(np.searchsorted(val.mesh_times, t_loc + 1e-12, side="right") - 1, 0, N - 1)
        U = val.U[:, k]
        n = t_loc.size
        P = np.tile(val.p[:, None], n)
        xdot = np.array(rhs.map(n)(X, U, P))
        out = ph.outputs.map(n)(x=X, xdot=xdot, u=U, p=P)
        out = {key: np.array(o) for key, o in out.items()}
        rows["t"] += list(val.t_start + t_loc)
        rows["phase"] += [ph.name] * n
        sn = list(ph.state_names)
        for c in (h, v, a):
            rows[c] += list(X[sn.index(c)])
            rows[f"{c}_dot"] += list(X[sn.index(f"{c}_dot")])
        for j, leg in enumerate(lay.legs):
            rows[f"{g}_{leg}"] += list(out[f"leg_angle_{leg}"].ravel())
            rows[f"{g}_{leg}_dot"] += list(out[f"leg_angle_rate_{leg}"].ravel())
            rows[f"contact_{leg}"] += list(out[f"contact_{leg}"].ravel().astype(int))
            rows[f"leg_length_{leg}"] += list(out[f"leg_length_{leg}"].ravel())
            rows[f"leg_length_rate_{leg}"] += list(out[f"leg_length_rate_{leg}"].ravel())
            rows[f"tau_{leg}"] += list(U[j])
            rows[f"leg_force_{leg}"] += list(out[f"leg_force_{leg}"].ravel())
            rows[f"grf_{leg}_{h}"] += list(out[f"grf_{leg}"][0])
            rows[f"grf_{leg}_{v}"] += list(out[f"grf_{leg}"][1])
            rows[f"foot_{leg}_{h}"] += list(out[f"foot_{leg}"][0])
            rows[f"foot_{leg}_{v}"] += list(out[f"foot_{leg}"][1])
            rows[f"hip_{leg}_{h}"] += list(out[f"hip_{leg}"][0])
            rows[f"hip_{leg}_{v}"] += list(out[f"hip_{leg}"][1])
            rows[f"hip_power_{leg}"] += list(out[f"hip_power_{leg}"].ravel())
        rows["com_" + h] += list(out["com"][0])
        rows["com_" + v] += list(out["com"][1])
    return {k: np.array(vv) for k, vv in rows.items()}


def write_trajectory(table: dict, columns, path: Path) -> None:
    import csv

    names = [c for c, _, _ in columns]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for i in range(table["t"].size):
            w.writerow([table[c][i] if c == "phase" else f"{table[c][i]:.10g}" for c in names])


# =========================================================================== Hildebrand
def hildebrand_of_stride(ocp, res, strides: int = 4, samples: int = 4000) -> dict:
    """Duty factors, phase relationship and gait class of the periodic stride.

    The stride is sampled uniformly (``samples`` points), each leg's contact flag taken
    from the phase containing the sample, tiled ``strides`` times
    (:func:`~spacegaits_ocp.analysis.hildebrand.tile_periodic`) and classified.  The
    sagittal legs are Hildebrand's ``hind`` (rear) and ``fore`` (front) feet, the coronal
    ones ``left`` and ``right``.
    """
    from spacegaits_ocp.analysis.hildebrand import classify, tile_periodic

    T = float(np.sum(res.durations))
    t = np.linspace(0.0, T, samples + 1)
    ends = np.cumsum(res.durations)
    j = np.minimum(np.searchsorted(ends, t, side="right"), len(ends) - 1)
    feet = ("left", "right") if ocp.coronal else ("hind", "fore")
    contacts = {}
    for foot, leg in zip(feet, ocp.layout.legs):
        contacts[foot] = np.array([1 if leg in ocp.phases[i].stance_legs else 0 for i in j])
    rec = tile_periodic(t, contacts, None, repeats=strides)
    out = classify(rec.t, rec.contacts).summary()
    out["legs"] = dict(zip(feet, ocp.layout.legs))
    out["sampling"] = f"{samples} samples per stride, {strides} strides tiled"
    return out


# =========================================================================== solution.json
def solution_dict(prob, ocp, res, success: bool) -> dict:
    """The content of ``solution.json`` (module docstring)."""
    from spacegaits_ocp.outputs import _clean

    names = list(ocp.names)
    p0 = res.phases[0].p
    phases = []
    touchdown, liftoff = {}, {}
    for ph, v, tr in zip(ocp.phases, res.phases, ocp.transitions):
        xe = v.X[:, -1]
        out = ph.outputs(x=xe, xdot=np.zeros(ph.nx), u=v.U[:, -1], p=v.p)
        for leg in tr.legs:
            angle = float(out[f"leg_angle_{leg}"])
            (touchdown if tr.event == "touchdown" else liftoff)[leg] = angle
        phases.append({
            "name": ph.name, "t_start": v.t_start, "duration": v.duration,
            "state_names": list(ph.state_names), "input_names": list(ph.input_names),
            "stance_legs": list(ph.stance_legs), "airborne_legs": list(ph.airborne_legs),
            "mesh_times": v.mesh_times, "collocation_times": v.collocation_times,
            "X": v.X, "Xc": v.Xc, "U": v.U, "p": v.p, "event": tr.event, "event_legs": list(tr.legs),
        })
    return _clean({
        "format": SOLUTION_FORMAT,
        "problem": prob.name,
        "problem_file": str(prob.path) if prob.path else None,
        "model": prob.model,
        "success": success,
        "parameters": dict(zip(names, p0)),
        "parameter_names": names,
        "design": {"k": float(p0[names.index("k")]), "l0": res.l0, "d": res.d, "k_leg": res.k},
        "sequence": list(res.sequence),
        "durations": res.durations,
        "stride_time": res.stride_time,
        "stride_length": res.stride_length,
        "speed": res.speed,
        "apex_height": res.apex_height,
        "scheme": {"name": ocp.scheme.scheme, "degree": ocp.scheme.degree},
        "phases": phases,
        "touchdown_angles": touchdown,
        "liftoff_angles": liftoff,
        "initial_state": {"phase": res.phases[0].name, "x": res.phases[0].X[:, 0]},
    })


# =========================================================================== the solve
@dataclass
class QuadrupedReport:
    """Outcome of :func:`solve_quadruped_problem`.

    Attributes
    ----------
    problem : Problem
    setup : QuadrupedSetup
    ocp : QuadrupedGaitOCP
        The NLP of the final mesh.
    result : QuadrupedGaitResult
        The final stride.
    checks : QuadrupedChecks
    success : bool
        IPOPT succeeded and every check passed.
    reason : str
        Empty on success, else IPOPT's status and / or the failed checks.
    starts : list of dict
        One entry per multistart guess.
    history : list of dict
        One entry per mesh solved.
    solver : dict
        Totals over all solves: ``iterations``, ``wall_s``, ``function_eval_s``,
        ``build_s``, ``starts``, ``best_start``.
    """

    problem: object
    setup: QuadrupedSetup
    ocp: object
    result: object
    checks: QuadrupedChecks
    success: bool
    reason: str
    starts: list
    history: list
    solver: dict


def _log(progress, msg):
    if progress:
        progress(msg)


def solve_quadruped_problem(prob, starts: int | None = None, seed: int | None = None,
                            progress=None) -> QuadrupedReport:
    """Multistart, re-integration checks and mesh refinement of a quadruped problem.

    Guess 0 is the transcription's default SLIP-like guess; guesses 1 .. starts-1 are
    seeded variations (``numpy.random.default_rng([seed, i])``).  The best IPOPT success
    (lowest objective; else the least infeasible) is checked; while the re-integration
    error exceeds ``checks.state_tolerance`` the intervals (up to
    ``checks.max_intervals`` per phase) of the phases whose error is too large are split
    where their local error is (:func:`~spacegaits_ocp.transcription.mesh.refine`) and the
    NLP is re-solved warm-started from the previous stride.
    The starts run one after another in this process (the NLP builds in well under a second).
    """
    import dataclasses

    from spacegaits_ocp.transcription.mesh import refine
    from spacegaits_ocp.transcription.quadruped_gait import QuadrupedGaitOCP

    source = str(prob.path or "<problem>")
    setup = quadruped_setup(prob)
    sv, chk = prob["solver"], prob["checks"]
    starts = sv["starts"] if starts is None else starts
    seed = sv["seed"] if seed is None else seed
    ocp = QuadrupedGaitOCP(setup.settings, setup.params, source=source)
    build = ocp.build_time + ocp.build_solver()
    tally = {"iterations": 0, "wall_s": 0.0, "function_eval_s": 0.0, "build_s": build}
    _log(progress, f"{prob.name}: {prob.model}, {' -> '.join(ocp.sequence)}, cost {prob.cost}, "
         f"{starts} start(s), {ocp.intervals(ocp.sequence[0])} intervals per phase")
    results, log = [], []
    for i in range(starts):
        shape = ocp.default_shape() if i == 0 else ocp.random_shape(np.random.default_rng([seed, i]))
        r = ocp.solve(ocp.guess(shape))
        for key, val in (("iterations", r.iterations), ("wall_s", r.solve_time),
                         ("function_eval_s", r.nlp.time_function_eval)):
            tally[key] += val
        results.append(r)
        log.append({"start": i, "status": r.status, "success": r.success, "objective": r.nlp.f,
                    "iterations": r.iterations, "wall_time_s": r.solve_time})
        _log(progress, f"  start {i + 1}/{starts}: {r.status}, objective {r.nlp.f:.6g}, {r.iterations} "
             f"iterations, {r.solve_time:.1f} s")
    ok = [i for i, r in enumerate(results) if r.success]
    best = min(ok, key=lambda i: results[i].nlp.f) if ok else min(
        range(len(results)), key=lambda i: (results[i].max_violation, results[i].nlp.f))
    res = results[best]
    tol = {k: chk[k] for k in ("state_tolerance", "energy_tolerance", "force_tolerance")}
    report = check_stride(ocp, res, tol)
    history = [_history(ocp, res, report)]
    _log(progress, _describe(ocp, res, report))
    for _ in range(chk["max_refinements"]):
        if report.checks["reintegration"]["passed"] or not res.success:
            break
        # split the intervals of the failing phases (transcription/mesh.py's rule)
        fractions = {}
        for j, (pp, loc) in enumerate(zip(report.per_phase, report.local_error)):
            fr = np.asarray(ocp.ocp.setups[j].fractions, float)
            if pp["reintegration_error"] > chk["state_tolerance"]:
                new_fr = refine(fr, loc, np.zeros(len(fr)), ocp.scheme.degree, chk["state_tolerance"], np.inf,
                                chk["max_intervals"], global_error=pp["reintegration_error"])
                fr = fr if new_fr is None else new_fr
            fractions[j] = fr
        if all(len(fractions[j]) == len(ocp.ocp.setups[j].fractions) for j in fractions):
            _log(progress, "  mesh budget (checks.max_intervals) spent")
            break
        new = QuadrupedGaitOCP(dataclasses.replace(setup.settings, fractions=fractions), setup.params,
                               source=source)
        tally["build_s"] += new.build_time + new.build_solver() + new.build_warm_solver()
        r = new.solve(new.guess_from_result(res), solver="warm")
        for key, val in (("iterations", r.iterations), ("wall_s", r.solve_time),
                         ("function_eval_s", r.nlp.time_function_eval)):
            tally[key] += val
        ocp, res = new, r
        report = check_stride(ocp, res, tol)
        history.append(_history(ocp, res, report))
        _log(progress, _describe(ocp, res, report))
    reasons = []
    if not res.success:
        reasons.append(f"IPOPT: {res.status}")
    if report.failed():
        reasons.append("failed checks: " + ", ".join(
            f"{n} ({report.checks[n]['value']:.3g} > {report.checks[n]['tolerance']:.3g})" for n in report.failed()))
    tally.update(starts=starts, best_start=best, seed=seed, max_constraint_violation=res.max_violation)
    return QuadrupedReport(problem=prob, setup=setup, ocp=ocp, result=res, checks=report,
                           success=not reasons, reason="; ".join(reasons), starts=log, history=history,
                           solver=tally)


def _history(ocp, res, report) -> dict:
    return {"intervals_per_phase": _intervals(ocp), "status": res.status,
            "iterations": res.iterations, "objective": res.nlp.f, "wall_time_s": res.solve_time,
            "reintegration_error": report.checks["reintegration"]["value"], "checks_passed": report.passed}


def _intervals(ocp) -> list[int]:
    """Mesh intervals of each phase of the stride."""
    return [len(st.fractions) for st in ocp.ocp.setups]


def _describe(ocp, res, report) -> str:
    return (f"  intervals {_intervals(ocp)}: {res.status}, {res.cost_name} = "
            f"{res.cost:.6g}, k = {res.k:.1f} N/m, l0 = {res.l0:.4f} m, d = {res.d:.4f} m, "
            f"re-integration error {report.checks['reintegration']['value']:.2e}, "
            + ("checks passed" if report.passed else "failed: " + ", ".join(report.failed())))


def summary_dict(rep: QuadrupedReport, hildebrand: dict) -> dict:
    """The content of ``summary.json``."""
    from spacegaits_ocp.outputs import _clean, summary_head

    prob, ocp, res = rep.problem, rep.ocp, rep.result
    p0 = res.phases[0].p
    names = ocp.names
    s = ocp.settings
    design = {"k": res.k, "l0": res.l0, "d": res.d,
              "modes": {v: prob["design"][f"{v}_mode"] for v in ("k", "l0", "d")},
              "k_effective": float(p0[names.index("k")]), "c_effective": float(p0[names.index("c")]),
              "relative_stiffness_r": res.k * res.l0 / (ocp.params.total_mass * ocp.value("gravity"))}
    return _clean({
        **summary_head(prob, rep.success, rep.reason),
        "status": res.status,
        "costs": res.costs,
        "mean_abs_torque": res.mean_abs_torque,
        "design": design,
        "gait": {
            "sequence": list(res.sequence),
            "durations": res.durations,
            "stride_length": res.stride_length,
            "stride_time": res.stride_time,
            "speed": res.speed,
            "apex_height": res.apex_height,
            "speed_constrained": s.speed is not None,
            "apex_constrained": s.apex_height is not None,
            "initial_state": dict(zip(ocp.phases[0].state_names, res.phases[0].X[:, 0])),
        },
        "environment": {"body": ocp.body.name, "gravity": ocp.value("gravity"),
                        "slope_deg": float(np.degrees(ocp.value("incline"))),
                        "escape_velocity": ocp.body.escape_velocity, "escape_limit": s.escape_limit,
                        "soil": rep.setup.soil},
        "model_parameters": dict(zip(names, p0)),
        "transcription": {"method": "collocation", "scheme": ocp.scheme.scheme, "degree": ocp.scheme.degree,
                          "intervals_per_phase": _intervals(ocp),
                          "intervals_initial": prob["transcription"]["intervals"]},
        "solver": rep.solver,
        "checks": rep.checks.checks,
        "checks_per_phase": rep.checks.per_phase,
        "hildebrand": hildebrand,
        "history": rep.history,
        "starts": rep.starts,
    })


def solve_and_write(prob, out: Path, starts=None, workers=None, seed=None, plots: bool = True,
                    progress=None):
    """The quadruped back end of ``spacegaits solve``: solve, check, write the result files.

    ``workers`` is accepted for the common signature; the starts run in this process.
    Returns an :class:`~spacegaits_ocp.outputs.SolveOutcome`.
    """
    from spacegaits_ocp.outputs import SolveOutcome

    rep = solve_quadruped_problem(prob, starts=starts, seed=seed, progress=progress)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ocp, res = rep.ocp, rep.result
    table = trajectory_table(ocp, res)
    columns = trajectory_columns(ocp)
    write_trajectory(table, columns, out / "trajectory.csv")
    hild = hildebrand_of_stride(ocp, res)
    summary = summary_dict(rep, hild)
    summary["trajectory_columns"] = [{"name": n, "unit": u, "meaning": m} for n, u, m in columns]
    (out / "solution.json").write_text(json.dumps(solution_dict(prob, ocp, res, rep.success)) + "\n")
    files = ["summary.json", "trajectory.csv", "solution.json"]
    if plots:
        from spacegaits_ocp.plots.quadruped import write_quadruped_plots

        files += [p.name for p in write_quadruped_plots(table, summary, ocp.layout, out)]
    summary["files"] = files
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    costs = ", ".join(f"{k} = {v:.6g}" for k, v in summary["costs"].items())
    verdict = "success" if rep.success else f"FAILED ({rep.reason})"
    line = (f"{prob.name}: {verdict}; {costs}; k = {res.k:.1f} N/m, l0 = {res.l0:.3f} m, d = {res.d:.3f} m; "
            f"speed {res.speed:.3f} m/s; {hild.get('label')}; results in {out}/")
    return SolveOutcome(rep.success, summary, line)
