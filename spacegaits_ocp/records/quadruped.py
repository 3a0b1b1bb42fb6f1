"""Result directories of the quadruped: ``summary.json``, ``trajectory.csv``,
``solution.json`` (everything a forward simulator needs) and the plots.

By default a result directory keeps two figures (:data:`DEFAULT_PLOTS`):
``stride_snapshots.png`` (the stride at a glance: body and legs at evenly spaced instants) and
``footfall.png`` (the contact pattern over two strides with the Hildebrand duty factors and
phase relationship, i.e. which gait it is).  ``plots="all"`` adds ``com_and_body_angle.png``
and ``leg_forces.png`` (:mod:`spacegaits_ocp.plots.quadruped`).  A 3D stride
(``model = "quadruped_3d"``) has two figures (:data:`PLOTS_3D`, :mod:`spacegaits_ocp.plots.quadruped_3d`):
``stride_perspective.png`` (a perspective stick figure: body box, four legs, feet, ground) and
the four feet's ``footfall.png``.

The file ``solution.json`` (format ``spacegaits-quadruped-solution/1``)
-------------------------------------------------------------------------
A JSON object; arrays are nested lists, row-major (``X[i][k]`` is state i at
mesh point k).  Keys:

``format``          "spacegaits-quadruped-solution/1"
``problem``         problem name; ``problem_file`` its path (or null)
``model``           "quadruped_sagittal", "quadruped_coronal" or "quadruped_3d"
``success``         the solve's verdict (IPOPT and every check)
``costs``           {seed, J1, J2, J3} of the stride (absent in files written before
                    ``--guess``)
``parameters``      {name: value} of the model's parameter vector (the
                    ``SagittalParameters`` / ``CoronalParameters`` /
                    ``Quadruped3DParameters`` fields, SI
                    units; ``k`` and ``c`` are the values the dynamics used, i.e.
                    the series leg-soil equivalents when a soil is given; the
                    foot entries are those of phase 0)
``parameter_names`` the order of the parameter vector p
``design``          {"k" [N/m], "l0" [m], "d" [m]} (d is v in the coronal plane;
                    "k_leg" [N/m] the leg's own spring before any soil series)
``sequence``        phase names of one stride, e.g. ["rear_stance", "flight",
                    "front_stance", "flight"] (3D: ["LH_RH", "flight", "LF_RF",
                    "flight"]); the stride is cyclic
``durations``       [s] per phase; ``stride_time`` [s], ``stride_length`` [m]
                    (advance of the shift coordinate x over a stride; 0 in the
                    coronal plane), ``speed`` [m/s] (forward speed; coronal: the
                    out-of-plane speed used to normalise costs), ``apex_height``
                    [m] or null
``scheme``          {"name": "radau"|"legendre", "degree": int}
``phases``          one object per phase of the stride, in order:
                    ``name``, ``t_start`` [s] (in the stride), ``duration`` [s],
                    ``state_names`` (nx), ``input_names`` (nu = 2: hip torques
                    [N m]; 3D: nu = 8, a fore-aft and a sideways torque per leg),
                    ``stance_legs``, ``airborne_legs``,
                    ``mesh_times`` (N+1) and ``collocation_times`` (N d) [s,
                    phase-local], ``X`` (nx x N+1) states at the mesh points,
                    ``Xc`` (nx x N d) at the collocation points, ``U`` (nu x N)
                    torques, constant on mesh interval k = [mesh_times[k],
                    mesh_times[k+1]), ``p`` (np) the phase's parameter vector
                    (stance feet in place), ``event`` ("touchdown" | "liftoff")
                    and ``event_legs`` of the transition that ends the phase
``touchdown_angles`` {leg: absolute leg angle [rad] at its touchdown} (angle
                    from the downward slope normal, foot ahead positive; the
                    value just before the touchdown transition; 3D: [gamma,
                    delta], the fore-aft and sideways angles)
``liftoff_angles``   {leg: leg angle [rad] at lift-off (3D: [gamma, delta])}
``initial_state``   {"phase": name of phase 0, "x": its state at t = 0}

:func:`load_result` returns these as a :class:`QuadrupedResultRecord`; :func:`read_solution`
as a :class:`QuadrupedStart` that starts another solve of the same model and sequence
(``spacegaits solve PROBLEM --guess RESULT_DIR``).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.analysis.hildebrand import classify, tile_periodic
from spacegaits_ocp.analysis.monodromy import stride_multipliers
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_3d import Quadruped3DParameters
from spacegaits_ocp.models.quadruped_coronal import CoronalParameters
from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters
from spacegaits_ocp.records.common import (
    SCHEMA_VERSION,
    json_safe,
    plot_names,
    read_solution_json,
    read_summary,
    solve_extras,
    summary_head,
    write_json,
    write_search_plot,
)
from spacegaits_ocp.solve.backends.quadruped import MODEL_BUILDERS, model_of, quadruped_setup
from spacegaits_ocp.solve.result import SolveResult

SOLUTION_FORMAT = "spacegaits-quadruped-solution/1"
#: The figures a result directory keeps (``plots="default"``).
DEFAULT_PLOTS = ("stride_snapshots.png", "footfall.png")
#: Every figure of a quadruped result (``plots="all"``), in the order they are written.
ALL_PLOTS = ("stride_snapshots.png", "com_and_body_angle.png", "leg_forces.png", "footfall.png")
#: The figures of a 3D stride (default and all).
PLOTS_3D = ("stride_perspective.png", "footfall.png")
#: The parameter class of each model.
PARAMETER_CLASSES = {"quadruped_sagittal": SagittalParameters, "quadruped_coronal": CoronalParameters,
                     "quadruped_3d": Quadruped3DParameters}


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
        ``"quadruped_sagittal"``, ``"quadruped_coronal"`` or ``"quadruped_3d"``.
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
        {leg: angle [rad]} (3D: {leg: (2,) gamma, delta [rad]}).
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
        """The parameters as a ``SagittalParameters`` / ``CoronalParameters`` / ``Quadruped3DParameters``."""
        return PARAMETER_CLASSES[self.model].from_vector(self.parameter_vector())

    def virtual_leg_model(self):
        """The model's phases and transitions (:class:`~spacegaits_ocp.models.virtual_leg.VirtualLegModel`
        or :class:`~spacegaits_ocp.models.quadruped_3d.Quadruped3DModel`)."""
        return MODEL_BUILDERS[self.model]()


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
    return record_from_dict(data, file)


def _angle(value):
    """A stored leg angle: a float (planar) or a (2,) array (3D: gamma, delta) [rad]."""
    return float(value) if np.ndim(value) == 0 else np.array(value, float)


def record_from_dict(data: dict, file: Path) -> QuadrupedResultRecord:
    """A :class:`QuadrupedResultRecord` from a solution.json's content (``file``: where it was read)."""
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
        touchdown_angles={k: _angle(v) for k, v in data["touchdown_angles"].items()},
        liftoff_angles={k: _angle(v) for k, v in data["liftoff_angles"].items()},
        initial_state=init, path=file.parent)


