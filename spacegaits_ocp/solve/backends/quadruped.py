"""Back end of the quadruped models (``model = "quadruped_sagittal"`` / ``"quadruped_coronal"``
(virtual legs) / ``"quadruped_3d"``, ``transcription.method = "collocation"``).

:func:`quadruped_setup` turns a problem file into the transcription's settings and model
parameters; the NLP is :class:`~spacegaits_ocp.transcription.quadruped.nlp.QuadrupedGaitOCP`
over the file's contact sequence; the guesses are its SLIP-like default and seeded
variations; the checks are :func:`~spacegaits_ocp.solve.checks.quadruped.check_stride`; while
the re-integration error exceeds ``checks.state_tolerance`` the failing phases' worst
intervals are split (:func:`~spacegaits_ocp.transcription.mesh.refine`, up to
``checks.max_intervals`` per phase).  The solution is a :class:`QuadrupedSolution`
(``sample()`` gives the trajectory table of ``trajectory.csv``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from spacegaits_ocp.bodies import get_body
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.contact import Soil, linearise_ground
from spacegaits_ocp.models.quadruped_3d import Quadruped3DParameters, quadruped_3d_model
from spacegaits_ocp.models.quadruped_coronal import CoronalParameters, coronal_model
from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters, sagittal_model
from spacegaits_ocp.solve.backends.base import Backend
from spacegaits_ocp.solve.checks.quadruped import check_stride, phase_rhs
from spacegaits_ocp.transcription.mesh import refine
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP
from spacegaits_ocp.transcription.quadruped.sagittal_start import sagittal_sequence, start_from_sagittal
from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings, mirrored_halves

#: Named soils of ``environment.soil`` (``custom`` reads the ``[soil]`` table).  ``seed_demo``:
#: the seed's impact demonstration (Fig. 9: K = 30000, B = 1.5 * 0.5 * K, Hertzian n = 3/2).
NAMED_SOILS = {"seed_demo": {"K": 30000.0, "B": 0.75 * 30000.0, "n": 1.5}}
#: The model of each quadruped problem-file model (phases built on first use).
MODEL_BUILDERS = {"quadruped_sagittal": sagittal_model, "quadruped_coronal": coronal_model,
                  "quadruped_3d": quadruped_3d_model}
#: The transcription's name of each problem-file model (``QuadrupedGaitSettings.model``).
SETTINGS_MODELS = {"quadruped_sagittal": "sagittal", "quadruped_coronal": "coronal", "quadruped_3d": "3d"}


def model_of(prob):
    """The phases and transitions of a quadruped problem's model."""
    return MODEL_BUILDERS[prob.model]()


@dataclass
class QuadrupedSetup:
    """A problem file turned into the transcription's inputs.

    Attributes
    ----------
    settings : QuadrupedGaitSettings
    params : SagittalParameters, CoronalParameters or Quadruped3DParameters
        Constants (k, l0, d as fixed or as the file's values).
    soil : dict or None
        ``K``, ``B``, ``n`` of the soil and its linearisation ``k_ground`` [N/m],
        ``c_ground`` [N s/m], ``depth`` [m] under one leg's share of the weight (half in the
        planes, a quarter in 3D); None on rigid ground.
    """

    settings: object
    params: object
    soil: dict | None = None


