"""Closed-loop hybrid simulation of the biped walking on its virtual constraints.

The gait is a set of virtual constraints q_b = h_d(theta)
(:class:`~spacegaits_ocp.models.biped_controller.VirtualConstraints`): for an HZD result
the solved Bezier coefficients from ``summary.json``; for a free-collocation result a
quintic interpolating spline of q1..q4 against theta through the samples of
``trajectory.csv`` (:func:`~spacegaits_ocp.models.biped_controller.fit_virtual_constraints`).
The controller, input-output linearising feedback with PD terms (``ddy = -kp y - kd dy``,
kp = 1/eps^2, kd = 2/eps: :class:`~spacegaits_ocp.models.biped_controller.VirtualConstraintController`),
drives y = q_b - h_d(q5) to zero; the stance dynamics are the model's ``forward_dynamics``.
A step ends at touchdown, the swing foot crossing y = 0 downwards, detected as an event
(scipy ``solve_ivp``, DOP853); the model's impact map (plastic impact, relabelling) gives
the next step's initial state.

Reported (``simulation.json``): steps survived and why the run stopped, the fixed point
of the step-to-step map x+_k -> x+_{k+1} (Newton on P(x) = x from the solved gait's
post-impact state), the moduli of the eigenvalues of the numerically linearised Poincare
map (central differences, 10 x 10; one eigenvalue is 0 up to round-off: perturbations
along the flow reach the same touchdown state), convergence after a perturbation of the
initial state, and for HZD results delta_zero^2 of the simulation (the eigenvalue of the
Poincare map that belongs to the zero dynamics, the largest in modulus when the output
dynamics decay within a step) beside the analytic one.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.json_values import json_safe
from spacegaits_ocp.models.biped import (
    PARAM_NAMES,
    BipedModel,
    BipedParameters,
    build_biped,
)
from spacegaits_ocp.models.biped_controller import (
    EPSILON,
    VirtualConstraintController,
    VirtualConstraints,
    fit_virtual_constraints,
)
from spacegaits_ocp.models.biped_hzd import BipedHZDModel, build_biped_hzd
from spacegaits_ocp.problem import SCHEMA, load

RTOL = 1e-10
ATOL = 1e-10
#: Hip height, as a fraction of the shortest leg the gait may have (l0 less the problem's
#: gait.leg_deflection_max), below which the robot has fallen.
FALL_HEIGHT = 0.5
#: A step that has not touched down after this multiple of the nominal step time fails.
TIMEOUT_FACTOR = 3.0
#: The swing foot counts as touching down only once it is ahead of the stance foot by this
#: fraction of the nominal step length (legs crossing with the feet level is a graze, as
#: the knee-less model allows within the clearance tolerance) ...
TOUCHDOWN_AHEAD = 0.25
#: ... and a swing foot deeper than this fraction of l0 below the ground anywhere scuffs.
SCUFF_DEPTH = 0.01
#: For a gait that may scuff: touchdown is the downward zero of y_swing + SCUFF_GUARD (theta- -
#: theta)^+ [m/rad], continuous and on the orbit zero only at theta- (the swing foot may be
#: below the ground earlier in the step).
SCUFF_GUARD = 10.0


@dataclass
class StepResult:
    """One stance phase of the closed loop.

    Attributes
    ----------
    t : numpy.ndarray
        (n,) sample times from the step's start [s].
    x : numpy.ndarray
        (10, n) states at t.
    u : numpy.ndarray
        (4, n) inputs at t.
    touchdown : bool
        The step ended at a touchdown event.
    duration : float
        Time of the touchdown (or of the end of the integration) [s].
    x_end : numpy.ndarray
        (10,) state at the end.
    dense : object
        scipy's dense output (callable t -> x).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    touchdown: bool
    duration: float
    x_end: np.ndarray
    dense: object = field(repr=False, default=None)
    ended: str = "touchdown"


