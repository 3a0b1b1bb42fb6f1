"""Periodic quadruped gaits of the sagittal or coronal virtual-leg model as a multiphase NLP.

Seed 001, section 5.4 (eq. 22-25), reading in ``shared/spec/quadruped.md``: the
seed's optimisation of desired speed, apex height, initial state, stiffness,
leg length and hip distance becomes a direct-collocation problem.  The
"initial conditions" are the free periodic states of the stride, the desired
speed and apex height are gait constraints, and k, l0, d are design variables
(or fixed).

Notation
--------
Model: :func:`~spacegaits_ocp.models.quadruped_sagittal.sagittal_model`, states
per phase as listed there (body x, y, theta and the airborne legs' angles, then
rates), inputs tau = (tau_rear, tau_front) [N m], parameters p (19,) of
:class:`~spacegaits_ocp.models.quadruped_sagittal.SagittalParameters`; or the
coronal model (:func:`~spacegaits_ocp.models.quadruped_coronal.coronal_model`:
z, y, psi, delta_left / delta_right, :class:`CoronalParameters`), addressed here
by the roles of :data:`~spacegaits_ocp.models.virtual_leg.PARAM_ROLES` (the text
below uses the sagittal names).  The coronal stride is laterally periodic
(L = 0); its forward speed v_f (out of the plane) only sets the distance
D = v_f T of the costs.  A soil enters as k_eq = k k_g / (k + k_g) and
c_eq = c c_g / (c + c_g) in p (the design variable stays the leg's k).
The stride is a cyclic phase sequence
(:data:`~spacegaits_ocp.transcription.quadruped.settings.SEQUENCES` or any list with
transitions in the model) transcribed by
:class:`~spacegaits_ocp.transcription.multiphase.MultiphaseOCP` (see its
Notation for T_j, X_j, p_j, L).  One rest length l0 serves both VLegs.

m_t = m + 2 m_l total mass [kg]; W = m_t g [N]; g_n = g cos(phi) [m/s^2];
T = sum_j T_j stride time [s]; L stride length [m]; v = L / T mean speed [m/s];
D = L (sagittal) or v_f T (coronal) the distance of the costs [m];
P_i = tau_i (gamma_i_dot - theta_dot) hip power [W] (the phase grids' integrand,
at the collocation points).

Decision vector, in order (block names): ``k`` [N/m], ``l0`` [m], ``d`` [m]
(design free only), then the stride's blocks (``durations`` (n,),
``stride_length``, ``cyclic_params``, per phase ``<j>_<name>.X/.Xc/.U/.A0``),
then for the seed cost, per phase, ``<j>_<name>.tau_pos`` / ``.tau_neg`` (2, N_j)
[N m] and ``.abs_torque_integral`` (1, N_j) [N m s] (the running integral of
sum |tau| over the stride, interval by interval), and last ``mean_abs_torque``
(1,) [N m]; for J2 / J3 instead, per phase, ``<j>_<name>.power_pos`` /
``.power_neg`` (2, N_j d) [W].  (A design variable listed in ``fixed_design``
keeps its block, with equal bounds.)

Constraints
-----------
* stance legs, at every collocation point and interval start: axial force
  ``F = k (l0 - l) - c ldot >= 0`` and the friction cone
  ``mu F_n -/+ F_t >= 0`` (model outputs ``leg_force_*``, ``friction_margin_*``);
* airborne legs (``clearance``): foot height above the terrain
  ``touchdown_*(x, p) >= 0``, except in the phase right after the leg's
  lift-off, where ``touchdown_*(x, p) >= touchdown_*(x_j(0), p_j)``: at zero axial
  force ``k (l0 - l) = c ldot`` the leg is shorter than l0 (it extends, and
  F >= 0 since touchdown at l0 keeps l <= l0), the massless prismatic part snaps
  back to l0, so the foot starts ``(l0 - l) cos gamma`` below the ground and
  must only not sink further (with c = 0 that floor is 0);
* touchdown at the end of a phase: ``touchdown_<leg>(x_j(T_j), p_j) = 0`` (foot on
  the terrain with the leg at l0; the map then puts the foot into p_post);
* lift-off at the end of a phase: ``liftoff_<leg>(x_j(T_j), p_j) = 0`` (zero axial force);
* mean speed ``L = v_des T`` (or ``v_min T <= L <= v_max T``);
* apex: in flight phase ``a`` the CoM is ballistic, its apex height is
  ``y_c(0) + vy_c(0)^2 / (2 g_n)`` reached at ``vy_c(0) / g_n`` in ``[0, T_a]``;
  apex = h_des (or free) and ``l0 + 0.01 <= apex <= l0 + 0.10`` (seed eq. 24);
  the CoM height stays at or below the apex at every collocation point and
  interval start of the stride (the apex is the stride's highest point);
* take-off speed ``|v_c| <= v_escape`` at the start of every flight (``escape_limit``);
* ``symmetric``: T_j = T_{j + n/2} (mirrored half strides).

How the path constraints are written (the same feasible set, without degenerate
rows; :meth:`QuadrupedGaitOCP._state_point_columns`):

* rows of the state alone (axial force, clearance, CoM height) once per distinct
  state: with Radau the start of interval k > 0 is the last collocation point of
  interval k - 1 (the friction rows also read xdot and u, and stay at every point);
* not at the points where such a row is an equality of the list above
  (``F >= 0`` at a lift-off, clearance at a touchdown) or a tautology (the
  lift-off floor at x_j(0), ``apex - y_c = vy_c^2 / (2 g_n)`` at x_a(0));
* at a lift-off point F = 0, the ground force is F_perp n (n normal to the leg)
  and the cone ``mu F_n >= |F_t|`` leaves F_perp = 0 for a leg within
  atan(1 / mu) of the normal (51 deg for mu = 0.8): the pair of cone rows there
  has no interior (unbounded multipliers, an indefinite Hessian) and is written
  as the equality ``F_t = 0`` (group ``<j>_<name>.liftoff_tangential_<leg>``),
  which also excludes a lift-off with a perpendicular foot force at a leg more
  than atan(1 / mu) from the normal.

Collocation rows are time-scaled (``h residual = 0``, see
:meth:`~spacegaits_ocp.transcription.collocation.PhaseGrid.interval_function`), scaled
by the default guess's stride time T_typ as ``T_typ fractions[k] residual_scale``.

Costs
-----
``seed``: (1/T int sum_i |tau_i| dt)^2 [N^2 m^2], the seed's (mean torque)^2,
exact through slacks tau = tau_pos - tau_neg, tau_pos, tau_neg >= 0 per
interval (tau is constant on each interval, so the integral is the sum of
h_k (tau_pos + tau_neg)); ``J1``: 1 / (m_t g L) int sum_i tau_i^2 dt [N m s]
(motor heat per weight and distance, as the biped's J1, with L -> D); ``J2``:
1 / (W D) int sum_i |P_i| dt [-] (mechanical cost of transport, exact through
slacks P = P_pos - P_neg at the collocation points, as :mod:`spacegaits_ocp.transcription.costs`);
``J3`` = gamma J1 + J2.  Every cost is evaluated on every solution.
"""