def quadruped_setup(prob) -> QuadrupedSetup:
    """The :class:`QuadrupedGaitSettings` and parameters of a quadruped problem file."""
    source = str(prob.path or "<problem>")
    coronal = prob.model == "quadruped_coronal"
    rb, ds, gt, env, act = prob["robot"], prob["design"], prob["gait"], prob["environment"], prob["actuators"]
    tr, sv = prob["transcription"], prob["solver"]
    body = get_body(env["body"], source=source, key="environment.body")
    g = prob.gravity
    common = dict(m=rb["body_mass"], m_l=rb["leg_mass"], l_l=rb["leg_com"], k=ds["k"], c=rb["damping"],
                  g=g, mu=rb["friction"])
    try:
        if prob.model == "quadruped_3d":
            params = Quadruped3DParameters(I_roll=rb["roll_inertia"], I_pitch=rb["pitch_inertia"],
                                           I_yaw=rb["yaw_inertia"], I_l=rb["leg_inertia"], l0=ds["l0"], d=ds["d"],
                                           w=rb["half_width"], phi=math.radians(env["slope"]), **common)
        elif coronal:
            params = CoronalParameters(I_x=rb["body_inertia"], I_lx=rb["leg_inertia"], l0_left=ds["l0"],
                                       l0_right=ds["l0"], v=ds["d"], omega=math.radians(env["slope"]), **common)
        else:
            params = SagittalParameters(I=rb["body_inertia"], I_l=rb["leg_inertia"], l0_rear=ds["l0"],
                                        l0_front=ds["l0"], d=ds["d"], phi=math.radians(env["slope"]), **common)
    except InputError as err:
        raise InputError(source, err.key, err.value, err.allowed) from None
    model = model_of(prob)
    soil = None
    if env["soil"] != "rigid":
        data = NAMED_SOILS[env["soil"]] if env["soil"] in NAMED_SOILS else dict(prob["soil"])
        ground = Soil(K=data["K"], B=data["B"], n=data["n"])
        lin = linearise_ground(ground, params.total_mass * g / len(model.legs))
        soil = dict(name=env["soil"], K=ground.K, B=ground.B, n=ground.n, k_ground=lin.k, c_ground=lin.c,
                    depth=lin.depth)
    intervals = tr["intervals"]
    if tr["flight_intervals"] is not None:
        intervals = {n: (tr["flight_intervals"] if n == "flight" else tr["intervals"]) for n in model.phase_names}
    modes = {v: ds[f"{v}_mode"] for v in ("k", "l0", "d")}
    all_fixed = all(m == "fixed" for m in modes.values())
    settings = QuadrupedGaitSettings(
        phases=gt["sequence"] if isinstance(gt["sequence"], str) else tuple(gt["sequence"]),
        model=SETTINGS_MODELS[prob.model],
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
        clearance=gt["clearance"], clearance_height=gt["clearance_height"], mu_margin=gt["mu_margin"],
        normal_force_min=gt["normal_force_min"], normal_force_edge=gt["normal_force_edge"], use_max=act["use_max"],
        symmetric=gt["symmetric"], intervals=intervals, scheme=tr["scheme"], degree=tr["degree"],
        duration_bounds=(gt["duration_min"], gt["duration_max"]),
        ipopt={"max_iter": sv["max_iter"], "tol": sv["tol"]},
        # solver.compile ("auto" / "never") as for the biped, once the quadruped schema has the key
        compile=sv["compile"],
    )
    seq = settings.sequence(model, source, key="gait.sequence")
    if gt["symmetric"]:
        mirrored_halves(model, seq, source, key="gait.symmetric")
    if gt.get("guess") == "sagittal":  # a 3D file's key
        sagittal_sequence(seq, source, key="gait.sequence")
    return QuadrupedSetup(settings=settings, params=params, soil=soil)


@dataclass
class QuadrupedSolution:
    """A solved quadruped stride.

    Attributes
    ----------
    ocp : QuadrupedGaitOCP
        The NLP it solves (layout, phases, model parameters).
    result : QuadrupedGaitResult
        The stride's numbers (durations, design, costs, per-phase trajectories).
    solver : SolverInfo
    """

    ocp: object
    result: object
    solver: object

    @property
    def cost(self) -> str:
        return self.result.cost_name

    @property
    def costs(self) -> dict:
        return self.result.costs

    @property
    def design(self) -> dict:
        """k [N/m], l0 [m], d [m] (d is v in the coronal plane)."""
        return {"k": self.result.k, "l0": self.result.l0, "d": self.result.d}

    @property
    def stiffness(self) -> float:
        return self.result.k

    @property
    def mesh_size(self) -> list[int]:
        """Mesh intervals of each phase of the stride."""
        return [len(st.fractions) for st in self.ocp.ocp.setups]

    def columns(self) -> list[tuple[str, str, str]]:
        """(name, unit, meaning) of the columns of :meth:`sample` (and trajectory.csv)."""
        return trajectory_columns(self.ocp.model)

    def sample(self, t=None) -> dict[str, np.ndarray]:
        """The trajectory table: at every mesh and collocation point of every phase (t None) or
        at stride times t [s] (states from each phase's collocation polynomials).

        At a mesh point shared by two intervals the later interval's torque is used; the
        phase end uses the last interval's.  xdot (for the ground reaction forces) comes from
        the model's dynamics (:func:`~spacegaits_ocp.solve.checks.quadruped.phase_rhs`).
        """
        return trajectory_table(self.ocp, self.result, t)