@dataclass
class StoredStride:
    """What :meth:`~spacegaits_ocp.transcription.quadruped_gait.QuadrupedGaitOCP.guess_from_result`
    reads of a solved stride (the fields of a ``QuadrupedGaitResult`` that it uses), from a
    :class:`QuadrupedResultRecord`.

    Attributes
    ----------
    sequence : list of str
    durations : numpy.ndarray
        (n,) phase durations [s].
    k, l0, d : float
        The leg's own stiffness [N/m] (before any soil in series), rest length [m], CoM-to-hip
        distance [m] (v in the coronal plane).
    stride_length : float
        [m].
    phases : list of PhaseRecord
        Phase-local mesh and collocation times, X, Xc, U, p and duration of each phase.
    """

    sequence: list
    durations: np.ndarray
    k: float
    l0: float
    d: float
    stride_length: float
    phases: list


@dataclass
class QuadrupedStart:
    """A stored quadruped stride as a start of a compatible problem (same model and contact
    sequence): the quadruped back end's ``warm_guess`` reads :attr:`result`.

    Attributes
    ----------
    record : QuadrupedResultRecord
        The solution.json as read.
    result : StoredStride
    costs : dict
        The costs of the stored stride (from solution.json, else summary.json; empty when
        neither has them).
    """

    record: QuadrupedResultRecord
    result: StoredStride
    costs: dict = field(default_factory=dict)

    @property
    def problem(self) -> str:
        """Name of the problem it solved."""
        return self.record.problem

    @property
    def design(self) -> dict:
        """k [N/m] (the leg's), l0 [m], d [m]."""
        return {"k": self.result.k, "l0": self.result.l0, "d": self.result.d}

    @property
    def stiffness(self) -> float:
        return self.result.k