from __future__ import annotations

import dataclasses
import time

import casadi as ca
import numpy as np

from spacegaits_ocp.bodies import get_body
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.contact import series
from spacegaits_ocp.models.quadruped_3d import Quadruped3DParameters, quadruped_3d_model
from spacegaits_ocp.models.quadruped_coronal import CoronalParameters, coronal_model
from spacegaits_ocp.models.quadruped_sagittal import SagittalParameters, sagittal_model
from spacegaits_ocp.models.virtual_leg import VirtualLegModel
from spacegaits_ocp.transcription.clearance import clearance_profile
from spacegaits_ocp.transcription.collocation import CollocationScheme, GridScales
from spacegaits_ocp.transcription.costs import heat_integral
from spacegaits_ocp.transcription.multiphase import MultiphaseOCP, PhaseSetup
from spacegaits_ocp.transcription.nlp import NLP, WARM_OPTIONS, NLPResult
from spacegaits_ocp.transcription.quadruped.guess import (
    GuessShape,
    default_shape,
    guess_from_result,
    guess_from_shape,
    random_shape,
    shape_durations,
)
from spacegaits_ocp.transcription.quadruped.result import QuadrupedGaitResult
from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings, mirrored_halves

#: Parameter roles folded into the compiled interval Functions as constants: the robot's
#: mass properties and friction.  Design (stiffness, damping, rest lengths, half distance),
#: environment (gravity, incline, terrain) and the feet stay inputs, so that one library
#: per phase serves every design, body, slope and mesh of the same robot.
FOLDED_ROLES = ("body_mass", "body_inertia", "roll_inertia", "yaw_inertia", "leg_mass", "leg_inertia", "leg_com",
                "friction")


def _sym(fn: ca.Function):
    return [ca.SX.sym(n, fn.size1_in(i)) for i, n in enumerate(fn.name_in())]


def _com_function(ph) -> ca.Function:
    """``com_state(x, p) -> (com, com_velocity)`` of a phase (SX; (2,) each in a plane, (3,) in 3D)."""
    x, p = ca.SX.sym("x", ph.nx), ca.SX.sym("p", ph.np)
    out = ph.outputs(x=x, xdot=ca.SX.zeros(ph.nx), u=ca.SX.zeros(ph.nu), p=p)
    fn = ca.Function(f"{ph.name}_com_state", [x, p], [out["com"], out["com_velocity"]], ["x", "p"],
                     ["com", "com_velocity"])
    return fn