# ------------------------------------------------------------------ trajectory table
@dataclass(frozen=True)
class TableLayout:
    """Names of the trajectory table's coordinates (planar: the model's ``PlaneLayout``; 3D: x, y,
    z, roll, pitch, yaw).

    Attributes
    ----------
    body : tuple of str
        Body coordinates, in state order (their rates are ``<name>_dot``).
    axes : tuple of str
        Names of the components of positions and forces (planar: along and normal to the ground
        line; 3D: x, y, z).
    leg_angles : tuple of str
        Prefixes of a leg's angle components (planar ``gamma`` or ``delta``; 3D ``gamma``
        (fore-aft) and ``delta`` (sideways)).
    legs : tuple of str
    inputs : dict
        {leg: names of its hip torques} (planar ``tau_<leg>``; 3D ``tau_<leg>_fa``, ``tau_<leg>_side``).
    axis_meanings : tuple of str
        What each of ``axes`` is, for the column descriptions.
    hip_power : str
        The hip power's formula, for the column descriptions.
    """

    body: tuple[str, ...]
    axes: tuple[str, ...]
    leg_angles: tuple[str, ...]
    legs: tuple[str, ...]
    inputs: dict
    axis_meanings: tuple[str, ...]
    hip_power: str


def table_layout(model) -> TableLayout:
    """The :class:`TableLayout` of a quadruped model (``ocp.model``)."""
    first = model.phase(model.phase_names[0])
    names = first.input_names
    inputs = {leg: tuple(n for n, owner in zip(names, model.input_legs()) if owner == leg) for leg in model.legs}
    lay = getattr(model, "layout", None)
    if lay is None:  # 3D
        return TableLayout(body=tuple(first.state_names[:model.body_coordinates]), axes=("x", "y", "z"),
                           leg_angles=("gamma", "delta"), legs=tuple(model.legs), inputs=inputs,
                           axis_meanings=("along the ground, forward", "across, to the left", "normal"),
                           hip_power="tau_fa dalpha/dt + tau_side dbeta/dt (hip joint angles alpha, beta)")
    return TableLayout(body=(lay.horizontal, lay.vertical, lay.angle), axes=(lay.horizontal, lay.vertical),
                       leg_angles=(lay.leg_angle,), legs=tuple(lay.legs), inputs=inputs,
                       axis_meanings=("along the ground", "normal"),
                       hip_power=f"tau (d{lay.leg_angle}/dt - d{lay.angle}/dt)")


def _body_meanings(model) -> list[str]:
    lay = getattr(model, "layout", None)
    if lay is None:
        return ["body CoM along the ground line, forward", "body CoM across, to the robot's left",
                "body CoM normal to the ground", "body roll, left side up positive",
                "body pitch, nose up positive", "body yaw, nose to the left positive"]
    coronal = lay.model == "coronal"
    return [f"body CoM along the ground line{' (lateral)' if coronal else ''}", "body CoM normal to the ground line",
            f"body {'roll' if coronal else 'pitch'}, counter-clockwise positive"]


