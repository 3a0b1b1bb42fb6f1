"""The falling-mass impact experiment of the seed (seed 001 Fig. 9 and 11).

A point mass is released above the ground, falls freely (closed form) and hits
the ground; the contact is integrated with :func:`scipy.integrate.solve_ivp`
(stiff-capable method, tight tolerances) with events for maximum compression
(``xdot = 0``, where the shape-deformation law switches branch) and the end of
contact (``F = 0`` where the law ends there, or depth back to 0).  The
right-hand side and its Jacobian are CasADi Functions built from the contact
laws of :mod:`spacegaits_ocp.models.contact`, so the equations have one source.

Depth ``x`` and velocity ``v = xdot`` are positive into the ground; time series
start at touchdown (``t = 0``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.bodies import G_EARTH
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.contact import ContactLaw, Soil, SpotState, contact_law


@dataclass(frozen=True)
class SeedDrop:
    """Parameters of the seed's demonstration (Fig. 9, 11).

    Attributes
    ----------
    mass : float
        Falling mass [kg].
    height : float
        Drop height above the surface [m], released at rest.
    K : float
        Ground stiffness [N/m^n].
    damping_per_stiffness : float
        B / K [s/m]: the seed's ``B = 1.5 * 0.5 * K``.
    n : float
        Hunt-Crossley exponent [-] (Hertzian 3/2).
    """

    mass: float = 1.0
    height: float = 0.5
    K: float = 30000.0
    damping_per_stiffness: float = 1.5 * 0.5
    n: float = 1.5

    def soil(self, lambda_c: float = 1.0, lambda_r: float = 1.0) -> Soil:
        """The seed's soil with the given shape-deformation ratios."""
        return Soil(K=self.K, B=self.damping_per_stiffness * self.K, n=self.n,
                    lambda_c=lambda_c, lambda_r=lambda_r)


SEED_DROP = SeedDrop()


@dataclass(frozen=True)
class DropExperiment:
    """How the mass is dropped.

    Attributes
    ----------
    mass : float
        Mass [kg], > 0.
    height : float
        Height of release above the ground surface [m], >= 0.
    gravity : float
        Gravitational acceleration [m/s^2], >= 0.
    gravity_in_contact : bool
        ``False`` switches gravity off during contact (for analytic checks;
        the free fall keeps it).
    initial_velocity : float
        Velocity at release [m/s], positive downward, >= 0.
    """

    mass: float = SEED_DROP.mass
    height: float = SEED_DROP.height
    gravity: float = G_EARTH
    gravity_in_contact: bool = True
    initial_velocity: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "gravity_in_contact":
                if not isinstance(v, bool):
                    raise InputError("drop experiment", f.name, v, "true or false")
                continue
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise InputError("drop experiment", f.name, v, "a finite number")
        if not self.mass > 0:
            raise InputError("drop experiment", "mass", self.mass, "a mass > 0 [kg]")
        if not self.height >= 0:
            raise InputError("drop experiment", "height", self.height, "a height >= 0 [m]")
        if not self.gravity >= 0:
            raise InputError("drop experiment", "gravity", self.gravity, "an acceleration >= 0 [m/s^2]")
        if not self.initial_velocity >= 0:
            raise InputError("drop experiment", "initial_velocity", self.initial_velocity,
                             "a downward velocity >= 0 [m/s]")
        if self.impact_velocity <= 0 and self.height == 0:
            raise InputError("drop experiment", "height", self.height,
                             "a height > 0 (released at rest on the surface, the mass never hits it)")
        if self.impact_velocity <= 0:
            raise InputError("drop experiment", "gravity", self.gravity,
                             "an acceleration > 0 (else the mass never lands)")

    @property
    def impact_velocity(self) -> float:
        """Velocity at touchdown [m/s]: ``sqrt(v0^2 + 2 g h)``."""
        return math.sqrt(self.initial_velocity ** 2 + 2.0 * self.gravity * self.height)

    @property
    def fall_time(self) -> float:
        """Duration of the free fall [s]."""
        if self.height == 0:
            return 0.0
        return (self.impact_velocity - self.initial_velocity) / self.gravity if self.gravity > 0 \
            else self.height / self.initial_velocity

    @property
    def contact_gravity(self) -> float:
        """Gravity acting during contact [m/s^2]."""
        return self.gravity if self.gravity_in_contact else 0.0