def read_solution(result_dir, problem, source: str = "read_solution()", key: str = "result_dir") -> QuadrupedStart:
    """The stride stored in a quadruped result directory, as a start of ``problem``.

    Parameters
    ----------
    result_dir : str or pathlib.Path
        Written by ``spacegaits solve`` for a quadruped problem.
    problem : Problem
        The problem to start from it: the same model and contact sequence (``gait.sequence``,
        as a name or a list); any mesh, cost, design or environment.
    source, key : str
        Named in the :class:`~spacegaits_ocp.errors.InputError` (``"command line"``, ``"--guess"``).

    Returns
    -------
    QuadrupedStart

    Raises
    ------
    InputError
        A missing or unreadable directory, a file of another format, model or sequence.
    """
    path = Path(result_dir)
    file = path / "solution.json"
    sequence = _problem_sequence(problem)
    allowed = (f"a result directory of a {problem.model!r} problem with the contact sequence {sequence} "
               f"(solution.json of format {SOLUTION_FORMAT!r})")
    data = read_solution_json(path, source, key, allowed)
    if data.get("format") != SOLUTION_FORMAT:
        raise InputError(source, key, str(path), f"{allowed}; {path} holds format {data.get('format')!r}"
                         + (f" (model {data['model']!r})" if data.get("model") else ""))
    if data.get("model") != problem.model:
        raise InputError(source, key, str(path), f"{allowed}; {path} holds model {data.get('model')!r}")
    if list(data.get("sequence") or []) != sequence:
        raise InputError(source, key, str(path), f"{allowed}; {path} holds the sequence {data.get('sequence')}")
    try:
        record = record_from_dict(data, file)
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(source, key, str(path), f"{allowed}; {file} is incomplete ({type(err).__name__}: {err})") \
            from None
    design = record.design
    stride = StoredStride(sequence=record.sequence, durations=record.durations, k=design.get("k_leg", design["k"]),
                          l0=design["l0"], d=design["d"], stride_length=record.stride_length, phases=record.phases)
    costs = data.get("costs")
    if costs is None and (path / "summary.json").is_file():
        costs = read_summary(path).get("costs")
    return QuadrupedStart(record=record, result=stride, costs={c: float(v) for c, v in (costs or {}).items()})


def _problem_sequence(problem) -> list[str]:
    """The validated contact sequence of a quadruped problem (phase names)."""
    settings = quadruped_setup(problem).settings
    return list(settings.sequence(model_of(problem), str(problem.path or "<problem>"), key="gait.sequence"))