class QuadrupedGaitOCP:
    """The quadruped's periodic-gait NLP (sagittal or coronal virtual-leg model).

    Parameters
    ----------
    settings : QuadrupedGaitSettings
    params : SagittalParameters or CoronalParameters, optional
        Physical constants (Table 3 defaults); g is replaced by the body's gravity
        (or ``settings.gravity``), the inclination by ``settings.slope`` when set,
        and k, l0, d are ignored when the design is free.
    model : VirtualLegModel, optional
    source : str
        Where the settings came from (for :class:`InputError`).
    """

    def __init__(self, settings: QuadrupedGaitSettings | None = None, params: SagittalParameters | None = None,
                 model: VirtualLegModel | None = None, source: str = "command line"):
        self.settings = settings or QuadrupedGaitSettings()
        self.source = source
        self.settings.validate(source)
        kind = self.settings.model
        builders = {"coronal": (coronal_model, CoronalParameters), "3d": (quadruped_3d_model, Quadruped3DParameters)}
        build_model, params_cls = builders.get(kind, (sagittal_model, SagittalParameters))
        self.model = model or build_model()
        #: the planar models' PlaneLayout (names of coordinates and legs), None in 3D
        self.layout = getattr(self.model, "layout", None)
        self.sequence = self.settings.sequence(self.model, source)
        self.body = get_body(self.settings.body, source=source)
        base = params or params_cls()
        g = self.settings.gravity if self.settings.gravity is not None else self.body.g
        changes = {self.role("gravity"): g}
        if self.settings.slope is not None:
            changes[self.role("incline")] = float(self.settings.slope)
        self.params = dataclasses.replace(base, **changes)
        self.scheme = CollocationScheme.make(self.settings.scheme, self.settings.degree)
        self.phases = [self.model.phase(n) for n in self.sequence]
        self.transitions = [self.model.transition(a, self.sequence[(j + 1) % len(self.sequence)])
                            for j, a in enumerate(self.sequence)]
        self.names = list(type(self.params).field_names())
        self.nlp = NLP()
        self._solver_built = False
        t0 = time.perf_counter()
        self._build()
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ sizes
    def intervals(self, name: str) -> int:
        iv = self.settings.intervals
        n = int(iv.get(name, 8)) if isinstance(iv, dict) else int(iv)
        if n < 1:
            raise InputError(self.source, "intervals", n, ">= 1")
        return n

    @property
    def weight(self) -> float:
        """W = m_t g [N]."""
        return self.params.total_mass * self.value("gravity")

    @property
    def coronal(self) -> bool:
        return self.settings.model == "coronal"

    @property
    def three_d(self) -> bool:
        return self.settings.model == "3d"

    def role(self, role: str) -> str:
        """Parameter name of a role of :data:`~spacegaits_ocp.models.virtual_leg.PARAM_ROLES`."""
        return self.model.role(role)

    def value(self, role: str) -> float:
        """Numeric value of a parameter role in :attr:`params`."""
        return float(getattr(self.params, self.role(role)))

    def foot_param(self, leg: str, axis: str) -> str:
        """Name of a stance foot's coordinate (axis ``"h"`` along, ``"v"`` normal to the slope)."""
        names = self.model.foot_params(leg)
        return names[0] if axis == "h" else names[-1]

    def equivalent(self, k, c):
        """Leg in series with the linearised ground (identity on rigid ground)."""
        if self.settings.ground_compliance is None:
            return k, c
        kg, cg = self.settings.ground_compliance
        return series(k, kg), series(c, cg)

    def state_role(self, name: str) -> str:
        """``horizontal``, ``lateral`` (3D), ``vertical``, ``angle`` or ``leg`` for a coordinate name
        (rates: the coordinate's role)."""
        return self.model.coordinate_role(name)

    def _pidx(self, name: str) -> int:
        return self.names.index(name)

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        s, par, nlp = self.settings, self.params, self.nlp
        W = self.weight
        g_n = self.value("gravity") * np.cos(self.value("incline"))
        self.g_n = g_n
        if s.design == "free":
            k0, l00, d0 = s.design_start

            def bounds(name, b, v):
                return (v, v) if name in s.fixed_design else b

            k = nlp.variable("k", 1, *bounds("k", s.stiffness_bounds, k0), k0, scale=1e3)
            l0 = nlp.variable("l0", 1, *bounds("l0", s.rest_length_bounds, l00), l00, scale=0.1)
            d = nlp.variable("d", 1, *bounds("d", s.half_distance_bounds, d0), d0, scale=0.1)
        else:
            k, l0, d = ca.MX(par.k), ca.MX(self.value("rest_length_a")), ca.MX(self.value("half_distance"))
        self.k_sym, self.l0_sym, self.d_sym = k, l0, d
        entries = [ca.MX(v) for v in par.to_vector()]
        k_eq, c_eq = self.equivalent(k, ca.MX(par.c))
        entries[self._pidx("k")] = k_eq
        entries[self._pidx("c")] = c_eq
        if s.design == "free":  # fixed: the parameters' own values (the second l0 may differ)
            entries[self._pidx(self.role("rest_length_a"))] = l0
            entries[self._pidx(self.role("rest_length_b"))] = l0
            entries[self._pidx(self.role("half_distance"))] = d
        p = ca.vertcat(*entries)

        self.apex_index = self._apex_index()
        l0_typ = float(s.design_start[1]) if s.design == "free" else self.value("rest_length_a")
        tau_scale = max(0.1 * W * l0_typ, 1e-6)
        self.tau_scale = tau_scale
        v_typ = 0.2 if self.coronal else (s.speed if s.speed is not None else 1.0)
        setups = []
        self._path_rows = []
        # one time scale for the stride: the time-scaled collocation rows h_k res of every
        # phase are scaled by T_typ fractions[k] res_scale, T_typ the default guess's stride
        # time (h in seconds left the long flights of the Itokawa hop badly scaled, one
        # scale per phase took the Earth bound at N = 20 from 85 to 128 iterations)
        typical = self.shape_durations(self.default_shape())
        for j, ph in enumerate(self.phases):
            if s.fractions is not None and j in s.fractions:
                fr = np.asarray(s.fractions[j], float)
            else:
                N = self.intervals(ph.name)
                fr = np.full(N, 1.0 / N)
            path, rows = self._path_function(ph)
            self._path_rows.append(rows)
            setups.append(PhaseSetup(
                fractions=fr, duration_bounds=s.duration_bounds, duration_init=0.1,
                x_bounds=self._state_bounds(ph), u_bounds=self._input_bounds(ph), path=path,
                integrand=self.power_function(ph), scales=self._scales(ph, v_typ, tau_scale),
                duration_scale=float(np.sum(typical))))
        shift_params = tuple(self.foot_param(leg, "h") for leg in self.model.legs)
        # coronal: laterally periodic (no net sideways travel), L = 0
        L_bounds = (0.0, 0.0) if self.coronal else (0.0, np.inf)
        p_constant = np.full(len(self.names), np.nan)
        for role in FOLDED_ROLES:
            if self.model.has_role(role):
                p_constant[self._pidx(self.role(role))] = self.value(role)
        #: (np,) the constants folded into the interval Functions (NaN: an input)
        self.p_constant = p_constant
        ocp = MultiphaseOCP.build(nlp, self.phases, [t.map for t in self.transitions], self.scheme, setups, p,
                                  shift_state=self.phases[0].state_names[0], shift_params=shift_params,
                                  stride_length_bounds=L_bounds, stride_length_init=0.0 if self.coronal else 0.2,
                                  stride_length_scale=0.2, p_constant=p_constant,
                                  compile=s.compile == "auto", time_scaled=True)
        self.ocp = ocp
        T, L = ocp.stride_time, ocp.stride_length
        self.T_sym, self.L_sym = T, L
        #: distance the costs are normalised by [m]: the stride length, or (coronal) the
        #: out-of-plane forward travel speed * T
        D = s.speed * T if self.coronal else L
        self.D_sym = D

        # ----- apex of the CoM in one flight phase (ballistic), the stride's highest CoM point
        self.apex_sym = None
        if self.apex_index is not None:
            a = self.apex_index
            out = _com_function(self.phases[a])(x=ocp.x_start(a), p=ocp.params[a])
            vert = self.model.vertical_axis
            yc, vyc = out["com"][vert], out["com_velocity"][vert]
            apex = yc + vyc**2 / (2 * g_n)
            self.apex_sym = apex
            nlp.constraint("apex.rising", vyc, 0, np.inf)
            nlp.constraint("apex.within_flight", g_n * ocp.durations[a] - vyc, 0, np.inf)
            if s.apex_height is not None:
                nlp.constraint("apex.height", apex - s.apex_height, 0, 0, scale=0.01)
            lo, hi = s.apex_above_rest_length
            nlp.constraint("apex.above_rest_length", apex - l0, lo, hi, scale=0.01)

        # ----- path constraints and clearance floors
        for j, (ph, grid, groups) in enumerate(zip(self.phases, ocp.grids, self._path_rows)):
            pre = ocp.prefix(j)
            g = grid.path_values
            just_lifted = self.lifted_into(j)
            tr = self.transitions[j]
            cols = self._state_point_columns(grid)
            path = ocp.setups[j].path
            x_only = np.ones(path.size1_out(0), dtype=bool) if path is not None else np.zeros(0, dtype=bool)
            for name in ("xdot", "u"):
                if path is not None:
                    x_only &= np.diff(path.jac_sparsity(0, path.index_in(name)).T.colind()) == 0
            for kind, leg, rows in groups:
                if kind == "friction":
                    self._normal_force_rows(j, leg, grid, g[rows, :])
                if kind == "friction" and tr.event == "liftoff" and leg in tr.legs:
                    # At lift-off the axial force is 0 (liftoff_<leg> = 0): the ground force
                    # is F_perp n, and mu F_n >= |F_t| becomes mu F_perp sin(gamma) >=
                    # |F_perp| cos(gamma), i.e. F_perp = 0 for |gamma| < atan(1 / mu): a pair
                    # of inequalities with no interior (IPOPT's multipliers of the pair grow
                    # without bound).  That point's pair is written as the equality it
                    # reduces to, F_t = (margin_2 - margin_1) / 2 = 0.
                    others = [c for c in range(g.shape[1]) if c != cols["end"]]
                    nlp.constraint(f"{pre}.{kind}_{leg}", self._with_margin(f"{pre}.{kind}_{leg}", g[rows, others]),
                                   0, np.inf, scale=W)
                    ge = g[rows, cols["end"]]
                    # each pair of rows (mu F_n -/+ F_t along one tangent axis) gives F_t = 0
                    tangential = ca.vertcat(*[0.5 * (ge[i + 1] - ge[i]) for i in range(0, ge.shape[0], 2)])
                    nlp.constraint(f"{pre}.liftoff_tangential_{leg}", tangential, 0, 0, scale=W)
                    continue
                if kind == "friction":
                    nlp.constraint(f"{pre}.{kind}_{leg}", self._with_margin(f"{pre}.{kind}_{leg}", g[rows, :]),
                                   0, np.inf, scale=W)
                    continue
                if not np.all(x_only[rows]):
                    nlp.constraint(f"{pre}.{kind}_{leg}", g[rows, :], 0, np.inf, scale=W)
                    continue
                # rows of x alone: one column per distinct state (see _state_point_columns),
                # minus the points where the row is implied by an equality or is a tautology
                drop = set()
                if kind == "force" and tr.event == "liftoff" and leg in tr.legs:
                    drop.add(cols["end"])  # liftoff_<leg>(x_j(T_j)) = 0 is the same function
                if kind == "clearance" and leg not in just_lifted and tr.event == "touchdown" and leg in tr.legs:
                    drop.add(cols["end"])  # touchdown_<leg>(x_j(T_j)) = 0 is the same function
                if kind == "clearance" and leg in just_lifted:
                    drop.add(cols["start"])  # the floor is its own value at x_j(0): 0 >= 0
                if kind == "com_height" and j == self.apex_index:
                    drop.add(cols["start"])  # apex - y_c(x_a(0)) = vy_c(0)^2 / (2 g_n) >= 0
                keep = [c for c in cols["columns"] if c not in drop]
                gv = g[rows, keep]
                if kind == "force":
                    nlp.constraint(f"{pre}.{kind}_{leg}", gv, 0, np.inf, scale=W)
                elif kind == "com_height":
                    nlp.constraint(f"{pre}.com_below_apex", self.apex_sym - gv, 0, np.inf, scale=0.01)
                else:
                    floor = self._clearance_floor(j, leg, grid, keep)
                    if leg in just_lifted:
                        floor = floor + ph.touchdown(x=ocp.x_start(j), p=ocp.params[j])[f"touchdown_{leg}"]
                    nlp.constraint(f"{pre}.clearance_{leg}", gv - floor, 0, np.inf, scale=0.01)

        # ----- events at the phase ends
        for j, tr in enumerate(self.transitions):
            ph, xe, pj = self.phases[j], ocp.x_end(j), ocp.params[j]
            pre = ocp.prefix(j)
            if tr.event == "touchdown":
                out = ph.touchdown(x=xe, p=pj)
                for leg in tr.legs:
                    nlp.constraint(f"{pre}.touchdown_{leg}", out[f"touchdown_{leg}"], 0, 0, scale=0.01)
            else:
                out = ph.liftoff(x=xe, p=pj)
                for leg in tr.legs:
                    nlp.constraint(f"{pre}.liftoff_{leg}", out[f"liftoff_{leg}"], 0, 0, scale=W)

        # ----- symmetric half strides
        if s.symmetric:
            mirrored_halves(self.model, self.sequence, self.source, key="symmetric")
            half = len(self.sequence) // 2
            nlp.constraint("symmetric_durations", ocp.durations[:half] - ocp.durations[half:], 0, 0, scale=0.01)

        # ----- 3D: the problem is invariant to a sideways translation; fixing y(0) removes it
        if self.three_d:
            nlp.constraint("lateral_gauge", ocp.x_start(0)[self.phases[0].state_names.index("y")], 0, 0, scale=0.05)

        # ----- mean speed (the coronal plane's speed is out of the plane: no constraint)
        if self.coronal:
            pass
        elif s.speed is not None:
            nlp.constraint("speed", L - s.speed * T, 0, 0, scale=0.1)
        else:
            nlp.constraint("speed.min", L - s.speed_bounds[0] * T, 0, np.inf, scale=0.1)
            nlp.constraint("speed.max", s.speed_bounds[1] * T - L, 0, np.inf, scale=0.1)

        # ----- take-off speed below the escape velocity
        if s.escape_limit:
            v_esc = self.body.escape_velocity
            for j, ph in enumerate(self.phases):
                if ph.stance_legs:
                    continue
                vc = _com_function(ph)(x=ocp.x_start(j), p=ocp.params[j])["com_velocity"]
                nlp.constraint(f"{ocp.prefix(j)}.takeoff_speed", ca.sumsqr(vc), 0, v_esc**2,
                               scale=max(v_esc**2, 1e-12))

        # ----- costs
        heat = 0
        abs_int = 0
        abs_exact = 0
        abs_power = 0
        abs_power_slack = 0
        power_scale = W * 0.1
        for j, grid in enumerate(ocp.grids):
            U, h = grid.U, grid.h
            heat = heat + heat_integral(grid)
            abs_exact = abs_exact + ca.sum2(h * ca.sum1(ca.fabs(U)))
            P = grid.integrand_values  # (2, N d) hip powers [W]
            abs_power = abs_power + ca.sum2(grid.weights * ca.sum1(ca.fabs(P)))
            if s.cost in ("J2", "J3") and not s.passive:
                pre = ocp.prefix(j)
                ppos = nlp.variable(f"{pre}.power_pos", P.shape, lb=0.0, scale=power_scale)
                pneg = nlp.variable(f"{pre}.power_neg", P.shape, lb=0.0, scale=power_scale)
                nlp.constraint(f"{pre}.power_split", P - (ppos - pneg), 0, 0, scale=power_scale)
                abs_power_slack = abs_power_slack + ca.sum2(grid.weights * ca.sum1(ppos + pneg))
            if s.cost == "seed" and not s.passive:
                pre = ocp.prefix(j)
                pos = nlp.variable(f"{pre}.tau_pos", U.shape, lb=0.0, scale=tau_scale)
                neg = nlp.variable(f"{pre}.tau_neg", U.shape, lb=0.0, scale=tau_scale)
                nlp.constraint(f"{pre}.tau_split", U - (pos - neg), 0, 0, scale=tau_scale)
                # running integral over the stride, interval by interval (no dense row: a
                # constraint touching every slack would force one Jacobian colour per slack)
                C = nlp.variable(f"{pre}.abs_torque_integral", (1, grid.N), 0.0, np.inf, 0.0,
                                 scale=tau_scale * 0.1)
                prev = ca.horzcat(abs_int, C[:, : grid.N - 1])
                nlp.constraint(f"{pre}.abs_torque_integral", C - prev - h * ca.sum1(pos + neg), 0, 0,
                               scale=tau_scale * 0.01)
                abs_int = C[:, grid.N - 1]
        seed_cost = (abs_exact / T) ** 2
        J1 = heat / (W * D)
        J2 = abs_power / (W * D)
        J3 = s.gamma * J1 + J2
        self.cost_exprs = {"seed": seed_cost, "J1": J1, "J2": J2, "J3": J3, "mean_abs_torque": abs_exact / T}
        if s.passive:
            objective = ca.MX(0)
        elif s.cost == "J2":
            objective = abs_power_slack / (W * D)
        elif s.cost == "J3":
            objective = s.gamma * J1 + abs_power_slack / (W * D)
        elif s.cost == "seed":
            # M = 1/T int sum |tau| dt as a variable: M T = int ..., objective M^2.  Squaring
            # the quadrature itself would couple every slack in a dense Hessian block
            # (IPOPT's Hessian 78 ms against 25 ms per evaluation on the bound).
            M = nlp.variable("mean_abs_torque", 1, 0.0, np.inf, 0.5, scale=tau_scale)
            nlp.constraint("mean_abs_torque", M * T - abs_int, 0, 0, scale=tau_scale * 0.1)
            objective = M**2
        else:
            objective = J1
        nlp.minimize(objective)
        nlp.objective_scale = 1.0
        self._declare_keys(T, L)
        extra = [self.apex_sym] if self.apex_sym is not None else []
        self._summary_fn = nlp.function(
            "quadruped_summary",
            ca.vertcat(seed_cost, J1, abs_exact / T, T, L, k, l0, d, J2, J3, *extra))

    def _declare_keys(self, T, L) -> None:
        """Which problem-file values move which bounds and constraints (the multipliers in the
        file's terms, :meth:`~spacegaits_ocp.transcription.nlp.NLP.sensitivities`)."""
        s, nlp = self.settings, self.nlp
        groups = {name for name, _, _ in nlp.constraint_groups()}
        if s.design == "free":
            for var, unit in (("k", "N/m"), ("l0", "m"), ("d", "m")):
                if var not in s.fixed_design:
                    nlp.key_bound(f"design.{var}_min", var, 1.0, 0.0, unit)
                    nlp.key_bound(f"design.{var}_max", var, 0.0, 1.0, unit)
        if not s.passive:
            for j in range(len(self.phases)):
                nlp.key_bound("actuators.torque_max", f"{self.ocp.prefix(j)}.U", -s.use_max, s.use_max, "N m")
                nlp.key_bound("actuators.use_max", f"{self.ocp.prefix(j)}.U", -s.torque_max, s.torque_max, "-")
        nlp.key_bound("gait.duration_min", "durations", 1.0, 0.0, "s")
        nlp.key_bound("gait.duration_max", "durations", 0.0, 1.0, "s")
        if "speed" in groups:
            nlp.key_expression("gait.speed", "speed", -T, "m/s")
        if "speed.min" in groups:
            nlp.key_expression("gait.speed_min", "speed.min", -T, "m/s")
            nlp.key_expression("gait.speed_max", "speed.max", T, "m/s")
        if "apex.height" in groups:
            nlp.key_expression("gait.apex_height", "apex.height", -1.0, "m")
        if "apex.above_rest_length" in groups:
            nlp.key_bound("gait.apex_above_l0_min", "apex.above_rest_length", 1.0, 0.0, "m")
            nlp.key_bound("gait.apex_above_l0_max", "apex.above_rest_length", 0.0, 1.0, "m")

    def _with_margin(self, group: str, rows):
        """The friction rows of a stance leg, pairs (mu F_n - F_t, mu F_n + F_t) (2 per tangent axis,
        n columns), of the model's mu, as the rows of mu_margin * mu (``gait.mu_margin``): with
        F_n = (r1 + r2) / (2 mu) and F_t = (r2 - r1) / 2 a pair becomes a r1 + b r2 and b r1 + a r2,
        a = (m + 1) / 2, b = (m - 1) / 2.  Records how ``gait.mu_margin`` and ``robot.friction``
        enter ``group``."""
        m, mu = self.settings.mu_margin, self.value("friction")
        a, b = 0.5 * (m + 1.0), 0.5 * (m - 1.0)
        mu_fn = 0.5 * (rows[0, :] + rows[1, :])  # mu F_n [N]
        n_rows = rows.shape[0]
        self.nlp.key_expression("gait.mu_margin", group, ca.vec(ca.repmat(mu_fn, n_rows, 1)), "-")
        self.nlp.key_expression("robot.friction", group, ca.vec(ca.repmat(m * mu_fn, n_rows, 1) / mu), "-")
        if m == 1.0:
            return rows
        return ca.vertcat(*[ca.vertcat(a * rows[i, :] + b * rows[i + 1, :], b * rows[i, :] + a * rows[i + 1, :])
                            for i in range(0, n_rows, 2)])

    def normal_force_window(self, j: int, leg: str, fractions: np.ndarray) -> np.ndarray:
        """Mask of the phase-time fractions ``fractions`` of phase j at which a stance leg's normal
        force must reach ``gait.normal_force_min``: all, except the fraction ``normal_force_edge``
        of the phase after the leg's touchdown (when it touches down at the phase's start) and
        before its lift-off (when it lifts off at the phase's end)."""
        e = self.settings.normal_force_edge
        mask = np.ones(len(fractions), dtype=bool)
        before, after = self.transitions[j - 1], self.transitions[j]
        if before.event == "touchdown" and leg in before.legs:
            mask &= fractions >= e
        if after.event == "liftoff" and leg in after.legs:
            mask &= fractions <= 1.0 - e
        return mask

    def _normal_force_rows(self, j: int, leg: str, grid, rows) -> None:
        """F_n >= normal_force_min m_t g at the points of :meth:`normal_force_window` (group
        ``<phase>.normal_force_<leg>``); F_n = (r1 + r2) / (2 mu) from the model's friction rows."""
        n_min = self.settings.normal_force_min
        if n_min <= 0.0:
            return
        cols = np.flatnonzero(self.normal_force_window(j, leg, grid.path_point_fractions()))
        if cols.size == 0:
            return
        fn = (rows[0, cols] + rows[1, cols]) / (2.0 * self.value("friction"))
        group = f"{self.ocp.prefix(j)}.normal_force_{leg}"
        self.nlp.constraint(group, fn, n_min * self.weight, np.inf, scale=self.weight)
        self.nlp.key_bound("gait.normal_force_min", group, self.weight, 0.0, "-")

    def swing_of(self, j: int, leg: str) -> tuple[list[int], int]:
        """The phases of the swing of ``leg`` (airborne in phase j) in stride order, from the
        phase after its lift-off to the one that ends in its touchdown, and j's place in it."""
        n = len(self.phases)
        first = j
        while leg in self.phases[(first - 1) % n].airborne_legs and (first - 1) % n != j:
            first -= 1
        run = [first % n]
        while leg in self.phases[(run[-1] + 1) % n].airborne_legs and (run[-1] + 1) % n != first % n:
            run.append((run[-1] + 1) % n)
        return run, run.index(j)

    def swing_fraction(self, j: int, leg: str, fractions, durations):
        """s in [0, 1], the fraction of the swing of ``leg`` (airborne in phase j) elapsed at the
        phase-time fractions ``fractions`` of phase j, from the phase ``durations`` [s] (numbers,
        or the NLP's symbolic durations)."""
        run, i = self.swing_of(j, leg)
        before = sum(durations[r] for r in run[:i])
        total = sum(durations[r] for r in run)
        return (before + fractions * durations[j]) / total

    def _clearance_floor(self, j: int, leg: str, grid, columns):
        """The clearance profile (``gait.clearance_height``) at the path columns ``columns`` of
        phase j, over the leg's swing (symbolic in the durations), or 0."""
        h = self.settings.clearance_height
        if h <= 0.0:
            return 0.0
        s_sw = self.swing_fraction(j, leg, ca.DM(grid.path_point_fractions()[columns]).T, self.ocp.durations)
        self.nlp.key_expression("gait.clearance_height", f"{self.ocp.prefix(j)}.clearance_{leg}",
                                -ca.vec(clearance_profile(1.0, s_sw)), "m")
        return clearance_profile(h, s_sw)

    def power_function(self, ph) -> ca.Function:
        """``power(x, xdot, u, p) -> l`` (2,): hip powers tau_i (gamma_i_dot - theta_dot) [W]."""
        x, xdot, u, p = _sym(ph.outputs)
        out = ph.outputs(x=x, xdot=xdot, u=u, p=p)
        P = ca.vertcat(*[out[f"hip_power_{leg}"] for leg in self.model.legs])
        return ca.Function(f"{ph.name}_hip_power", [x, xdot, u, p], [P], ["x", "xdot", "u", "p"], ["l"])

    def _state_point_columns(self, grid) -> dict:
        """Columns of ``grid.path_values`` at distinct states, for path rows that depend on
        the state alone (leg force, clearance, CoM height).

        The path Function is evaluated at every collocation point and interval start (and,
        Legendre, interval end).  A row of x alone takes the same value at every point with
        the same state: with Radau the start of interval k > 0 is the last collocation
        point of interval k - 1, with Legendre the end of interval k is the start of
        interval k + 1.  Returns ``columns`` (one per distinct state, in grid order),
        ``start`` (the column at x_j(0)) and ``end`` (the column at x_j(T_j)).
        """
        N, d = grid.N, self.scheme.degree
        if self.scheme.end_is_collocated:
            npts = d + 1
            columns = [d] + [k * npts + i for k in range(N) for i in range(d)]
            return {"columns": sorted(columns), "start": d, "end": (N - 1) * npts + d - 1}
        npts = d + 2
        columns = [k * npts + i for k in range(N) for i in range(d + 1)] + [(N - 1) * npts + d + 1]
        return {"columns": sorted(columns), "start": d, "end": (N - 1) * npts + d + 1}

    def lifted_into(self, j: int) -> tuple[str, ...]:
        """Legs that lift off at the transition into phase j."""
        tr = self.transitions[j - 1]  # j = 0: the wrap
        return tr.legs if tr.event == "liftoff" else ()

    def _apex_index(self) -> int | None:
        flights = [j for j, ph in enumerate(self.phases) if not ph.stance_legs]
        a = self.settings.apex_phase
        if a is None:
            return flights[0] if flights else None
        if a not in flights:
            raise InputError(self.source, "apex_phase", a,
                             "the index of a flight phase in the sequence: " + ", ".join(map(str, flights)))
        return a

    def _state_bounds(self, ph) -> tuple[np.ndarray, np.ndarray]:
        lb, ub = [], []
        for n in ph.state_names:
            role = self.state_role(n)
            if n.endswith("_dot"):
                lb.append(-np.inf)
                ub.append(np.inf)
            elif role == "vertical":
                lb.append(0.0)
                ub.append(5.0)
            elif role == "angle":
                lb.append(-np.pi / 3)
                ub.append(np.pi / 3)
            elif role == "leg":
                lb.append(-np.pi / 2)
                ub.append(np.pi / 2)
            else:
                lb.append(-np.inf)
                ub.append(np.inf)
        return np.array(lb), np.array(ub)

    @property
    def massless_legs(self) -> bool:
        """m_l = I_l = 0: an airborne leg's angle has no inertia."""
        return self.value("leg_mass") == 0.0 and self.value("leg_inertia") == 0.0

    def _input_bounds(self, ph) -> tuple[np.ndarray, np.ndarray]:
        """Torque bounds of a phase.  Passive: tau = 0, except for the airborne legs
        of a massless-leg model, whose dynamics row already reads ``0 = tau`` (fixing
        those inputs too would leave that row with no variable, a degenerate
        equality that made IPOPT give up fixing variables and relax their bounds)."""
        t = np.full(ph.nu, self.settings.use_max * self.settings.torque_max)
        if self.settings.passive:
            t = np.array([self.settings.torque_max if (self.massless_legs and leg in ph.airborne_legs) else 0.0
                          for leg in self.model.input_legs()])
        return -t, t

    def _scales(self, ph, v: float, tau_scale: float) -> GridScales:
        W = self.weight
        g = max(self.value("gravity"), 0.1)
        nq = ph.nq
        q_names = ph.state_names[:nq]
        x_sc, rate_sc, acc_sc, row_sc = [], [], [], []
        for n in q_names:
            role = self.state_role(n)
            if role == "horizontal":
                x_sc.append(0.2), rate_sc.append(max(v, 0.1)), acc_sc.append(g), row_sc.append(W)
            elif role == "lateral":
                x_sc.append(0.05), rate_sc.append(0.2), acc_sc.append(g), row_sc.append(W)
            elif role == "vertical":
                x_sc.append(0.3), rate_sc.append(0.5), acc_sc.append(g), row_sc.append(W)
            elif role == "angle":
                x_sc.append(0.2), rate_sc.append(1.0), acc_sc.append(10.0), row_sc.append(W * self.value("half_distance"))
            else:
                x_sc.append(0.5), rate_sc.append(3.0), acc_sc.append(30.0), row_sc.append(tau_scale)
        x = np.r_[x_sc, rate_sc]
        xdot = np.r_[rate_sc, acc_sc]
        residual = np.r_[rate_sc, row_sc]
        return GridScales(x=x, xdot=xdot, u=np.full(ph.nu, tau_scale), residual=residual)

    def _path_function(self, ph):
        """``path(x, xdot, u, p) -> g`` and its row groups ``(kind, leg, slice)``.

        Kinds: ``force`` (axial leg force [N]), ``friction`` (two rows
        ``mu F_n - F_t``, ``mu F_n + F_t`` [N]) per stance leg, ``clearance``
        (foot height above the terrain [m]) per airborne leg, ``com_height``
        (CoM height [m], bounded by the apex) when there is an apex constraint.
        """
        x, xdot, u, p = _sym(ph.outputs)
        out = ph.outputs(x=x, xdot=xdot, u=u, p=p)
        groups, vals = [], []

        def add(kind, leg, expr):
            start = sum(int(v.numel()) for v in vals)
            vals.append(expr)
            groups.append((kind, leg, slice(start, start + int(expr.numel()))))

        for leg in ph.stance_legs:
            add("force", leg, out[f"leg_force_{leg}"])
            add("friction", leg, out[f"friction_margin_{leg}"])
        if self.apex_index is not None:
            add("com_height", None, out["com"][self.model.vertical_axis])
        if self.settings.clearance and ph.airborne_legs:
            td = ph.touchdown(x=x, p=p)
            for leg in ph.airborne_legs:
                add("clearance", leg, td[f"touchdown_{leg}"])
        if not vals:
            return None, []
        fn = ca.Function(f"{ph.name}_gait_path", [x, xdot, u, p], [ca.vertcat(*vals)], ["x", "xdot", "u", "p"],
                         ["g"])
        return fn, groups

    # ------------------------------------------------------------- guesses
    def default_shape(self) -> GuessShape:
        """The default SLIP-like guess's knobs (:func:`~spacegaits_ocp.transcription.quadruped.guess.default_shape`)."""
        return default_shape(self)

    def random_shape(self, rng: np.random.Generator) -> GuessShape:
        """A seeded random variation of :meth:`default_shape`
        (:func:`~spacegaits_ocp.transcription.quadruped.guess.random_shape`)."""
        return random_shape(self, rng)

    def shape_durations(self, shape: GuessShape) -> np.ndarray:
        """(n,) phase durations [s] of the guess :meth:`guess` makes of ``shape``."""
        return shape_durations(self, shape)

    def guess(self, shape: GuessShape | None = None) -> np.ndarray:
        """Decision vector of a SLIP-like gait
        (:func:`~spacegaits_ocp.transcription.quadruped.guess.guess_from_shape`)."""
        return guess_from_shape(self, shape)

    def guess_from_result(self, res: QuadrupedGaitResult) -> np.ndarray:
        """Decision vector of this NLP from a solution of the same problem on another mesh
        (:func:`~spacegaits_ocp.transcription.quadruped.guess.guess_from_result`)."""
        return guess_from_result(self, res)

    # --------------------------------------------------------------- solve
    def ipopt_options(self, warm: bool = False) -> dict:
        """IPOPT options of :meth:`build_solver` (``warm``: of :meth:`build_warm_solver`).

        ``max_iter`` 1000; ``mumps_scaling`` 0: the NLP is scaled by its blocks' typical
        magnitudes already, and MUMPS' own scaling (default 77, recomputed at every
        factorisation) about doubled the linear-algebra time per iteration of the Earth
        bound (N = 20) and took it 152 iterations against 85; for a passive problem
        ``bound_relax_factor`` 0; ``warm``: a small initial barrier
        (:data:`~spacegaits_ocp.transcription.nlp.WARM_OPTIONS`).  ``settings.ipopt`` overrides them.
        """
        opts = {"max_iter": 1000, "mumps_scaling": 0}
        if warm:
            opts.update(WARM_OPTIONS)
        if self.settings.passive:
            # A feasibility problem (constant cost): keep the bounds exact.  On the
            # massless passive pronk IPOPT's default relaxation (1e-8) left it at
            # Solved_To_Acceptable_Level after 12 iterations; exact bounds: Solve_Succeeded in 11.
            opts["bound_relax_factor"] = 0.0
        opts.update(self.settings.ipopt)
        return opts

    def build_solver(self) -> float:
        """Create the IPOPT solver (MX graph, ``expand=False``; :meth:`ipopt_options`);
        returns its build time [s]."""
        t = self.nlp.build_solver(self.ipopt_options(), expand=False)
        self._solver_built = True
        self.build_time += t
        return t

    def build_warm_solver(self) -> float:
        """A second IPOPT solver (``"warm"``) with a small initial barrier, for guesses taken
        from a solution (:meth:`guess_from_result`); returns its build time [s]."""
        t = self.nlp.build_solver(self.ipopt_options(warm=True), expand=False, name="warm")
        self.build_time += t
        return t

    def solve(self, w0: np.ndarray | None = None, solver: str = "default") -> QuadrupedGaitResult:
        """Solve from ``w0`` (default: :meth:`guess`) with the named solver (``"warm"``:
        :meth:`build_warm_solver`)."""
        if not self._solver_built:
            self.build_solver()
        if solver == "warm" and "warm" not in self.nlp._solvers:
            self.build_warm_solver()
        w0 = self.guess() if w0 is None else w0
        res = self.nlp.solve(w0, solver=solver)
        return self.result(res)

    def result(self, res: NLPResult) -> QuadrupedGaitResult:
        vals = np.array(self._summary_fn(res.w)).ravel()
        seed_cost, J1, mean_abs, T, L, k, l0, d, J2, J3 = vals[:10]
        apex = float(vals[10]) if self.apex_sym is not None else None
        costs = {"seed": float(seed_cost), "J1": float(J1), "J2": float(J2), "J3": float(J3)}
        return QuadrupedGaitResult(
            sequence=list(self.sequence), success=res.success, status=res.status, iterations=res.iterations,
            solve_time=res.wall_time, build_time=self.build_time, durations=res.block("durations").ravel(),
            k=float(k), l0=float(l0), d=float(d), cost_name=self.settings.cost,
            cost=0.0 if self.settings.passive else costs[self.settings.cost], costs=costs,
            mean_abs_torque=float(mean_abs), stride_time=float(T), stride_length=float(L),
            speed=float(self.settings.speed if self.coronal else L / T), apex_height=apex, max_violation=res.max_violation,
            phases=self.ocp.values(res), nlp=res)

    def parameters(self, res: NLPResult | QuadrupedGaitResult) -> list[np.ndarray]:
        """(np,) numeric parameter vector of every phase (design values and feet in place)."""
        vals = res.phases if isinstance(res, QuadrupedGaitResult) else self.ocp.values(res)
        return [v.p for v in vals]


def solve_gait(settings: QuadrupedGaitSettings | None = None, params: SagittalParameters | None = None,
               seed: int | None = None, source: str = "command line") -> QuadrupedGaitResult:
    """Build and solve one quadruped gait.

    Parameters
    ----------
    settings : QuadrupedGaitSettings, optional
    params : SagittalParameters, optional
    seed : int, optional
        None: the default SLIP-like guess; an integer: a seeded random variation of it.
    """
    ocp = QuadrupedGaitOCP(settings, params, source=source)
    shape = ocp.default_shape() if seed is None else ocp.random_shape(np.random.default_rng(seed))
    return ocp.solve(ocp.guess(shape))


def solve_bound(settings: QuadrupedGaitSettings | None = None, params: SagittalParameters | None = None,
                seed: int | None = None, source: str = "command line") -> QuadrupedGaitResult:
    """Solve a bound (``rear_stance, flight, front_stance, flight``) unless the
    settings name another sequence."""
    settings = settings or QuadrupedGaitSettings(phases="bound")
    return solve_gait(settings, params, seed=seed, source=source)


__all__ = [
    "FOLDED_ROLES",
    "QuadrupedGaitOCP",
    "solve_bound",
    "solve_gait",
]
