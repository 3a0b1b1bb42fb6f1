"""Result directories of the biped (free collocation and HZD): ``summary.json``,
``trajectory.csv``, ``solution.json`` (what a warm start needs) and the plots.

By default a result directory keeps two figures (:data:`DEFAULT_PLOTS`): ``stick_figure.png``
(the step at a glance: poses, CoM, hip and swing-foot paths) and ``leg_forces.png`` (the
seed's Fig. 4: motor, spring and total axial force of each leg, i.e. what the spring takes
over from the motor, the question the stiffness design answers).  ``plots="all"`` adds
``joints.png``, ``com.png`` and ``grf.png`` (:mod:`spacegaits_ocp.plots.biped`).

The file ``solution.json`` (format ``spacegaits-biped-solution/1``)
-------------------------------------------------------------------
A JSON object; arrays are nested lists, row-major (``X[i][k]`` is state i at mesh point k).
It holds what :meth:`~spacegaits_ocp.transcription.biped_gait.BipedGaitOCP.guess_from_solution`
(and the HZD back end's ``warm_guess``) needs to start another solve from this step
(``spacegaits solve PROBLEM --guess RESULT_DIR``, :func:`read_solution`).  Keys:

``format``          "spacegaits-biped-solution/1"
``schema_version``  :data:`~spacegaits_ocp.records.common.SCHEMA_VERSION`
``problem``         problem name; ``problem_file`` its path (or null)
``model``           "biped"
``method``          ``transcription.method``: "collocation" or "hzd"
``cost``            the minimised cost; ``costs`` {J1, J2, J3} of the step
``success``         the solve's verdict (IPOPT and every check)
``solver``          {"status": IPOPT's status, "iterations": of all the solves}
``design``          {"k" [N/m]}
``step_time``       T [s]; ``stiffness`` k [N/m] (the same as ``design.k``)
``scheme``          {"name", "degree"}: the collocation scheme of ``X`` / ``Xc``
                    ("radau" | "legendre", d); HZD: {"chebyshev-lobatto", n}, the
                    quadrature along theta (``X`` are then samples, see below)
``fractions``       (N) mesh-interval lengths / T
``state_names``     (10) q1..q5, dq1..dq5 [rad, m, rad/s, m/s]; ``input_names`` (4)
``X``               (10 x N+1) states at the mesh points t_k = T sum(fractions[:k])
``Xc``              (10 x N d) states at the collocation points (HZD: empty, 10 x 0)
``U``               (4 x N) inputs [N m, N m, N, N], constant on each interval
``impulse``         (2) ground impulse on the new stance foot at impact [N s]
``dqe_plus``        (7) extended velocity just after impact (before relabelling)
``hzd``             HZD results only: ``bezier_degree`` M, ``quadrature_intervals`` n,
                    ``blocks`` {name: value} the NLP's decision vector by block name
                    (``theta_minus``, ``k``, ``bezier.free``, ``zd.theta_dot``, ...), and
                    ``theta_plus``, ``theta_minus`` [rad], ``coefficients`` (4 x M+1)

For an HZD result ``X`` and ``U`` are the integrated zero dynamics sampled on a uniform mesh
of ``fractions``; read back they are interpolated linearly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from spacegaits_ocp.analysis.gait_metrics import biped_metrics
from spacegaits_ocp.analysis.hildebrand import classify
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.records.common import (
    SCHEMA_VERSION,
    json_safe,
    plot_names,
    read_solution_json,
    solve_extras,
    summary_head,
    write_json,
    write_search_plot,
)
from spacegaits_ocp.solve.backends import backend_for
from spacegaits_ocp.solve.result import SolveResult
from spacegaits_ocp.transcription.biped_common import robot_parameters
from spacegaits_ocp.transcription.collocation import CollocationScheme
from spacegaits_ocp.transcription.solution import Solution, SolverInfo

SOLUTION_FORMAT = "spacegaits-biped-solution/1"

#: The figures a result directory keeps (``plots="default"``).
DEFAULT_PLOTS = ("stick_figure.png", "leg_forces.png")
#: Every figure of a biped result (``plots="all"``), in the order they are written.
ALL_PLOTS = ("stick_figure.png", "joints.png", "leg_forces.png", "com.png", "grf.png")

#: Columns of trajectory.csv, in order, with units (docs/results.md).
TRAJECTORY_COLUMNS = [
    ("t", "s", "time from just after an impact"),
    ("phase", "-", "contact phase (single_support)"),
    *[(f"q{i}", "rad" if i in (1, 2, 5) else "m", d) for i, d in zip(range(1, 6), [
        "stance-leg angle relative to the torso", "swing-leg angle relative to the torso",
        "stance-leg deflection l_st - l0", "swing-leg deflection l_sw - l0",
        "stance-leg absolute angle theta"])],
    *[(f"dq{i}", "rad/s" if i in (1, 2, 5) else "m/s", f"rate of q{i}") for i in range(1, 6)],
    ("u1", "N m", "hip torque torso <-> stance leg"),
    ("u2", "N m", "hip torque torso <-> swing leg"),
    ("u3", "N", "stance-leg motor force"),
    ("u4", "N", "swing-leg motor force"),
    ("spring_stance", "N", "stance-leg spring force -k q3 (positive extends the leg)"),
    ("spring_swing", "N", "swing-leg spring force -k q4"),
    ("leg_force_stance", "N", "total stance-leg axial force u3 - k q3"),
    ("leg_force_swing", "N", "total swing-leg axial force u4 - k q4"),
    ("grf_x", "N", "ground reaction force on the stance foot, horizontal"),
    ("grf_y", "N", "ground reaction force on the stance foot, vertical"),
    ("swing_foot_x", "m", "swing foot position (stance foot at the origin)"),
    ("swing_foot_y", "m", ""),
    ("hip_x", "m", "hip position"),
    ("hip_y", "m", ""),
    ("torso_x", "m", "torso mass position"),
    ("torso_y", "m", ""),
    ("com_x", "m", "centre of mass"),
    ("com_y", "m", ""),
    *[(f"power{i}", "W", f"actuator power u{i} dq{i}") for i in range(1, 5)],
]


def trajectory_times(sol: Solution, per_interval: int = 6) -> np.ndarray:
    """Sample times of trajectory.csv: every mesh and collocation point and a uniform
    subdivision of each interval, from 0 to T."""
    edges = sol.mesh_times
    parts = [np.linspace(edges[k], edges[k + 1], per_interval, endpoint=False) for k in range(sol.N)]
    t = np.sort(np.concatenate(parts + [sol.collocation_times, [edges[-1]]]))
    # np.unique's values without its import of numpy.ma (about 10 ms, its first use in a process)
    return t[np.r_[True, t[1:] != t[:-1]]]


def write_trajectory(sol: Solution, path: Path) -> dict[str, np.ndarray]:
    """Write trajectory.csv; returns the table."""
    table = sol.sample(trajectory_times(sol))
    names = [c for c, _, _ in TRAJECTORY_COLUMNS]
    n = table["t"].size
    table["phase"] = np.array([sol.model.stance.name] * n)
    # csv's excel dialect as csv.writer writes it (every name and the phase are plain words that
    # need no quoting), one format per row: about a third of the time of a writer call per row
    row = ",".join("%s" if c == "phase" else "%.10g" for c in names) + "\r\n"
    columns = [table[c].tolist() for c in names]
    with open(path, "w", newline="") as fh:
        fh.write(",".join(names) + "\r\n")
        fh.write("".join(row % values for values in zip(*columns)))
    return table


def hildebrand_of_biped(sol: Solution, steps: int = 8) -> dict:
    """Hildebrand duty factors and phase relationship of the periodic walk (legs
    alternate each step; the CoM height repeats every step, so all of it is steady)."""
    T = sol.step_time
    t = np.linspace(0.0, steps * T, steps * 200 + 1)
    step = np.minimum((t // T).astype(int), steps - 1)
    left = (step % 2 == 0).astype(int)
    right = 1 - left
    out = classify(t, {"left": left, "right": right}).summary()
    # The classifier names left/right alternation of a quadruped side pair a pace; for a
    # biped the same footfall pattern is a walk with instantaneous double support.
    out["gait"] = "walk" if out["gait"] == "pace" else out["gait"]
    out["label"] = "biped walk (legs alternate, instantaneous double support)"
    return out


def summary_dict(report: SolveResult) -> dict:
    sol = report.solution
    pr = report.problem
    metrics = biped_metrics(sol)
    return json_safe({
        **summary_head(pr, report.success, report.reason),
        "status": sol.solver.status,
        "costs": sol.costs,
        "design": {"k": sol.stiffness, "k_mode": pr["design"]["k_mode"]},
        "gait": {
            "step_length": metrics["step_length"],
            "step_time": metrics["step_time"],
            "speed": metrics["speed"],
            "clearance": bool(pr["gait"]["clearance"]),
            "leg_deflection_max": pr["gait"]["leg_deflection_max"],
        },
        "metrics": metrics,
        "model_parameters": sol.params.to_dict(),
        "transcription": {
            "method": "collocation",
            "scheme": sol.scheme.scheme,
            "degree": sol.scheme.degree,
            "intervals": sol.N,
            "intervals_initial": pr["transcription"]["intervals"],
        },
        "solver": sol.solver.to_dict(),
        "checks": report.checks.to_dict(),
        "margins": {"achieved": report.checks.details.get("margins"),
                    "requested": {"gait.mu_margin": pr["gait"]["mu_margin"],
                                  "gait.normal_force_min": pr["gait"]["normal_force_min"],
                                  "gait.clearance_height": pr["gait"]["clearance_height"],
                                  "actuators.use_max": pr["actuators"]["use_max"]}},
        "impact": {
            "impulse": sol.impulse,
            "lifted_foot_velocity": sol.lifted_foot_velocity,
        },
        "hildebrand": hildebrand_of_biped(sol),
        "history": report.history,
        "starts": report.starts,
        **solve_extras(report),
    })


def solution_dict(report: SolveResult, extra: dict | None = None) -> dict:
    """The content of ``solution.json`` (module docstring); ``extra`` adds keys (the HZD's)."""
    sol, pr = report.solution, report.problem
    stance = sol.model.stance
    return json_safe({
        "format": SOLUTION_FORMAT,
        "schema_version": SCHEMA_VERSION,
        "problem": pr.name,
        "problem_file": str(pr.path) if pr.path else None,
        "model": pr.model,
        "method": pr["transcription"]["method"],
        "cost": sol.cost,
        "costs": sol.costs,
        "success": report.success,
        "solver": {"status": sol.solver.status, "iterations": sol.solver.iterations},
        "design": {"k": sol.stiffness},
        "step_time": sol.step_time,
        "stiffness": sol.stiffness,
        "scheme": {"name": sol.scheme.scheme, "degree": sol.scheme.degree},
        "fractions": sol.fractions,
        "state_names": list(stance.state_names),
        "input_names": list(stance.input_names),
        "X": sol.X,
        "Xc": sol.Xc,
        "U": sol.U,
        "impulse": sol.impulse,
        "dqe_plus": sol.dqe_plus,
        **(extra or {}),
    })


def _array(data: dict, key: str, shape: tuple, file: Path) -> np.ndarray:
    """``data[key]`` as a float array of ``shape`` (-1: any length), else an InputError."""
    try:
        a = np.array(data[key], float)
    except (KeyError, TypeError, ValueError):
        a = None
    if a is None or a.ndim != len(shape) or any(n not in (-1, m) for n, m in zip(shape, a.shape)):
        raise InputError(str(file), key, None if a is None else list(a.shape),
                         f"an array of shape {tuple('any' if n == -1 else n for n in shape)}")
    return a


def _number(data: dict, key: str, file: Path) -> float:
    """``data[key]`` as a finite float, else an InputError."""
    try:
        v = float(data[key])
    except (KeyError, TypeError, ValueError):
        v = float("nan")
    if not np.isfinite(v):
        raise InputError(str(file), key, data.get(key), "a finite number")
    return v


def check_compatible(data: dict, problem, path: Path, source: str, key: str, formats: str) -> None:
    """Raise an InputError unless ``data`` (a solution.json) is of format ``formats`` and of the
    problem's model and transcription method."""
    method = problem["transcription"]["method"]
    allowed = (f"a result directory of a {problem.model!r} problem solved by {method!r} "
               f"(solution.json of format {formats!r}, the same model and transcription.method)")
    have = (data.get("format"), data.get("model"), data.get("method", "collocation"))
    if have[0] != formats:
        raise InputError(source, key, str(path), f"{allowed}; {path} holds format {have[0]!r}"
                         + (f" (model {have[1]!r})" if have[1] else ""))
    if have[1:] != (problem.model, method):
        raise InputError(source, key, str(path), f"{allowed}; {path} holds model {have[1]!r} solved by {have[2]!r}")


def solution_from_dict(data: dict, problem, file: Path) -> Solution:
    """A :class:`~spacegaits_ocp.solution.Solution` from a solution.json's content, with the model
    and the robot parameters of ``problem`` (the problem to start: the states and inputs are the
    stored ones, sampled by the stored scheme).  An HZD result's samples are interpolated linearly
    (Radau of degree 1, ``Xc`` = the mesh points after the first)."""
    N = _array(data, "fractions", (-1,), file).size
    X = _array(data, "X", (10, N + 1), file)
    if data.get("method") == "hzd":
        scheme, Xc = CollocationScheme.make("radau", 1), X[:, 1:].copy()
    else:
        sc = data.get("scheme") or {}
        try:
            scheme = CollocationScheme.make(sc.get("name"), int(sc.get("degree")))
        except (TypeError, ValueError):
            raise InputError(str(file), "scheme", sc, "{'name': 'radau' or 'legendre', 'degree': 1..5}") from None
        Xc = _array(data, "Xc", (10, N * scheme.degree), file)
    info = data.get("solver") or {}
    return Solution(
        problem=str(data.get("problem", "")), cost=str(data.get("cost", problem.cost)),
        model=backend_for(problem).model, params=robot_parameters(problem), scheme=scheme,
        fractions=_array(data, "fractions", (N,), file), step_time=_number(data, "step_time", file),
        stiffness=_number(data, "stiffness", file), X=X, Xc=Xc, U=_array(data, "U", (4, N), file),
        impulse=_array(data, "impulse", (2,), file), dqe_plus=_array(data, "dqe_plus", (7,), file),
        costs={c: float(v) for c, v in (data.get("costs") or {}).items()},
        solver=SolverInfo(status=str(info.get("status", "stored")), success=bool(data.get("success", False)),
                          iterations=int(info.get("iterations", 0)), wall_time=0.0, time_function_eval=0.0))


def read_solution(result_dir, problem, source: str = "read_solution()", key: str = "result_dir") -> Solution:
    """The step stored in a free-collocation result directory, as a start of ``problem``.

    Parameters
    ----------
    result_dir : str or pathlib.Path
        Written by ``spacegaits solve`` for a biped problem with ``transcription.method =
        "collocation"``.
    problem : Problem
        The problem to start from it (the same model and transcription method; any mesh,
        scheme, cost or design).
    source, key : str
        Named in the :class:`~spacegaits_ocp.errors.InputError` (``"command line"``, ``"--guess"``).

    Returns
    -------
    Solution
        With the problem's model and robot parameters; ``sample_states`` / ``sample_inputs``
        reproduce the stored step (what the back end's ``warm_guess`` reads).

    Raises
    ------
    InputError
        A missing or unreadable directory, a folder without solution.json (written before
        schema_version 2), or a result of another model, method or format.
    """
    path = Path(result_dir)
    method = problem["transcription"]["method"]
    data = read_solution_json(path, source, key, f"a result directory of a {problem.model!r} problem solved by "
                              f"{method!r} (written by spacegaits solve)")
    check_compatible(data, problem, path, source, key, SOLUTION_FORMAT)
    return solution_from_dict(data, problem, path / "solution.json")


def write_results(report: SolveResult, out_dir: Path, plots: bool | str = True,
                  solution_extra: dict | None = None) -> dict:
    """Write summary.json, trajectory.csv, solution.json and the PNG plots into out_dir (``plots``:
    :data:`~spacegaits_ocp.records.common.PLOTS`; the default figures are :data:`DEFAULT_PLOTS`;
    ``solution_extra``: further keys of solution.json, the HZD's)."""
    names = plot_names(plots, DEFAULT_PLOTS, ALL_PLOTS)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = write_trajectory(report.solution, out_dir / "trajectory.csv")
    summary = summary_dict(report)
    write_json(out_dir / "solution.json", solution_dict(report, solution_extra), indent=None)
    files = ["summary.json", "trajectory.csv", "solution.json"]
    if names:
        # matplotlib is imported only when plots are written
        from spacegaits_ocp.plots.biped import write_biped_plots

        files += [p.name for p in write_biped_plots(table, summary, out_dir, names)]
        files += write_search_plot(report, out_dir)
    summary["files"] = files
    write_json(out_dir / "summary.json", summary)
    return summary