class ClosedLoop:
    """The biped under the virtual-constraint controller, step by step.

    The controller (``controller``, a
    :class:`~spacegaits_ocp.models.biped_controller.VirtualConstraintController`) gives the
    right-hand side (:meth:`rhs`), its outputs and inputs; the step integration, its
    touchdown, scuff and fall events and the impact map are here.

    Parameters
    ----------
    model : BipedModel
    hzd : BipedHZDModel
        Built for the constraints' degree.
    vc : VirtualConstraints
    p : numpy.ndarray
        Model parameter vector (k last).
    step_length : float
        Nominal step length [m] (touchdown counts ahead of TOUCHDOWN_AHEAD of it).
    eps : float
        Output time constant [s].
    scuffing : bool
        The gait lets the swing foot pass below the ground inside the step (``gait.clearance =
        false``, as the seed's "foot scuffing is not considered"): no scuff event, and touchdown
        is the downward zero of ``y_swing + SCUFF_GUARD max(0, theta- - theta)``, which on the
        orbit vanishes only at the designed end of the step theta-.
    leg_deflection_max : float
        The problem's bound on the leg deflections [m]: the robot has fallen when the hip is
        below FALL_HEIGHT (l0 - leg_deflection_max).
    """

    def __init__(self, model: BipedModel, hzd: BipedHZDModel | None, vc: VirtualConstraints, p: np.ndarray,
                 step_length: float, eps: float = EPSILON, scuffing: bool = False,
                 leg_deflection_max: float = 0.0):
        self.model, self.hzd, self.vc, self.p = model, hzd, vc, np.asarray(p, float)
        self.controller = VirtualConstraintController(model, hzd, vc, self.p, eps)
        self.x_touchdown = TOUCHDOWN_AHEAD * step_length
        self.l0 = float(self.p[PARAM_NAMES.index("leg_length")])
        self.scuff = SCUFF_DEPTH * self.l0
        self.scuffing = scuffing
        self.fall_height = FALL_HEIGHT * (self.l0 - leg_deflection_max)
        self.gains = self.controller.gains

    def rhs(self, _t, x):
        """(10,) xdot of the closed loop at state x (the controller's)."""
        return self.controller.closed_loop(x)

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """(8,) y and dy at state x (10,)."""
        return self.controller.outputs(x)

    def inputs(self, x: np.ndarray) -> np.ndarray:
        """(4, n) feedback inputs at states (10, n)."""
        return self.controller.inputs(x)

    def swing_foot(self, x) -> np.ndarray:
        return np.array(self.model.kinematics(x=x, p=self.p)["swing_foot"]).ravel()

    def step(self, x0: np.ndarray, t_max: float, samples: int = 200) -> StepResult:
        """Integrate one stance from x0 until touchdown, a scuff, a fall, or t_max.

        ``StepResult.ended`` names the event: ``"touchdown"``, ``"scuff"``, ``"fall"``,
        ``"timeout"`` or ``"singular"`` (the feedback's decoupling matrix became singular; the
        result then holds only x0).
        """

        def touchdown(t, x):
            pos = self.swing_foot(x)
            if self.scuffing:
                return pos[1] + SCUFF_GUARD * max(0.0, self.vc.theta_minus - x[4]) if t > 1e-6 else 1.0
            return pos[1] if (t > 1e-6 and pos[0] > self.x_touchdown) else 1.0

        touchdown.terminal = True
        touchdown.direction = -1

        def scuff(_t, x):
            return self.swing_foot(x)[1] + self.scuff

        scuff.terminal = True
        scuff.direction = -1

        def fallen(_t, x):
            return (self.l0 + x[2]) * np.cos(x[4]) - self.fall_height

        fallen.terminal = True
        fallen.direction = -1
        events = (touchdown, fallen) if self.scuffing else (touchdown, scuff, fallen)
        names = ("touchdown", "fall") if self.scuffing else ("touchdown", "scuff", "fall")
        try:
            sol = solve_ivp(self.rhs, (0.0, t_max), np.asarray(x0, float), method="DOP853", rtol=RTOL,
                            atol=ATOL, dense_output=True, events=events)
        except np.linalg.LinAlgError:
            # the feedback's decoupling matrix LgLf is singular at some state of the step: the
            # controller cannot enforce its outputs there, and the step ends where it started
            x0 = np.asarray(x0, float)
            return StepResult(t=np.zeros(1), x=x0[:, None], u=np.full((4, 1), np.nan), touchdown=False,
                              duration=0.0, x_end=x0, ended="singular")
        ended = "timeout"
        for name, ev in zip(names, sol.t_events):
            if sol.status == 1 and len(ev) > 0:
                ended = name
                break
        T = float(sol.t[-1])
        t = np.linspace(0.0, T, samples)
        x = sol.sol(t)
        return StepResult(t=t, x=x, u=self.inputs(x), touchdown=ended == "touchdown", duration=T,
                          x_end=sol.y[:, -1], dense=sol.sol, ended=ended)

    def impact(self, x_minus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_plus, impulse, lifted_foot_velocity) of the model's impact map."""
        return tuple(np.array(v).ravel() for v in self.model.impact(x_minus, self.p))