@dataclass(frozen=True)
class ContactEvent:
    """A switching point of the contact.

    Attributes
    ----------
    name : str
        ``"touchdown"``, ``"max_compression"``, ``"reversal"`` (stopped
        while moving out: the mass sinks again), ``"reloaded"`` (back at the
        maximum depth), ``"pull_start"`` (force of a law that is not clipped
        turns negative) or ``"exit"``.
    t : float
        Time since touchdown [s].
    depth : float
        Depth [m].
    velocity : float
        Velocity [m/s], positive into the ground.
    """

    name: str
    t: float
    depth: float
    velocity: float


@dataclass(frozen=True)
class ImpactResult:
    """Outcome of one drop.

    Time series (shape (N,), contact only, ``t = 0`` at touchdown): ``t`` [s],
    ``depth`` [m], ``velocity`` [m/s] (positive into the ground), ``force``
    [N] (the law's normal force, negative where it pulls).

    Attributes
    ----------
    law : str
        Contact law name.
    soil : Soil
        Soil of this impact.
    experiment : DropExperiment
        How the mass was dropped.
    impact_velocity : float
        Velocity at touchdown [m/s] (> 0).
    exit_velocity : float
        Velocity when contact ends [m/s] (< 0: moving out); NaN if the mass
        never left (``exited`` False).
    restitution : float
        Coefficient of restitution ``-exit_velocity / impact_velocity`` [-]
        (0 if the mass never left).
    max_depth : float
        Depth at maximum compression x_m [m] (the deepest point reached if the
        mass crept to rest without turning, ``t_max_compression`` NaN).
    final_depth : float
        Depth where contact ended x_e [m] (the new ground surface).
    energy_dissipated : float
        Kinetic plus potential energy lost between touchdown and exit [J].
    contact_work : float
        Work done by the mass on the ground, integral of F dx along the path [J].
    energy_balance_error : float
        ``|energy_dissipated - contact_work|`` [J]; small when the
        integration is right.
    max_force, min_force : float
        Extremes of the contact force [N]; ``min_force < 0`` means pulling.
    t_max_compression : float
        Time of maximum compression after touchdown [s].
    contact_duration : float
        Time from touchdown to exit [s].
    fall_time : float
        Duration of the free fall before touchdown [s].
    exited : bool
        Whether the mass left the ground (else it settled within ``t_max``).
    events : tuple of ContactEvent
        Switching points in order.
    rhs_evaluations : int
        Right-hand side evaluations of the integrator.
    """

    law: str
    soil: Soil
    experiment: DropExperiment
    t: np.ndarray
    depth: np.ndarray
    velocity: np.ndarray
    force: np.ndarray
    impact_velocity: float
    exit_velocity: float
    restitution: float
    max_depth: float
    final_depth: float
    energy_dissipated: float
    contact_work: float
    energy_balance_error: float
    max_force: float
    min_force: float
    t_max_compression: float
    contact_duration: float
    fall_time: float
    exited: bool
    events: tuple[ContactEvent, ...]
    rhs_evaluations: int

    @property
    def pulling(self) -> bool:
        """``True`` if the reported force turned negative during contact."""
        return self.min_force < 0

    def summary(self) -> dict:
        """Scalars as a JSON-ready dict (NaN becomes ``None``)."""

        def num(v: float):
            return None if not math.isfinite(v) else float(v)

        return {
            "impact_velocity": num(self.impact_velocity),
            "exit_velocity": num(self.exit_velocity),
            "restitution": num(self.restitution),
            "max_depth": num(self.max_depth),
            "final_depth": num(self.final_depth),
            "energy_dissipated": num(self.energy_dissipated),
            "contact_work": num(self.contact_work),
            "energy_balance_error": num(self.energy_balance_error),
            "max_force": num(self.max_force),
            "min_force": num(self.min_force),
            "pulling": bool(self.pulling),
            "t_max_compression": num(self.t_max_compression),
            "contact_duration": num(self.contact_duration),
            "fall_time": num(self.fall_time),
            "exited": bool(self.exited),
            "events": [{"name": e.name, "t": e.t, "depth": e.depth, "velocity": e.velocity}
                       for e in self.events],
            "rhs_evaluations": int(self.rhs_evaluations),
        }