def trajectory_columns(model) -> list[tuple[str, str, str]]:
    """(name, unit, meaning) of the columns of ``trajectory.csv`` for a quadruped model
    (``ocp.model``: sagittal, coronal or 3D)."""
    tl = table_layout(model)
    unit = {n: ("rad" if model.coordinate_role(n) == "angle" else "m") for n in tl.body}
    cols = [("t", "s", "time in the stride"),
            ("phase", "-", "contact phase (" + ", ".join(model.phase_names) + ")")]
    cols += [(n, unit[n], m) for n, m in zip(tl.body, _body_meanings(model))]
    cols += [(f"{n}_dot", unit[n] + "/s", f"rate of {n}") for n in tl.body]
    first = tl.axes[0]
    for leg in tl.legs:
        for g in tl.leg_angles:
            kind = {"gamma": "fore-aft ", "delta": "sideways "}[g] if len(tl.leg_angles) > 1 else ""
            cols += [(f"{g}_{leg}", "rad", (f"{leg} leg {kind}angle from the downward normal (state in flight, "
                      "from the geometry in stance)")),
                     (f"{g}_{leg}_dot", "rad/s", f"rate of {g}_{leg}")]
        cols += [
            (f"contact_{leg}", "-", f"1 when the {leg} foot is on the ground"),
            (f"leg_length_{leg}", "m", f"{leg} leg length (l0 in flight)"),
            (f"leg_length_rate_{leg}", "m/s", f"rate of leg_length_{leg}"),
        ]
        several = len(tl.inputs[leg]) > 1
        cols += [(n, "N m", f"{leg} hip torque on the leg" + (f" ({n.rsplit('_', 1)[1]})" if several else ""))
                 for n in tl.inputs[leg]]
        cols += [(f"leg_force_{leg}", "N", f"{leg} axial leg force k (l0 - l) - c ldot (0 in flight)")]
        cols += [(f"grf_{leg}_{a}", "N", f"ground reaction force on the {leg} foot, {m}")
                 for a, m in zip(tl.axes, tl.axis_meanings)]
        cols += [(f"foot_{leg}_{a}", "m", f"{leg} foot position" if a == first else "") for a in tl.axes]
        cols += [(f"hip_{leg}_{a}", "m", f"{leg} hip position" if a == first else "") for a in tl.axes]
        cols += [(f"hip_power_{leg}", "W", f"{leg} hip power {tl.hip_power}")]
    cols += [(f"com_{a}", "m", "system CoM (body and legs)" if a == first else "") for a in tl.axes]
    return cols


def _leg_angle_rates(ph) -> ca.Function:
    """``rates(x, xdot, u, p)``: each leg's angle rates, the model's ``leg_angle_rate_<leg>`` output
    or (where the model has none) the time derivative of ``leg_angle_<leg>`` along xdot."""
    x, xdot = ca.SX.sym("x", ph.nx), ca.SX.sym("xdot", ph.nx)
    u, p = ca.SX.sym("u", ph.nu), ca.SX.sym("p", ph.np)
    out = ph.outputs(x=x, xdot=xdot, u=u, p=p)
    legs = list(ph.stance_legs) + list(ph.airborne_legs)
    rates = [out[f"leg_angle_rate_{leg}"] if f"leg_angle_rate_{leg}" in ph.outputs.name_out()
             else ca.jtimes(out[f"leg_angle_{leg}"], x, xdot) for leg in legs]
    return ca.Function(f"{ph.name}_leg_angle_rates", [x, xdot, u, p], rates, ["x", "xdot", "u", "p"],
                       [f"rate_{leg}" for leg in legs])