def write_trajectory(table: dict, columns, path: Path) -> None:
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
    ones ``left`` and ``right``, the 3D ones LH, LF, RH, RF.
    """
    T = float(np.sum(res.durations))
    t = np.linspace(0.0, T, samples + 1)
    ends = np.cumsum(res.durations)
    j = np.minimum(np.searchsorted(ends, t, side="right"), len(ends) - 1)
    legs = tuple(ocp.model.legs)
    feet = legs if ocp.three_d else ("left", "right") if ocp.coronal else ("hind", "fore")
    contacts = {}
    for foot, leg in zip(feet, legs):
        contacts[foot] = np.array([1 if leg in ocp.phases[i].stance_legs else 0 for i in j])
    rec = tile_periodic(t, contacts, None, repeats=strides)
    out = classify(rec.t, rec.contacts).summary()
    out["legs"] = dict(zip(feet, legs))
    out["sampling"] = f"{samples} samples per stride, {strides} strides tiled"
    return out


# =========================================================================== solution.json
def solution_dict(prob, ocp, res, success: bool) -> dict:
    """The content of ``solution.json`` (module docstring)."""
    names = list(ocp.names)
    p0 = res.phases[0].p
    phases = []
    touchdown, liftoff = {}, {}
    for ph, v, tr in zip(ocp.phases, res.phases, ocp.transitions):
        xe = v.X[:, -1]
        out = ph.outputs(x=xe, xdot=np.zeros(ph.nx), u=v.U[:, -1], p=v.p)
        for leg in tr.legs:
            angle = np.array(out[f"leg_angle_{leg}"]).ravel()
            (touchdown if tr.event == "touchdown" else liftoff)[leg] = float(angle[0]) if angle.size == 1 else angle
        phases.append({
            "name": ph.name, "t_start": v.t_start, "duration": v.duration,
            "state_names": list(ph.state_names), "input_names": list(ph.input_names),
            "stance_legs": list(ph.stance_legs), "airborne_legs": list(ph.airborne_legs),
            "mesh_times": v.mesh_times, "collocation_times": v.collocation_times,
            "X": v.X, "Xc": v.Xc, "U": v.U, "p": v.p, "event": tr.event, "event_legs": list(tr.legs),
        })
    return json_safe({
        "format": SOLUTION_FORMAT,
        "schema_version": SCHEMA_VERSION,
        "problem": prob.name,
        "problem_file": str(prob.path) if prob.path else None,
        "model": prob.model,
        "success": success,
        "costs": res.costs,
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




def stability_summary(ocp, res) -> dict:
    """``summary.json["stability"]``: the multipliers of the stride played open loop, from the
    variational equations of the collocated stride
    (:func:`~spacegaits_ocp.analysis.monodromy.stride_multipliers`)."""
    return stride_multipliers(ocp.model, ocp.scheme, ocp.phases, ocp.transitions, res.phases).to_dict()


def summary_dict(rep: SolveResult, hildebrand: dict) -> dict:
    """The content of ``summary.json``."""
    prob, sol = rep.problem, rep.solution
    ocp, res = sol.ocp, sol.result
    p0 = res.phases[0].p
    names = ocp.names
    s = ocp.settings
    design = {"k": res.k, "l0": res.l0, "d": res.d,
              "modes": {v: prob["design"][f"{v}_mode"] for v in ("k", "l0", "d")},
              "k_effective": float(p0[names.index("k")]), "c_effective": float(p0[names.index("c")]),
              "relative_stiffness_r": (0.5 * len(ocp.model.legs) * res.k) * res.l0
              / (ocp.params.total_mass * ocp.value("gravity"))}
    if ocp.three_d:  # r of the planar VLeg (a pair of legs, 2 k); the body's half width w [m]
        design["half_width"] = float(p0[names.index(ocp.role("half_width"))])
    solver = {**sol.solver.to_dict(), "seed": prob["solver"]["seed"], "max_constraint_violation": res.max_violation}
    return json_safe({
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
                        "soil": ocp.setup.soil},
        "model_parameters": dict(zip(names, p0)),
        "transcription": {"method": "collocation", "scheme": ocp.scheme.scheme, "degree": ocp.scheme.degree,
                          "intervals_per_phase": sol.mesh_size,
                          "intervals_initial": prob["transcription"]["intervals"]},
        "solver": solver,
        "checks": rep.checks.to_dict(),
        "checks_per_phase": rep.checks.details.get("checks_per_phase", []),
        "margins": {"achieved": rep.checks.details.get("margins"),
                    "requested": {f"gait.{k}": prob["gait"][k] for k in
                                  ("mu_margin", "normal_force_min", "normal_force_edge", "clearance_height")}
                    | {"actuators.use_max": prob["actuators"]["use_max"]}},
        "hildebrand": hildebrand,
        "stability": stability_summary(ocp, res),
        "history": rep.history,
        "starts": rep.starts,
        **solve_extras(rep),
    })


def write_results(rep: SolveResult, out: Path, plots: bool | str = True) -> dict:
    """summary.json, trajectory.csv, solution.json and the plots of a quadruped solve (``plots``:
    :data:`~spacegaits_ocp.records.common.PLOTS`; the default figures are :data:`DEFAULT_PLOTS`);
    returns the summary."""
    sol = rep.solution
    ocp, res = sol.ocp, sol.result
    names = plot_names(plots, PLOTS_3D, PLOTS_3D) if ocp.three_d else plot_names(plots, DEFAULT_PLOTS, ALL_PLOTS)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = sol.sample()
    columns = sol.columns()
    write_trajectory(table, columns, out / "trajectory.csv")
    hild = hildebrand_of_stride(ocp, res)
    summary = summary_dict(rep, hild)
    summary["trajectory_columns"] = [{"name": n, "unit": u, "meaning": m} for n, u, m in columns]
    write_json(out / "solution.json", solution_dict(rep.problem, ocp, res, rep.success), indent=None)
    files = ["summary.json", "trajectory.csv", "solution.json"]
    if names and ocp.three_d:
        # matplotlib is imported only when plots are written
        from spacegaits_ocp.plots.quadruped_3d import write_quadruped_3d_plots

        files += [p.name for p in write_quadruped_3d_plots(table, summary, out, names)]
        files += write_search_plot(rep, out)
    elif names:
        from spacegaits_ocp.plots.quadruped import write_quadruped_plots

        files += [p.name for p in write_quadruped_plots(table, summary, ocp.layout, out, names)]
        files += write_search_plot(rep, out)
    summary["files"] = files
    write_json(out / "summary.json", summary)
    return summary