# --------------------------------------------------------------------------- dynamics
#: Order of the entries of the parameter vector of the contact right-hand side.
PARAMS: tuple[str, ...] = ("x_m", "K", "B", "n", "lambda_c", "lambda_r", "mass", "gravity")


@dataclass(frozen=True)
class _BranchDynamics:
    rhs: ca.Function     # (y[3], p[8]) -> ydot[3], y = (x, v, work)
    jac: ca.Function     # (y, p) -> d ydot / d y, (3, 3)
    force: ca.Function   # (y, p) -> F as reported
    raw_force: ca.Function  # (y, p) -> F of the law, never clipped (event functions)


def _branch_dynamics(law_fn: ca.Function, raw_fn: ca.Function) -> _BranchDynamics:
    y = ca.SX.sym("y", 3)
    p = ca.SX.sym("p", len(PARAMS))
    par = {name: p[i] for i, name in enumerate(PARAMS)}
    law_args = {k: par[k] for k in ("x_m", "K", "B", "n", "lambda_c", "lambda_r")}
    force = law_fn(x=y[0], xdot=y[1], **law_args)["F"]
    raw = raw_fn(x=y[0], xdot=y[1], **law_args)["F"]
    ydot = ca.vertcat(y[1], par["gravity"] - force / par["mass"], force * y[1])
    return _BranchDynamics(
        rhs=ca.Function("impact_rhs", [y, p], [ydot], ["y", "p"], ["ydot"]),
        jac=ca.Function("impact_jac", [y, p], [ca.jacobian(ydot, y)], ["y", "p"], ["J"]),
        force=ca.Function("impact_force", [y, p], [force], ["y", "p"], ["F"]),
        raw_force=ca.Function("impact_raw_force", [y, p], [raw], ["y", "p"], ["F"]),
    )


def _event(fun, terminal: bool, direction: float):
    fun.terminal = terminal
    fun.direction = direction
    return fun