def trajectory_table(ocp, res, t=None) -> dict[str, np.ndarray]:
    """:meth:`QuadrupedSolution.sample` of the stride ``res`` of ``ocp``."""
    tl = table_layout(ocp.model)
    names = [c for c, _, _ in trajectory_columns(ocp.model)]
    rows: dict[str, list] = {n: [] for n in names}
    massless = ocp.massless_legs
    ends = np.cumsum([val.duration for val in res.phases])
    where = None if t is None else np.minimum(np.searchsorted(ends, np.asarray(t, float), side="right"),
                                              len(ends) - 1)
    for j, (ph, val) in enumerate(zip(ocp.phases, res.phases)):
        rhs = phase_rhs(ph, massless, ocp.model.body_coordinates)
        if t is None:
            t_loc = np.r_[val.mesh_times, val.collocation_times]
            X = np.hstack([val.X, val.Xc])
            order = np.argsort(t_loc, kind="stable")
            t_loc, X = t_loc[order], X[:, order]
            keep = np.r_[True, np.diff(t_loc) > 1e-12]
            t_loc, X = t_loc[keep], X[:, keep]
        else:
            t_loc = np.clip(np.asarray(t, float)[where == j] - val.t_start, 0.0, val.duration)
            if t_loc.size == 0:
                continue
            X = ocp.scheme.interpolate(val.mesh_times, val.X, val.Xc, t_loc)
        N = val.U.shape[1]
        k = np.clip(np.searchsorted(val.mesh_times, t_loc + 1e-12, side="right") - 1, 0, N - 1)
        U = val.U[:, k]
        n = t_loc.size
        P = np.tile(val.p[:, None], n)
        xdot = np.array(rhs.map(n)(X, U, P))
        out = {key: np.array(o) for key, o in ph.outputs.map(n)(x=X, xdot=xdot, u=U, p=P).items()}
        rates = {key: np.array(o) for key, o in _leg_angle_rates(ph).map(n)(x=X, xdot=xdot, u=U, p=P).items()}
        rows["t"] += list(val.t_start + t_loc)
        rows["phase"] += [ph.name] * n
        sn = list(ph.state_names)
        for c in tl.body:
            rows[c] += list(X[sn.index(c)])
            rows[f"{c}_dot"] += list(X[sn.index(f"{c}_dot")])
        inputs = list(ph.input_names)
        for leg in tl.legs:
            for i, g in enumerate(tl.leg_angles):
                rows[f"{g}_{leg}"] += list(out[f"leg_angle_{leg}"][i])
                rows[f"{g}_{leg}_dot"] += list(rates[f"rate_{leg}"][i])
            rows[f"contact_{leg}"] += list(out[f"contact_{leg}"].ravel().astype(int))
            rows[f"leg_length_{leg}"] += list(out[f"leg_length_{leg}"].ravel())
            rows[f"leg_length_rate_{leg}"] += list(out[f"leg_length_rate_{leg}"].ravel())
            for name in tl.inputs[leg]:
                rows[name] += list(U[inputs.index(name)])
            rows[f"leg_force_{leg}"] += list(out[f"leg_force_{leg}"].ravel())
            for i, a in enumerate(tl.axes):
                rows[f"grf_{leg}_{a}"] += list(out[f"grf_{leg}"][i])
                rows[f"foot_{leg}_{a}"] += list(out[f"foot_{leg}"][i])
                rows[f"hip_{leg}_{a}"] += list(out[f"hip_{leg}"][i])
            rows[f"hip_power_{leg}"] += list(out[f"hip_power_{leg}"].ravel())
        for i, a in enumerate(tl.axes):
            rows[f"com_{a}"] += list(out["com"][i])
    return {k: np.array(vv) for k, vv in rows.items()}