# ------------------------------------------------------------------ the step-to-step map
def numerical_jacobian(f, x: np.ndarray, h: float) -> np.ndarray:
    """Central-difference Jacobian (n, n) of f: R^n -> R^n at x with step h."""
    x = np.asarray(x, float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.column_stack(cols)


@dataclass
class FixedPoint:
    """Result of :func:`newton_fixed_point`.

    Attributes
    ----------
    x : numpy.ndarray
        The fixed point (or the last iterate).
    found : bool
    iterations : int
    residual : float
        max |f(x) - x|.
    jacobian : numpy.ndarray
        Df at x (central differences).
    failure : str
        Why f could not be evaluated (empty when it could).
    """

    x: np.ndarray
    found: bool
    iterations: int
    residual: float
    jacobian: np.ndarray
    failure: str = ""


def newton_fixed_point(f, x0: np.ndarray, h: float = 1e-6, tol: float = 1e-9, max_iter: int = 8,
                       accept: float = 1e-6) -> FixedPoint:
    """Solve f(x) = x by Newton's method with finite-difference Jacobians (forward differences
    for the Newton steps, central differences at the returned point).

    Iterates until max |f(x) - x| < ``tol`` (or ``max_iter``); ``found`` when it is below
    ``accept`` (the finite-difference Jacobian, with steps h on an integration of relative
    accuracy 1e-10, limits the attainable residual on some gaits to ~1e-7).
    ``f`` may raise :class:`StepFailed`: at x0 the search stops with ``found = False``; after a
    Newton step the step is halved (at most BACKTRACKS times).
    """
    x = np.asarray(x0, float).copy()
    n = x.size
    J = np.full((n, n), np.nan)
    res = np.inf
    x_prev = dx = None
    for it in range(max_iter + 1):
        for _ in range(BACKTRACKS + 1):
            try:
                fx = np.asarray(f(x))
                break
            except StepFailed as err:
                if x_prev is None:
                    return FixedPoint(x, False, it, float("inf"), J, err.reason)
                dx = 0.5 * dx  # the full Newton step left the feasible gaits: halve it
                x = x_prev + dx
        else:
            return FixedPoint(x_prev, False, it, res, J, "Newton step infeasible after backtracking")
        r = fx - x
        res = float(np.max(np.abs(r)))
        try:
            if res < tol or it == max_iter:
                J = numerical_jacobian(f, x, h)
                break
            J = np.column_stack([(np.asarray(f(x + h * e)) - fx) / h for e in np.eye(n)])
        except StepFailed as err:
            return FixedPoint(x, False, it, res, J, "perturbed step: " + err.reason)
        try:
            dx = np.linalg.solve(J - np.eye(n), -r)
        except np.linalg.LinAlgError:
            break
        x_prev, x = x, x + dx
    return FixedPoint(x, res < accept, it, res, J)


#: Halvings of a Newton step whose state cannot walk a step.
BACKTRACKS = 5


class StepFailed(Exception):
    """A step of the closed loop did not end in a feasible touchdown."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass
class StepCheck:
    """One simulated step with its feasibility verdict.

    Attributes
    ----------
    step : StepResult
    x_plus : numpy.ndarray
        (10,) state after the impact (NaN when the step failed before touchdown).
    failure : str
        Empty when the step is feasible, else why not.
    max_input_ratio : float
        max |u_i| / u_max,i over the step (the controller ignores actuator limits).
    """

    step: StepResult
    x_plus: np.ndarray
    failure: str
    max_input_ratio: float


class Walker:
    """Step-to-step simulation of a closed loop with the feasibility rules of the gait.

    Parameters
    ----------
    loop : ClosedLoop
    params : BipedParameters
    step_time : float
        Nominal step time [s] (timeout of a step: TIMEOUT_FACTOR times it).
    input_limits : numpy.ndarray
        (4,) actuator limits for reporting [N m, N].
    force_tolerance : float
        Path-constraint tolerance relative to m g.
    """

    def __init__(self, loop: ClosedLoop, params: BipedParameters, step_time: float, input_limits: np.ndarray,
                 force_tolerance: float = 1e-3):
        self.loop, self.params, self.step_time = loop, params, step_time
        self.input_limits = np.asarray(input_limits, float)
        self.ftol = force_tolerance

    def step(self, x0: np.ndarray, samples: int = 100) -> StepCheck:
        loop, par = self.loop, self.params
        st = loop.step(x0, TIMEOUT_FACTOR * self.step_time, samples=samples)
        ratio = float(np.max(np.abs(st.u) / self.input_limits[:, None]))
        nan = np.full(10, np.nan)
        if not st.touchdown:
            why = {"scuff": "swing foot scuffed the ground", "fall": "fell (hip below half the leg length)",
                   "timeout": "no touchdown within the step-time limit",
                   "singular": "the controller's decoupling matrix LgLf became singular"}[st.ended]
            return StepCheck(st, nan, why, ratio)
        n = st.t.size
        stance = loop.model.stance
        P = np.tile(loop.p[:, None], n)
        xdot = np.array(stance.ode.map(n)(st.x, st.u, P))
        out = stance.outputs.map(n)(st.x, xdot, st.u, P)
        grf = np.array(out[stance.outputs.name_out().index("grf")])
        weight = par.total_mass * par.gravity
        if np.min(grf[1]) < -self.ftol * weight:
            return StepCheck(st, nan, "stance foot lifted off (F_y < 0)", ratio)
        if np.max(np.abs(grf[0]) - par.friction * grf[1]) > self.ftol * weight:
            return StepCheck(st, nan, "stance foot slipped (GRF outside the friction cone)", ratio)
        x_plus, impulse, lifted = loop.impact(st.x_end)
        lx, ly = impulse
        if ly < 0 or abs(lx) > par.friction * ly * (1 + 1e-6):
            return StepCheck(st, x_plus, "impact impulse not unilateral or outside the friction cone", ratio)
        if lifted[1] <= 0:
            return StepCheck(st, x_plus, "former stance foot does not lift off after the impact", ratio)
        return StepCheck(st, x_plus, "", ratio)

    def poincare(self, x0: np.ndarray) -> np.ndarray:
        """P(x0): the post-impact state after one step (raises StepFailed)."""
        chk = self.step(x0, samples=20)
        if chk.failure:
            raise StepFailed(chk.failure)
        return chk.x_plus


# ------------------------------------------------------------------ a result directory
@dataclass
class SolvedGait:
    """What the simulation needs from a result directory.

    Attributes
    ----------
    summary : dict
        summary.json.
    params : BipedParameters
    stiffness : float
        k [N/m].
    x_plus : numpy.ndarray
        (10,) the solved gait's post-impact state (first row of trajectory.csv).
    vc : VirtualConstraints
    step_time, step_length : float
        [s], [m].
    method : str
        ``"hzd"`` or ``"collocation"``.
    """

    summary: dict
    params: BipedParameters
    stiffness: float
    x_plus: np.ndarray
    vc: VirtualConstraints
    step_time: float
    step_length: float
    method: str


STATE_COLUMNS = tuple(f"q{i}" for i in range(1, 6)) + tuple(f"dq{i}" for i in range(1, 6))


def _read_table(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if len(rows) < 3:
        raise InputError(str(path), "rows", len(rows) - 1, "a trajectory table with at least 2 rows")
    header = rows[0]
    missing = [c for c in ("t",) + STATE_COLUMNS if c not in header]
    if missing:
        raise InputError(str(path), "columns", ", ".join(missing), "the columns of spacegaits solve's trajectory.csv")
    out = {}
    for j, name in enumerate(header):
        if name == "phase":
            continue
        try:
            out[name] = np.array([float(r[j]) for r in rows[1:]])
        except ValueError as err:
            raise InputError(str(path), name, str(err), "numbers") from None
    return out


def load_gait(result_dir: Path) -> SolvedGait:
    """Read summary.json and trajectory.csv of a biped result directory."""
    result_dir = Path(result_dir)
    spath = result_dir / "summary.json"
    if not spath.is_file():
        raise InputError(str(result_dir), "summary.json", None, "a result directory written by spacegaits solve")
    summary = json.loads(spath.read_text())
    if summary.get("model") != "biped":
        raise InputError(str(spath), "model", summary.get("model"), "'biped'")
    tab = _read_table(result_dir / "trajectory.csv")
    params = BipedParameters.from_dict(summary["model_parameters"])
    k = float(summary["design"]["k"])
    method = summary.get("transcription", {}).get("method", "collocation")
    X = np.vstack([tab[c] for c in STATE_COLUMNS])
    if method == "hzd":
        bz = summary["bezier"]
        vc = VirtualConstraints(a=np.array(bz["coefficients"], float), theta_plus=float(bz["theta_plus"]),
                                theta_minus=float(bz["theta_minus"]), source="hzd")
    else:
        vc = fit_virtual_constraints(X)
    return SolvedGait(summary=summary, params=params, stiffness=k, x_plus=X[:, 0], vc=vc,
                      step_time=float(summary["gait"]["step_time"]), step_length=float(summary["gait"]["step_length"]),
                      method=method)


def _actuator_limits(summary: dict) -> dict:
    """The [actuators] table of the result's problem file (its defaults when it cannot be read)."""
    path = summary.get("problem_file")
    if path and Path(path).is_file():
        try:
            return load(path)["actuators"]
        except InputError:
            pass
    return {k: v.default for k, v in SCHEMA["actuators"].items()}


#: Perturbation of the initial state for the convergence run: relative change of dq5 and
#: absolute changes of q1 [rad] and q3 [m] (off the constraint surface).
PERTURBATION = {"dq5_relative": 0.01, "q1": 0.002, "q3": 0.0005}


def _perturbed(x: np.ndarray) -> np.ndarray:
    x = x.copy()
    x[9] *= 1 + PERTURBATION["dq5_relative"]
    x[0] += PERTURBATION["q1"]
    x[2] += PERTURBATION["q3"]
    return x


def simulate_result_dir(result_dir: Path, steps: int = 65, out: Path | None = None, progress=None) -> dict:
    """Closed-loop simulation of a solved biped gait; returns (and writes) simulation.json.

    Parameters
    ----------
    result_dir : Path
        Directory with ``summary.json`` and ``trajectory.csv`` of ``spacegaits solve``.
    steps : int
        Steps of the perturbed run.
    out : Path, optional
        Where to write simulation.json, simulation.csv and the plots (default: result_dir).
    progress : callable, optional
        Receives one line per stage.
    """
    def log(msg):
        if progress:
            progress(msg)

    gait = load_gait(result_dir)
    out = Path(out) if out is not None else Path(result_dir)
    model = build_biped()
    hzd = build_biped_hzd(model, gait.vc.degree) if gait.vc.source == "hzd" else None
    p = gait.params.vector(gait.stiffness)
    # a gait solved without clearance (summary.json's gait.clearance) may scuff inside the step
    g = gait.summary.get("gait", {})
    loop = ClosedLoop(model, hzd, gait.vc, p, gait.step_length, scuffing=not g.get("clearance", True),
                      leg_deflection_max=g.get("leg_deflection_max", 0.0))
    act = _actuator_limits(gait.summary)
    limits = np.array([act["torque_max"]] * 2 + [act["force_max"]] * 2)
    walker = Walker(loop, gait.params, gait.step_time, limits)

    kind = f"Bezier M = {gait.vc.degree}" if gait.vc.source == "hzd" else "quintic spline through trajectory.csv"
    log(f"{result_dir}: virtual constraints from {gait.vc.source} ({kind}); fixed point of the step-to-step map")
    fp = newton_fixed_point(walker.poincare, gait.x_plus, h=1e-6)
    if fp.found:
        eig = np.linalg.eigvals(fp.jacobian)
        order = np.argsort(-np.abs(eig))
        eig = eig[order]
    else:
        eig = np.full(10, np.nan)
    moduli = np.abs(eig)
    log(f"  fixed point {'found' if fp.found else 'NOT found'} ({fp.iterations} Newton iterations, residual "
        f"{fp.residual:.2e}{'; ' + fp.failure if fp.failure else ''}); largest Poincare eigenvalue modulus "
        f"{moduli[0]:.6g}")

    # The perturbed run.
    x_ref = fp.x if fp.found else gait.x_plus
    x = _perturbed(x_ref)
    records, rows = [], []
    stopped = "completed"
    t_global = 0.0
    for k in range(steps):
        chk = walker.step(x, samples=60)
        st = chk.step
        for i in range(st.t.size):
            rows.append([k, t_global + st.t[i], st.t[i], *st.x[:, i], *st.u[:, i]])
        t_global += st.duration
        if chk.failure:
            stopped = chk.failure
            records.append({"step": k, "duration": st.duration, "failure": chk.failure})
            break
        dist = float(np.max(np.abs(chk.x_plus - x_ref)))
        records.append({"step": k, "duration": st.duration, "distance_to_orbit": dist,
                        "max_input_ratio": chk.max_input_ratio, "theta_dot_plus": float(chk.x_plus[9])})
        x = chk.x_plus
    completed = sum(1 for r in records if "failure" not in r)
    dists = [r["distance_to_orbit"] for r in records if "distance_to_orbit" in r]
    # Converged: every step walked and the distance to the fixed point shrank tenfold.
    converged = bool(fp.found and completed == steps and len(dists) > 1 and dists[-1] < 0.1 * dists[0])
    rate = float((dists[-1] / dists[0]) ** (1.0 / (len(dists) - 1))) if len(dists) > 1 and dists[0] > 0 \
        else float("nan")
    log(f"  perturbed run: {completed}/{steps} steps, {stopped}; final distance to the orbit "
        f"{dists[-1] if dists else float('nan'):.2e}")

    result = {
        "result_dir": str(result_dir),
        "problem": gait.summary.get("problem"),
        "cost": gait.summary.get("cost"),
        "transcription": gait.method,
        "design": {"k": gait.stiffness},
        "virtual_constraints": {"source": gait.vc.source, "degree": gait.vc.degree,
                                "fit_error": gait.vc.fit_error, "theta_plus": gait.vc.theta_plus,
                                "theta_minus": gait.vc.theta_minus,
                                "coefficients": None if gait.vc.a is None else gait.vc.a.tolist()},
        "controller": {"law": "input-output linearisation, ddy = -kp y - kd dy", "epsilon_s": EPSILON,
                       "kp": float(loop.gains[0]), "kd": float(loop.gains[1])},
        "steps_requested": steps,
        "steps_completed": completed,
        "stopped_because": stopped,
        "perturbation": dict(PERTURBATION),
        "distance_to_orbit_per_step": dists,
        "converged": converged,
        "contraction_per_step": rate,
        "fixed_point": {"found": fp.found, "newton_iterations": fp.iterations, "residual": fp.residual,
                        "failure": fp.failure,
                        "x_plus": fp.x.tolist(),
                        "distance_to_solved_gait": float(np.max(np.abs(fp.x - gait.x_plus)))},
        "poincare_eigenvalues": moduli.tolist(),
        "poincare_eigenvalues_complex": [[float(e.real), float(e.imag)] for e in eig],
        "orbitally_stable": bool(fp.found and moduli[0] < 1.0),
        "steps": records,
    }
    if gait.method == "hzd":
        analytic = float(gait.summary["delta_zero_sq"])
        sim = zero_dynamics_eigenvalue(eig, fp, loop) if fp.found else float("nan")
        result["delta_zero_sq"] = analytic
        result["delta_zero_sq_simulated"] = sim
        result["delta_zero_sq_difference"] = abs(sim - analytic)
    out.mkdir(parents=True, exist_ok=True)
    header = ["step", "t", "t_step", *STATE_COLUMNS, "u1", "u2", "u3", "u4"]
    with open(out / "simulation.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([r[0]] + [f"{v:.10g}" for v in r[1:]])
    files = ["simulation.json", "simulation.csv"]
    # lazy: matplotlib (the plots) only when a simulation is written
    from spacegaits_ocp.plots.biped_simulation import write_simulation_plots

    files += [f.name for f in write_simulation_plots(rows, header, result, out)]
    result["files"] = files
    result = json_safe(result)
    (out / "simulation.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def zero_dynamics_eigenvalue(eig: np.ndarray, fp: FixedPoint, loop: ClosedLoop) -> float:
    """The Poincare eigenvalue whose eigenvector is tangent to the constraint surface (zero
    outputs y, dy), among those of modulus > 1e-3 (0 is the flow direction)."""
    vals, vecs = np.linalg.eig(fp.jacobian)
    best, score = float("nan"), np.inf
    eps = 1e-6
    y0 = loop.outputs(fp.x)
    for lam, v in zip(vals, vecs.T):
        if abs(lam) < 1e-3 or abs(lam.imag) > 1e-9:
            continue
        v = np.real(v) / np.linalg.norm(np.real(v))
        y = loop.outputs(fp.x + eps * v)
        s = float(np.linalg.norm(y - y0) / eps)
        if s < score:
            best, score = float(lam.real), s
    return best