def simulate_impact(soil: Soil, law: str | ContactLaw = "shape-deformation",
                    experiment: DropExperiment | None = None, *, method: str = "LSODA",
                    rtol: float = 1e-10, atol: float = 1e-13, samples: int = 801,
                    t_max: float = 5.0, max_phases: int = 50) -> ImpactResult:
    """Drop a mass on a soil and integrate the contact.

    Parameters
    ----------
    soil : Soil
        Ground parameters (``lambda_c``, ``lambda_r`` used by the shape-deformation law).
    law : str or ContactLaw
        ``"hunt-crossley"``, ``"kelvin-voigt"``, ``"shape-deformation"`` or a
        :class:`ContactLaw` (e.g. clipped: ``contact_law(name, clip=True)``,
        which ends the contact where the force reaches 0).
    experiment : DropExperiment, optional
        Mass, height, gravity; default the seed's 1 kg from 0.5 m on Earth.
    method : str
        ``solve_ivp`` method; a stiff-capable one (``"LSODA"``, ``"Radau"``, ``"BDF"``).
    rtol, atol : float
        Integration tolerances.
    samples : int
        Dense-output samples per contact phase (plus the solver's own steps).
    t_max : float
        Longest contact integrated [s]; a mass still in contact then has settled.
    max_phases : int
        Most compression / restitution phases followed (a mass that settles
        into the ground switches many times).

    Returns
    -------
    ImpactResult
    """
    experiment = DropExperiment() if experiment is None else experiment
    if isinstance(law, str):
        law = contact_law(law, source="simulate_impact", key="law")
    raw = contact_law(law.name, clip=False)
    dyn = {"compression": _branch_dynamics(law.compression, raw.compression),
           "restitution": _branch_dynamics(law.restitution, raw.restitution)}

    m, gc = float(experiment.mass), float(experiment.contact_gravity)
    v_in = experiment.impact_velocity
    # velocity events fire this far past 0, above round-off, so that a mass that
    # has settled in the ground does not switch branch on noise [m/s]
    v_eps = 1e-12 * v_in
    base = soil.law_inputs()

    def pvec(x_m: float) -> np.ndarray:
        vals = dict(base, x_m=x_m, mass=m, gravity=gc)
        return np.array([vals[k] for k in PARAMS], dtype=float)

    counter = {"n": 0}

    def make_fun(d: _BranchDynamics, p: np.ndarray):
        def fun(t, y):
            counter["n"] += 1
            return np.asarray(d.rhs(y, p)).ravel()

        def jac(t, y):
            return np.asarray(d.jac(y, p))

        return fun, jac

    t0, y0 = 0.0, np.array([0.0, v_in, 0.0])
    x_m = 0.0
    phase = "compression"      # compression | restitution | reloading
    events = [ContactEvent("touchdown", 0.0, 0.0, v_in)]
    ts, ys, fs = [], [], []
    exited = exit_at_surface = False
    t_xm = math.nan

    for _ in range(max_phases):
        branch = "compression" if phase == "compression" else "restitution"
        d = dyn[branch]
        p = pvec(x_m)
        fun, jac = make_fun(d, p)
        ev_names: list[str] = []
        ev_funs = []
        if phase == "compression":
            ev_funs.append(_event(lambda t, y: y[1] + v_eps, True, -1.0))
            ev_names.append("max_compression")
        elif phase == "restitution":
            ev_funs.append(_event(lambda t, y: y[0], True, -1.0))
            ev_names.append("exit")
            ev_funs.append(_event(lambda t, y, d=d, p=p: float(d.raw_force(y, p)),
                                  law.ends_at_zero_force, -1.0))
            ev_names.append("exit" if law.ends_at_zero_force else "pull_start")
            ev_funs.append(_event(lambda t, y: y[1] - v_eps, True, 1.0))
            ev_names.append("reversal")
        else:  # reloading: moving in again, below the deepest point
            ev_funs.append(_event(lambda t, y, x_m=x_m: y[0] - x_m, True, 1.0))
            ev_names.append("reloaded")
            ev_funs.append(_event(lambda t, y: y[1] + v_eps, True, -1.0))
            ev_names.append("max_compression")
        kwargs = {"jac": jac} if method in ("LSODA", "Radau", "BDF") else {}
        try:
            sol = solve_ivp(fun, (t0, t_max), y0, method=method, rtol=rtol, atol=atol,
                            events=ev_funs, dense_output=True, **kwargs)
        except ValueError as err:  # event location on round-off
            raise RuntimeError(f"impact integration failed in {phase}: {err}") from err
        if sol.status == -1:
            raise RuntimeError(f"impact integration failed in {phase}: {sol.message}")
        t_end = sol.t[-1]
        grid = np.union1d(np.linspace(t0, t_end, samples), sol.t)
        yg = sol.sol(grid)
        yg[:, 0], yg[:, -1] = sol.y[:, 0], sol.y[:, -1]
        if ts:  # the first sample repeats the last one of the previous phase
            grid, yg = grid[1:], yg[:, 1:]
        ts.append(grid)
        ys.append(yg)
        fs.append(np.asarray(d.force.map(grid.size)(yg, np.tile(p[:, None], grid.size))).ravel())
        # pull_start events (non-terminal) are recorded, terminal ones switch phase
        for name, te, ye in zip(ev_names, sol.t_events, sol.y_events):
            if name == "pull_start" and not law.ends_at_zero_force:
                for tk, yk in zip(te, ye):
                    events.append(ContactEvent(name, float(tk), float(yk[0]), float(yk[1])))
        if sol.status != 1:  # reached t_max in contact: the mass settled
            break
        hit = min((float(te[0]), k) for k, te in enumerate(sol.t_events)
                  if len(te) and ev_funs[k].terminal)
        k = hit[1]
        name = ev_names[k]
        yk = sol.y_events[k][0]
        t0, y0 = hit[0], np.array(yk, dtype=float)
        events.append(ContactEvent(name, t0, float(yk[0]), float(yk[1])))
        if name == "max_compression":
            if yk[0] >= x_m:
                x_m = float(yk[0])
                t_xm = t0
            phase = "restitution"
        elif name == "reversal":
            phase = "reloading"
        elif name == "reloaded":
            y0[0] = x_m
            phase = "compression"
        else:  # exit
            exited = True
            # at the surface: the depth event, or a zero force there (lambda_r = lambda_c)
            exit_at_surface = k == 0 or abs(yk[0]) <= 1e-12 * x_m
            break

    t = np.concatenate(ts)
    y = np.concatenate(ys, axis=1)
    force = np.concatenate(fs)
    if exited and exit_at_surface:
        y[0, -1] = 0.0  # the event root, up to rounding
        force[-1] = float(d.force(y[:, -1], p))
    elif exited:
        force[-1] = 0.0  # contact ended at F = 0 (eq. 18), up to rounding
    x_end, v_end, work = (float(v) for v in y[:, -1])
    if math.isnan(t_xm):  # no turning point: the mass crept to rest, deepest at the end
        x_m = float(np.max(y[0]))
    e_lost = 0.5 * m * (v_in ** 2 - v_end ** 2) + m * gc * x_end
    return ImpactResult(
        law=law.name, soil=soil, experiment=experiment,
        t=t, depth=y[0], velocity=y[1], force=force,
        impact_velocity=v_in,
        exit_velocity=v_end if exited else math.nan,
        restitution=-v_end / v_in if exited else 0.0,
        max_depth=x_m, final_depth=x_end,
        energy_dissipated=e_lost, contact_work=work,
        energy_balance_error=abs(e_lost - work),
        max_force=float(np.max(force)), min_force=float(np.min(force)),
        t_max_compression=t_xm, contact_duration=float(t[-1]),
        fall_time=experiment.fall_time, exited=exited, events=tuple(events),
        rhs_evaluations=counter["n"],
    )