class Quadruped(Backend):
    """The quadruped's periodic stride over a contact sequence."""

    name = "quadruped"

    def validate(self, problem) -> None:
        quadruped_setup(problem)

    def build(self, problem, mesh=None, cost=None) -> QuadrupedGaitOCP:
        if cost not in (None, problem.cost):
            raise ValueError("the quadruped back end solves the problem's own cost")
        setup = quadruped_setup(problem)
        settings = setup.settings if mesh is None else dataclasses.replace(setup.settings, fractions=mesh)
        ocp = QuadrupedGaitOCP(settings, setup.params, source=str(problem.path or "<problem>"))
        ocp.problem, ocp.cost, ocp.setup = problem, problem.cost, setup
        return ocp

    def search_mesh(self, problem):
        n = problem["search"]["intervals"]
        if not n:
            return None
        phases = quadruped_setup(problem).settings.sequence(model_of(problem))
        return {j: np.full(n, 1.0 / n) for j in range(len(phases))}

    def mesh_size(self, ocp) -> list[int]:
        return [len(st.fractions) for st in ocp.ocp.setups]

    def ipopt_options(self, ocp, warm):
        """The NLP's options; a 3D file started from its sagittal equivalent (``gait.guess =
        "sagittal"``) gets the warm-start options for its first guess too: that guess is a
        solution, which a default initial barrier would first pull away from."""
        return ocp.ipopt_options(warm=warm or ocp.problem["gait"].get("guess") == "sagittal")

    def expand(self, ocp) -> bool:
        return False

    def guess_of_shape(self, ocp, shape):
        return ocp.guess(shape)

    def cold_guesses(self, ocp, starts: int, seed: int) -> list[np.ndarray]:
        """The base class's guesses; with ``gait.guess = "sagittal"`` (3D) the first is the mapped
        optimum of the sagittal equivalent (:func:`start_from_sagittal`)."""
        out = super().cold_guesses(ocp, starts, seed)
        if out and ocp.problem["gait"].get("guess") == "sagittal":
            out[0] = start_from_sagittal(ocp)[0]
        return out

    def warm_guess(self, ocp, solution):
        return ocp.guess_from_result(solution.result)

    def extract(self, ocp, res, info):
        return QuadrupedSolution(ocp=ocp, result=ocp.result(res), solver=info)

    def check(self, problem, solution):
        chk = problem["checks"]
        tol = {k: chk[k] for k in ("state_tolerance", "energy_tolerance", "force_tolerance")}
        return check_stride(solution.ocp, solution.result, tol)

    def needs_refinement(self, problem, report) -> bool:
        return not report.checks["reintegration"].passed

    def refine(self, problem, solution, report):
        """Split the intervals of the phases whose re-integration error is too large."""
        chk = problem["checks"]
        setups = solution.ocp.ocp.setups
        fractions = {}
        for j, (pp, loc) in enumerate(zip(report.refinement["per_phase"], report.refinement["local_error"])):
            fr = np.asarray(setups[j].fractions, float)
            if pp["reintegration_error"] > chk["state_tolerance"]:
                new = refine(fr, loc, np.zeros(len(fr)), solution.ocp.scheme.degree, chk["state_tolerance"], np.inf,
                             chk["max_intervals"], global_error=pp["reintegration_error"])
                fr = fr if new is None else new
            fractions[j] = fr
        if all(len(fractions[j]) == len(setups[j].fractions) for j in fractions):
            return None
        return fractions

    def point_details(self, solution) -> dict:
        """Mean |tau| of each leg over the stride [N m] (the seed cost is the square of their sum),
        the stride time [s] and the speed [m/s]."""
        r = solution.result
        legs = solution.ocp.layout.legs
        total = {leg: 0.0 for leg in legs}
        for v in r.phases:
            h = np.diff(v.mesh_times)
            for i, leg in enumerate(legs):
                total[leg] += float(np.sum(h * np.abs(v.U[i])))
        return {"mean_abs_torque": {leg: total[leg] / r.stride_time for leg in legs},
                "stride_time": r.stride_time, "speed": r.speed}

    def describe(self, solution, report):
        r = solution.result
        return (f"intervals {solution.mesh_size}: {r.status}, {r.cost_name} = {r.cost:.6g}, k = {r.k:.1f} N/m, "
                f"l0 = {r.l0:.4f} m, d = {r.d:.4f} m, re-integration error "
                f"{report.checks['reintegration'].value:.2e}, "
                + ("checks passed" if report.passed else "failed: " + ", ".join(report.failed())))

    def history_entry(self, solution, res, report):
        entry = super().history_entry(solution, res, report)
        entry["intervals_per_phase"] = entry.pop("mesh")
        return entry
