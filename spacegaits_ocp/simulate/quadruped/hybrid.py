"""Hybrid forward simulation of a solved quadruped gait (seed 001 section 5.4.1).

The seed's inner layer: the equations of motion of each phase are integrated,
the phase switches where the transition conditions hold, a controller
(:mod:`spacegaits_ocp.models.quadruped_controllers`) plays the hip torques and a PD
loop positions the airborne legs to their touchdown angles during flight, and the
run ends after 65 strides (or a fall, or a slip).  With a stride feedback
(``settings.stride_feedback``) its offsets are set at each apex of the apex flight.

Events (``scipy.integrate.solve_ivp`` event location, terminal)
    touchdown of an airborne foot on the terrain (foot at l0 reaches the
    ground height under it; a foot that lifts off below the surface -- at zero
    axial force a damped leg is shorter than l0 -- is armed once it has risen
    above it, and lands if it sinks below its lift-off height); lift-off where
    the axial leg force ``k (l0 - l) - c ldot`` reaches 0; slip where
    ``|F_t| > mu F_n`` in the local segment frame while the foot carries
    ``F_n >= f_min = slip_tolerance * m_t g`` (the run stops, reporting foot,
    time and ``|F_t| / F_n``; an unloaded foot at the instant of lift-off,
    whose tangential force only accelerates the leg's mass, is not checked;
    ``mu`` within ``friction_tolerance``); fall (body CoM closer to the ground
    than ``fall_height``, or ``|theta| > max_pitch``); the apex of the stride's
    apex flight (system CoM vertical velocity 0, the Poincare section); on a
    soil, the foot's maximum compression (shape-deformation branch switch).

Integration: ``solve_ivp`` per phase, restarted at every jump of a reference
torque (an integrator stepping across a discontinuity wastes its steps on
rejections); the right-hand side is one buffered call of the phase Function
(:class:`~spacegaits_ocp.fast_function.FastFunction`, ~3 us instead
of ~60 us for a DM call).

Transitions: the model's own maps (plastic touchdown impulse, continuous
lift-off).  On a compliant soil a stance foot is a small mass on the soil law
(:mod:`spacegaits_ocp.simulate.quadruped.dynamics`), landing at rest on the
surface (the model's plastic map has removed its velocity); the soil spot's
memory (seed eq. 19-21) lowers the surface for the next impact on the segment.

Output: :class:`~spacegaits_ocp.simulate.quadruped.run_output.RunOutput` (events,
:class:`~spacegaits_ocp.simulate.quadruped.records.StrideRecord` per stride, apex
states, the sampled motion); the return map at apex is
:mod:`spacegaits_ocp.simulate.quadruped.return_map`, the report
:func:`spacegaits_ocp.simulate.quadruped.run.simulate_gait`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.fast_function import FastFunction
from spacegaits_ocp.models.contact import contact_law
from spacegaits_ocp.models.quadruped_controllers import (
    FeedForwardPD,
    PassiveController,
    StrideFeedback,
    stride_offsets,
)
from spacegaits_ocp.models.quadruped_reference import HILDEBRAND_FEET, GaitReference
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES
from spacegaits_ocp.simulate.quadruped.dynamics import (
    phase_evaluator,
    transition_evaluator,
)
from spacegaits_ocp.simulate.quadruped.records import SlipReport, StrideRecord
from spacegaits_ocp.simulate.quadruped.return_map import (
    ReturnMap,
    design_feedback_at,
    linearise_return_map,
    return_map_at,
    section_vector_of,
)
from spacegaits_ocp.simulate.quadruped.run_output import RunOutput
from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings
from spacegaits_ocp.simulate.quadruped.state import FootOnSoil, HybridState
from spacegaits_ocp.terrain.path import GroundProfile, flat_profile

_TOL_EVENT = 1e-10  # [m] / [N]: a second event this close to zero right after the first fires with it


class _Stop(Exception):
    def __init__(self, reason: str, detail: str, slip: SlipReport | None = None):
        super().__init__(detail)
        self.reason, self.detail, self.slip = reason, detail, slip


def _event(fun, direction: float):
    fun.terminal = True
    fun.direction = direction
    return fun


class QuadrupedHybridSimulator:
    """Hybrid simulation of a stored quadruped stride on a terrain.

    Parameters
    ----------
    reference : GaitReference
        The optimal stride (feed-forward, touchdown angles, start state).
    settings : SimulationSettings, optional
    profile : GroundProfile, optional
        The ground in the model's slope axes; default the optimiser's flat
        rigid ground with the model's friction coefficient.
    params : numpy.ndarray, optional
        Parameter vector to simulate with (default the reference's); e.g.
        another gravity for a terrain of another body.
    terrain_name : str
    """

    def __init__(self, reference: GaitReference, settings: SimulationSettings | None = None,
                 profile: GroundProfile | None = None, params: np.ndarray | None = None,
                 terrain_name: str = "flat rigid (the optimiser's ground)"):
        self.ref = reference
        self.settings = settings or SimulationSettings()
        self.settings.validate()
        self.model = reference.model
        self.layout = self.model.layout
        self.legs = tuple(self.layout.legs)
        self.params = np.array(reference.params if params is None else params, float)
        names = list(self.layout.params)
        self._i = {role: PARAM_ROLES.index(role) for role in PARAM_ROLES}
        P = self.params
        self.mu_model = float(P[self._i["friction"]])
        self.profile = profile or flat_profile(self.mu_model)
        self.terrain_name = terrain_name
        m_l, I_l, l_l = P[self._i["leg_mass"]], P[self._i["leg_inertia"]], P[self._i["leg_com"]]
        self.total_mass = float(P[self._i["body_mass"]] + 2 * m_l)
        self.weight = self.total_mass * float(P[self._i["gravity"]])
        I_h = I_l + m_l * l_l**2
        w, z = self.settings.pd_frequency, self.settings.pd_damping
        if self.settings.controller == "passive":
            self.controller = PassiveController()
        else:
            if not I_h > 0:
                raise InputError(reference.source, "leg_mass", float(m_l),
                                 "a leg with inertia about its hip (m_l > 0 or I_l > 0): an airborne massless "
                                 "leg has no dynamics to simulate")
            self.controller = FeedForwardPD(reference, I_h * w**2, 2 * z * w * I_h)
        self.fall_height = (0.5 * float(P[self._i["rest_length_a"]]) if self.settings.fall_height is None
                            else float(self.settings.fall_height))
        self._param_names = names
        self._laws = {}
        self._foot_v = {leg: PARAM_ROLES.index("foot_" + "ab"[j] + "_v") for j, leg in enumerate(self.legs)}
        self._foot_h = {leg: PARAM_ROLES.index("foot_" + "ab"[j] + "_h") for j, leg in enumerate(self.legs)}
        self.spots: dict = {}
        self.feedback: StrideFeedback | None = None
        #: friction is checked (off in the linearisation: friction is a check, not part of the map)
        self.check_slip = True

    # ------------------------------------------------------------------ helpers
    def apply_offsets(self, st: HybridState, du: np.ndarray) -> None:
        """Set the stride offsets ``du = (d_gamma (2,), d_tau (2,))`` at an apex
        (:func:`~spacegaits_ocp.models.quadruped_controllers.stride_offsets`)."""
        st.offsets = stride_offsets(self.ref, st.t, st.modes, du)

    def _feedback_at_apex(self, st: HybridState) -> None:
        fb = self.feedback
        if fb is None:
            return
        z, _ = self.section_vector(st)
        self.apply_offsets(st, fb.inputs(z))

    def _law(self, name: str):
        if name not in self._laws:
            law = contact_law(name, clip=True)
            self._laws[name] = {"compression": FastFunction(law.compression),
                                "restitution": FastFunction(law.restitution)}
        return self._laws[name]

    def _angle_index(self, phase: str) -> dict:
        names = list(self.model.phase(phase).state_names)
        out = {}
        for leg in self.legs:
            n = f"{self.layout.leg_angle}_{leg}"
            out[leg] = (names.index(n), names.index(n + "_dot")) if n in names else None
        return out

    def initial_state(self) -> HybridState:
        """The optimal stride's start: phase 0 at t = 0, the legs' blocks from the schedule."""
        ref = self.ref
        modes, armed, floor = {}, {}, {}
        for leg, r in ref.legs.items():
            mode, since = r.mode_at(0.0, ref.stride_time)
            modes[leg] = (mode, -since)
            armed[leg], floor[leg] = True, 0.0
        p = self.params.copy()
        for leg in self.legs:
            for role_i in (self._foot_h[leg], self._foot_v[leg]):
                p[role_i] = ref.params[role_i]
        st = HybridState(0.0, ref.start_phase, ref.start_state.copy(), p, modes, armed, floor)
        for leg in self.model.phase(st.phase).stance_legs:
            self._land_on_ground(st, leg)
        return st

    def _land_on_ground(self, st: HybridState, leg: str) -> None:
        """Foot bookkeeping after ``leg`` landed (soil state on a compliant segment)."""
        fx, fy = st.p[self._foot_h[leg]], st.p[self._foot_v[leg]]
        seg = self.profile.segment(fx)
        ground = self.profile.grounds[int(self.profile.ground_index[seg])] if self.profile.bounded \
            else self.profile.grounds[0]
        if ground.rigid:
            return
        spot = self.spots.get(seg) or ground.soil.spot()
        st.feet[leg] = FootOnSoil(segment=seg, surface=float(fy), branch="compression", x_m=0.0, spot=spot)
        st.foot_state[leg] = np.array([float(fy), 0.0])

    def _ground_height(self, x: float, segment_memory: bool = True) -> float:
        h = self.profile.height(x)
        if segment_memory and self.spots:
            s = self.spots.get(self.profile.segment(x))
            if s is not None:
                h -= s.surface
        return h

    def _soil_force(self, st: HybridState, leg: str, yf: float, vf: float) -> float:
        foot = st.feet[leg]
        ground = self.profile.ground_at(st.p[self._foot_h[leg]])
        soil = ground.soil
        branch = "compression" if foot.branch == "compression" else "restitution"
        fn = self._law(ground.law)[branch]
        depth, rate = foot.surface - yf, -vf
        return float(fn(depth, rate, foot.x_m, soil.K, soil.B, soil.n, foot.spot.lambda_c, foot.spot.lambda_r)[0][0])

    # ------------------------------------------------------------------ one continuous segment
    def _integrate(self, st: HybridState, t_max: float, record: bool):
        """Integrate the current phase until the first terminal event or t_max.

        Returns (event name, leg, t, z_end, sol, info dict)."""
        s = self.settings
        phase = st.phase
        ph = self.model.phase(phase)
        soil_legs = tuple(leg for leg in self.legs if leg in st.feet)
        ev = phase_evaluator(self.model, phase, soil_legs, s.foot_mass)
        nx, ns = ph.nx, len(soil_legs)
        aidx = self._angle_index(phase)
        ctrl = self.controller
        p = st.p
        profile = self.profile
        cache = {"key": None}
        no_soil = np.zeros(0)

        def evaluate(t, z):
            key = (t, z.tobytes())
            if cache["key"] == key:
                return cache["val"]
            x = z[:nx]
            yf, vf = z[nx:nx + ns], z[nx + ns:nx + 2 * ns]
            u = ctrl.torque(t, x, aidx, st.modes, st.offsets)
            fs = np.array([self._soil_force(st, leg, yf[k], vf[k]) for k, leg in enumerate(soil_legs)]) \
                if ns else no_soil
            out = ev.call_nocopy(x, yf, vf, u, p, fs)
            val = (u, fs, out)
            cache["key"], cache["val"] = key, val
            return val

        nz = nx + 2 * ns + 4

        def fun(t, z):
            u, fs, out = evaluate(t, z)
            hr = out[2]
            dz = np.empty(nz)
            dz[:nx] = out[0]
            if ns:
                dz[nx:nx + ns] = z[nx + ns:nx + 2 * ns]
                dz[nx + ns:nx + 2 * ns] = out[1]
                dz[nz - 1] = fs @ z[nx + ns:nx + 2 * ns]
            else:
                dz[nz - 1] = 0.0
            p0, p1 = u[0] * hr[0], u[1] * hr[1]
            dz[nz - 4] = p0 + p1
            dz[nz - 3] = abs(p0) + abs(p1)
            dz[nz - 2] = out[3][0]
            return dz

        names, funs = [], []

        def add(name, leg, f, direction):
            names.append((name, leg))
            funs.append(_event(f, direction))

        for j, leg in enumerate(self.legs):
            if leg in ph.airborne_legs:
                def height(t, z, j=j, memory=True):
                    foot = evaluate(t, z)[2][6][2 * j:2 * j + 2]
                    return foot[1] - self._ground_height(foot[0], memory)
                if st.armed[leg]:
                    add("touchdown", leg, height, -1.0)
                else:
                    # armed once above the undisturbed surface (a foot leaving its own footprint
                    # on a soil is not landing on the footprint's rim)
                    add("cleared", leg, lambda t, z, h=height: h(t, z, memory=False), 1.0)
                    add("scuff", leg, lambda t, z, h=height, f0=st.floor[leg]: h(t, z, memory=False) - f0, -1.0)
            else:
                add("liftoff", leg, lambda t, z, j=j: evaluate(t, z)[2][4][j], -1.0)

                def slip(t, z, j=j, leg=leg):
                    grf = evaluate(t, z)[2][5][2 * j:2 * j + 2]
                    fx = p[self._foot_h[leg]]
                    a = profile.angle_at(fx)
                    mu = profile.ground_at(fx).mu
                    ft = grf[0] * math.cos(a) + grf[1] * math.sin(a)
                    fn = -grf[0] * math.sin(a) + grf[1] * math.cos(a)
                    # negative iff outside the cone while the foot carries at least f_min
                    return max(mu * (1.0 + s.friction_tolerance) * fn - abs(ft), s.slip_tolerance * self.weight - fn)
                if self.check_slip:
                    add("slip", leg, slip, -1.0)
        for k, leg in enumerate(soil_legs):
            br = st.feet[leg].branch
            if br == "compression":  # depth rate -vf reaches 0 from above: vf crosses 0 upwards
                add("max_compression", leg, lambda t, z, k=k: z[nx + ns + k], 1.0)
            elif br == "restitution":
                add("reversal", leg, lambda t, z, k=k: z[nx + ns + k], -1.0)
            else:
                add("reloaded", leg, lambda t, z, k=k, leg=leg:
                    (st.feet[leg].surface - z[nx + k]) - st.feet[leg].x_m, 1.0)
        iy, ith = 1, 2

        def low(t, z):
            return z[iy] - self._ground_height(z[0], False) - self.fall_height
        add("fall_low", None, low, -1.0)
        add("fall_pitch", None, lambda t, z: s.max_pitch - abs(z[ith]), -1.0)
        if profile.bounded:
            add("off_terrain", None, lambda t, z: profile.xs[-1] - 0.6 - z[0], -1.0)
        if not ph.stance_legs and st.apex_flight:
            add("apex", None, lambda t, z: evaluate(t, z)[2][8][1], -1.0)

        z0 = np.concatenate([st.x] + [st.foot_state[leg][0:1] for leg in soil_legs]
                            + [st.foot_state[leg][1:2] for leg in soil_legs] + [np.zeros(4)])
        method = s.soil_method if ns else s.method
        pieces = []
        t_cur = st.t
        first_step = None
        while True:
            # integrate up to the next jump of a reference torque: an integrator stepping across a
            # discontinuity wastes most of its steps on rejections
            t_bp = min(ctrl.next_breakpoint(t_cur, st.modes), t_max)
            try:
                sol = solve_ivp(fun, (t_cur, t_bp), z0, method=method, rtol=s.rtol, atol=s.atol, events=funs,
                                dense_output=record,
                                first_step=None if first_step is None else min(first_step, t_bp - t_cur))
            except (ValueError, RuntimeError, np.linalg.LinAlgError) as err:
                raise _Stop("integration_failed", f"{phase}: {err}") from None
            if sol.status == -1:
                raise _Stop("integration_failed", f"{phase}: {sol.message}")
            pieces.append(sol)
            hit = None
            for k, te in enumerate(sol.t_events):
                if len(te) and (hit is None or te[0] < hit[0]):
                    hit = (float(te[0]), k)
            if hit is not None:
                name, leg = names[hit[1]]
                z = np.array(sol.y_events[hit[1]][0], float)
                return name, leg, hit[0], z, pieces, evaluate, soil_legs
            if t_bp >= t_max:
                return None, None, float(sol.t[-1]), sol.y[:, -1].copy(), pieces, evaluate, soil_legs
            t_cur, z0 = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.t.size > 2:  # restart with the last full step
                first_step = float(sol.t[-2] - sol.t[-3]) or None

    # ------------------------------------------------------------------ the run
    def run(self, state: HybridState | None = None, strides: int | None = None, record: bool | None = None,
            stop_at_apex: int | None = None, apex_start: bool = False):
        """Simulate from ``state`` (default :meth:`initial_state`).

        Parameters
        ----------
        strides : int, optional
            Strides to complete (default the settings').
        record : bool, optional
        stop_at_apex : int, optional
            Stop at the n-th apex event (return-map evaluations).
        apex_start : bool
            ``state`` is at an apex: apply the stride feedback there first.

        Returns
        -------
        RunOutput
        """
        s = self.settings
        strides = s.strides if strides is None else strides
        record = s.record if record is None else record
        if state is None:
            self.spots = {}
            st = self.initial_state()
        else:
            st = state.copy()
        if apex_start:
            self._feedback_at_apex(st)
        out = RunOutput(record=record, legs=self.legs, layout=self.layout)
        T_ref = self.ref.stride_time
        energy = self._energy(st)
        stride_start = dict(t=st.t, x=float(st.x[0]), energy=energy, work=np.zeros(4), impact=0.0,
                            td_angles={})
        work = np.zeros(4)
        impact_loss = 0.0
        apex_count = 0
        completed = 0
        reason, detail, slip = "completed", "", None
        n_events = 0
        while True:
            t_max = stride_start["t"] + s.stall_factor * T_ref
            try:
                name, leg, t, z, pieces, evaluate, soil_legs = self._integrate(st, t_max, record)
            except _Stop as stop:
                reason, detail, slip = stop.reason, stop.detail, stop.slip
                break
            ph = self.model.phase(st.phase)
            nx, ns = ph.nx, len(soil_legs)
            if record:
                out.sample(self, st, pieces, evaluate, soil_legs, t, z)
            work += z[nx + 2 * ns:]
            st.t = t
            st.x = z[:nx].copy()
            for k, lg in enumerate(soil_legs):
                st.foot_state[lg] = np.array([z[nx + k], z[nx + ns + k]])
            if name is None:
                reason, detail = "stalled", (f"no touchdown of the {self.ref.reference_leg} leg within "
                                             f"{s.stall_factor:g} optimal stride times")
                break
            n_events += 1
            if n_events > s.max_events:
                reason, detail = "stalled", f"more than {s.max_events} events"
                break
            if name == "slip":
                o = evaluate(t, z)[2]
                j = self.legs.index(leg)
                grf = o[5][2 * j:2 * j + 2]
                fx = st.p[self._foot_h[leg]]
                a = self.profile.angle_at(fx)
                ft = grf[0] * math.cos(a) + grf[1] * math.sin(a)
                fn = -grf[0] * math.sin(a) + grf[1] * math.cos(a)
                mu = self.profile.ground_at(fx).mu
                ratio = abs(ft) / fn if fn > 0 else math.inf
                slip = SlipReport(leg, HILDEBRAND_FEET.get(leg, leg), t, float(ratio), mu)
                reason = "slip"
                detail = (f"the {leg} foot ({slip.foot}) slipped at t = {t:.4f} s: |F_t|/F_n = {ratio:.3f} "
                          f"> mu = {mu:g}")
                break
            if name in ("fall_low", "fall_pitch"):
                reason = "fall"
                detail = (f"body CoM within {self.fall_height:.3f} m of the ground" if name == "fall_low"
                          else f"|pitch| reached {s.max_pitch:.3f} rad") + f" at t = {t:.4f} s"
                break
            if name == "off_terrain":
                reason, detail = "off_terrain", f"the robot reached the end of the terrain at t = {t:.4f} s"
                break
            if name == "apex":
                apex_count += 1
                out.apex.append((st.copy(), apex_count))
                st.apex_flight = False
                if stop_at_apex is not None and apex_count >= stop_at_apex:
                    reason, detail = "apex", f"apex {apex_count}"
                    break
                self._feedback_at_apex(st)
                continue
            if name == "cleared":
                st.armed[leg] = True
                continue
            if name in ("max_compression", "reversal", "reloaded"):
                foot = st.feet[leg]
                depth = foot.surface - st.foot_state[leg][0]
                if name == "max_compression":
                    foot.x_m = max(foot.x_m, depth)
                    foot.branch = "restitution"
                elif name == "reversal":
                    foot.branch = "reloading"
                else:
                    foot.branch = "compression"
                foot.max_depth = max(foot.max_depth, depth)
                continue
            # touchdown (or a scuff, which lands the foot where it is) / lift-off
            e_before = self._energy(st)
            queue = [(name, leg)]
            n_batch = 0
            landed_ref = False
            try:
                while queue:
                    kind, lg = queue.pop(0)
                    before = st.phase
                    if kind in ("touchdown", "scuff"):
                        gamma = self._leg_angle(st, lg)
                        self._touchdown(st, lg)
                        stride_start["td_angles"][lg] = gamma
                        landed_ref = landed_ref or lg == self.ref.reference_leg
                    else:
                        self._liftoff(st, lg)
                    out.events.append({"t": t, "kind": kind, "leg": lg, "phase_before": before,
                                       "phase_after": st.phase})
                    n_batch += 1
                    queue += self._simultaneous(st, exclude=lg)
            except _Stop as stop:
                reason, detail, slip = stop.reason, stop.detail, stop.slip
                break
            e_after = self._energy(st)
            impact_loss += e_before - e_after
            # the apex flight: a flight entered from the phase the optimal stride's apex flight follows
            st.apex_flight = (not self.model.phase(st.phase).stance_legs
                              and any(e["phase_before"] == self.ref.apex_after for e in out.events[-n_batch:]))
            if landed_ref:
                completed += 1
                out.strides.append(self._stride_record(completed, stride_start, st, e_after, work, impact_loss))
                stride_start = dict(t=t, x=float(st.x[0]), energy=e_after, work=work.copy(), impact=impact_loss,
                                    td_angles={})
                if completed >= strides:
                    reason, detail = "completed", f"{completed} strides"
                    break
        out.stop = (reason, detail, slip, st.t)
        out.final_state = st
        out.completed = completed
        return out

    # ------------------------------------------------------------------ events
    def _leg_angle(self, st: HybridState, leg: str) -> float:
        idx = self._angle_index(st.phase)[leg]
        return float(st.x[idx[0]]) if idx else float("nan")

    def _energy(self, st: HybridState) -> float:
        soil_legs = tuple(leg for leg in self.legs if leg in st.feet)
        ev = phase_evaluator(self.model, st.phase, soil_legs, self.settings.foot_mass)
        yf = np.array([st.foot_state[leg][0] for leg in soil_legs])
        vf = np.array([st.foot_state[leg][1] for leg in soil_legs])
        return float(ev(st.x, yf, vf, np.zeros(2), st.p, np.zeros(len(soil_legs)))[9][0])

    def _touchdown(self, st: HybridState, leg: str) -> None:
        stance = list(self.layout.stance_of(st.phase))
        stance[self.legs.index(leg)] = True
        target = self.layout.phase_of(tuple(stance))
        fn = transition_evaluator(self.model, st.phase, target)
        res = fn(st.x, st.p)
        st.phase, st.x, st.p = target, res[0], res[1]
        st.modes[leg] = ("stance", st.t)
        self._land_on_ground(st, leg)
        out = self._evaluate_state(st)
        j = self.legs.index(leg)
        F, ldot = float(out[4][j]), float(out[10][j])
        tol = 1e-9 * self.weight
        if F < -tol or (F <= tol and ldot >= 0):  # (with c = 0, F = 0 at touchdown: compressing?)
            raise _Stop("no_stance", f"the {leg} leg touched down at t = {st.t:.4f} s extending "
                                     f"(axial force {F:.3g} N, length rate {ldot:.3g} m/s): no stance")

    def _liftoff(self, st: HybridState, leg: str) -> None:
        stance = list(self.layout.stance_of(st.phase))
        stance[self.legs.index(leg)] = False
        target = self.layout.phase_of(tuple(stance))
        fn = transition_evaluator(self.model, st.phase, target)
        if leg in st.feet:
            foot = st.feet.pop(leg)
            yf = st.foot_state.pop(leg)[0]
            ground = self.profile.ground_at(st.p[self._foot_h[leg]])
            depth = foot.surface - yf
            self.spots[foot.segment] = ground.soil.after_impact(foot.spot, max(depth, 0.0))
        res = fn(st.x, st.p)
        st.phase, st.x, st.p = target, res[0], res[1]
        st.modes[leg] = ("air", st.t)
        st.offsets.pop(leg, None)  # a stride correction holds from one apex to the leg's next lift-off
        h = self._foot_height(st, leg, memory=False)
        st.armed[leg] = h > 0
        st.floor[leg] = min(h, 0.0)

    def _evaluate_state(self, st: HybridState):
        soil_legs = tuple(leg for leg in self.legs if leg in st.feet)
        ev = phase_evaluator(self.model, st.phase, soil_legs, self.settings.foot_mass)
        yf = np.array([st.foot_state[leg][0] for leg in soil_legs])
        vf = np.array([st.foot_state[leg][1] for leg in soil_legs])
        u = self.controller.torque(st.t, st.x, self._angle_index(st.phase), st.modes, st.offsets)
        fs = np.array([self._soil_force(st, leg, yf[k], vf[k]) for k, leg in enumerate(soil_legs)])
        return ev(st.x, yf, vf, u, st.p, fs)

    def _leg_force(self, st: HybridState, leg: str) -> float:
        return float(self._evaluate_state(st)[4][self.legs.index(leg)])

    def _foot_height(self, st: HybridState, leg: str, memory: bool = True) -> float:
        j = self.legs.index(leg)
        foot = self._evaluate_state(st)[6][2 * j:2 * j + 2]
        return float(foot[1] - self._ground_height(foot[0], memory))

    def _simultaneous(self, st: HybridState, exclude: str) -> list:
        """Further events due at the same instant (another foot at the ground, another leg at F = 0)."""
        ph = self.model.phase(st.phase)
        out = []
        for leg in ph.airborne_legs:
            if leg != exclude and st.armed[leg] and self._foot_height(st, leg) < -_TOL_EVENT:
                out.append(("touchdown", leg))
        for leg in ph.stance_legs:
            if leg != exclude and st.modes[leg][1] < st.t and self._leg_force(st, leg) < -_TOL_EVENT:
                out.append(("liftoff", leg))
        return out[:1]

    def _stride_record(self, index, start, st, e_end, work, impact_loss) -> StrideRecord:
        lay = self.layout
        names = list(self.model.phase(st.phase).state_names)
        vals = dict(zip(names, st.x))
        ref_leg = self.ref.reference_leg
        foot_y = st.p[self._foot_v[ref_leg]]
        body = np.array([vals[lay.vertical] - foot_y, vals[lay.angle], vals[f"{lay.horizontal}_dot"],
                         vals[f"{lay.vertical}_dot"], vals[f"{lay.angle}_dot"]])
        diff = body - self.ref.body_states
        keys = (lay.vertical, lay.angle, f"{lay.horizontal}_dot", f"{lay.vertical}_dot", f"{lay.angle}_dot")
        drift = {k: float(v) for k, v in zip(keys, diff)}
        drift["max_abs"] = float(np.max(np.abs(diff)))
        w = work - start["work"]
        imp = impact_loss - start["impact"]
        dE = e_end - start["energy"]
        dur = st.t - start["t"]
        adv = float(st.x[0]) - start["x"]
        return StrideRecord(
            index=index, t_start=start["t"], t_end=st.t, duration=dur, advance=adv,
            speed=adv / dur if dur > 0 else float("nan"), drift=drift,
            energy_start=start["energy"], energy_end=e_end, actuator_work=float(w[0]),
            actuator_abs_work=float(w[1]), damper_work=float(w[2]), soil_work=float(w[3]), impact_loss=float(imp),
            energy_balance_error=float(dE - (w[0] + w[2] + w[3] - imp)),
            touchdown_angles={k: float(v) for k, v in start["td_angles"].items()})

    # ------------------------------------------------------------------ return map
    def section_vector(self, st: HybridState) -> tuple[np.ndarray, list]:
        """z at an apex: the flight state without x, then the controller clocks
        (:func:`~spacegaits_ocp.simulate.quadruped.return_map.section_vector_of`)."""
        return section_vector_of(self.model, self.legs, st)

    def linearise(self, apex_state: HybridState, inputs: bool = False):
        """Central differences of the apex-to-apex map: (z0, z1, A, B or None, names), or None
        (:func:`~spacegaits_ocp.simulate.quadruped.return_map.linearise_return_map`)."""
        return linearise_return_map(self, apex_state, inputs)

    def return_map(self, apex_state: HybridState) -> ReturnMap | None:
        """Return map of the controller in use at ``apex_state`` (None if a stride fails)."""
        return return_map_at(self, apex_state)

    def design_feedback(self, apex_state: HybridState) -> StrideFeedback | None:
        """Discrete LQR stride feedback about the optimal orbit's apex ``apex_state``."""
        return design_feedback_at(self, apex_state)


__all__ = ["QuadrupedHybridSimulator"]