@dataclass(frozen=True)
class RepeatedDrops:
    """Drops on one spot of a soil with memory.

    Attributes
    ----------
    results : tuple of ImpactResult
        One per impact, depths measured from the surface that impact met.
    spots : tuple of SpotState
        State of the spot before each impact and after the last (len + 1).
    """

    results: tuple[ImpactResult, ...]
    spots: tuple[SpotState, ...]


def simulate_repeated_drops(soil: Soil, count: int, experiment: DropExperiment | None = None,
                            **kwargs) -> RepeatedDrops:
    """Drop the mass ``count`` times from the same release point on one spot.

    Each impact uses the shape-deformation ratios the soil's memory law
    (eq. 19-21) gives for that impact; the surface sinks by each final depth,
    so the next fall is that much longer.  ``kwargs`` go to :func:`simulate_impact`.
    """
    experiment = DropExperiment() if experiment is None else experiment
    spot = soil.spot()
    results, spots = [], [spot]
    for _ in range(int(count)):
        drop = DropExperiment(experiment.mass, experiment.height + spot.surface, experiment.gravity,
                              experiment.gravity_in_contact, experiment.initial_velocity)
        res = simulate_impact(soil.with_lambdas(spot), "shape-deformation", drop, **kwargs)
        results.append(res)
        spot = soil.after_impact(spot, res.final_depth)
        spots.append(spot)
    return RepeatedDrops(tuple(results), tuple(spots))
