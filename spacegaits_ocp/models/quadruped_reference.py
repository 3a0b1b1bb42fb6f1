"""A solved quadruped stride as the reference of its controller, leg by leg.

The controller (:class:`~spacegaits_ocp.models.quadruped_controllers.FeedForwardPD`,
run by the hybrid simulator :mod:`spacegaits_ocp.simulate.quadruped.hybrid`) plays the
optimal hip torques back as feed-forward and positions the airborne legs with a
PD loop onto the optimal leg-angle trajectory.  It does so per leg: every leg of
a stored stride has one stance block (touchdown to lift-off, possibly spanning
several model phases, e.g. ``rear_stance, double_stance``) and one air block
(lift-off to the next touchdown).  Within a block the reference is indexed by
the *normalised block time* ``s = (t - t_event) / T_block`` in ``[0, 1]``, so the
simulator follows the optimum by phase and normalised phase time while the
real phase switches happen at real events.

Sources: a :class:`~spacegaits_ocp.transcription.quadruped.result.QuadrupedGaitResult`
(in-process solve) or a :class:`~spacegaits_ocp.records.quadruped.QuadrupedResultRecord`
(``load_result(result_dir)``).  Both carry per phase ``name, t_start, duration,
mesh_times, collocation_times, X, Xc, U, p`` (shapes as in
:class:`~spacegaits_ocp.transcription.multiphase.PhaseValues`).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_sagittal import sagittal_model
from spacegaits_ocp.models.virtual_leg import VirtualLegModel

#: Names of the Hildebrand feet of each plane's legs (sagittal rear/front -> hind/fore).
HILDEBRAND_FEET = {"rear": "hind", "front": "fore", "left": "left", "right": "right"}


class _PiecewisePolynomial:
    """The collocation polynomials of a collocated coordinate, interval by interval.

    On mesh interval k the collocated state is the polynomial through its value
    at the interval start and at the d collocation points (degree d); it is
    smooth inside the interval, so an integrator only needs to stop at the mesh
    edges (:meth:`breakpoints`), where the rate may jump slightly.

    Parameters
    ----------
    intervals : list of (s_points (d+1,), values (d+1,))
        Per interval, increasing normalised times (the first is the interval start)
        and the coordinate there.
    """

    def __init__(self, intervals):
        self._edges = [float(iv[0][0]) for iv in intervals] + [float(intervals[-1][0][-1])]
        self._coef, self._dcoef, self._origin = [], [], []
        for sp, vals in intervals:
            s0 = float(sp[0])
            c = np.polyfit(np.asarray(sp) - s0, np.asarray(vals), len(sp) - 1)
            self._coef.append(c.tolist())
            self._dcoef.append(np.polyder(c).tolist())
            self._origin.append(s0)
        self.edges = np.array(self._edges)

    def __call__(self, s: float) -> tuple[float, float]:
        """(value, d value / d s) at s, clipped to the ends."""
        s = min(max(s, self._edges[0]), self._edges[-1])
        k = min(max(bisect.bisect_right(self._edges, s) - 1, 0), len(self._coef) - 1)
        r = s - self._origin[k]
        v = 0.0
        for c in self._coef[k]:
            v = v * r + c
        d = 0.0
        for c in self._dcoef[k]:
            d = d * r + c
        return v, d

    def breakpoints(self) -> list[float]:
        """s values of the mesh edges."""
        return list(self._edges)


class _PiecewiseConstant:
    """A piecewise-constant function of s on [edges[0], edges[-1]), 0 outside."""

    def __init__(self, edges, values):
        edges = np.asarray(edges, float)
        values = np.asarray(values, float)
        # merge equal neighbours: fewer breakpoints for the integrator
        keep = np.r_[True, values[1:] != values[:-1]]
        self.edges = np.r_[edges[:-1][keep], edges[-1]]
        self.values = values[keep]
        self._edges = self.edges.tolist()
        self._values = self.values.tolist()
        # jumps an integrator must stop at: those above round-off of the largest value
        scale = float(np.max(np.abs(self.values))) if self.values.size else 0.0
        jumps = np.abs(np.diff(np.r_[0.0, self.values, 0.0]))
        self._breaks = [e for e, j in zip(self._edges, jumps) if j > 1e-7 * scale + 1e-9]

    def __call__(self, s: float) -> float:
        if s < self._edges[0] or s >= self._edges[-1]:
            return 0.0
        k = bisect.bisect_right(self._edges, s) - 1
        return self._values[min(k, len(self._values) - 1)]

    def breakpoints(self) -> list[float]:
        """s values of the jumps larger than round-off."""
        return list(self._breaks)


@dataclass
class LegReference:
    """The optimal motion of one leg over a stride.

    Attributes
    ----------
    leg : str
        Model leg name (``rear``, ``front``; coronal ``left``, ``right``).
    stance_duration, air_duration : float
        Optimal stance and air times [s] (sum: the stride time).
    touchdown_time, liftoff_time : float
        Stride times [s] of the leg's touchdown and lift-off (touchdown in
        ``[0, T)``; lift-off after it, possibly beyond T).
    touchdown_angle, liftoff_angle : float
        Absolute leg angle [rad] just before touchdown / at lift-off.
    stance_torque, air_torque : callable
        ``s -> tau`` [N m], the optimal hip torque of this leg, piecewise
        constant, at normalised block time s (0 outside [0, 1)).
    air_angle : callable
        ``s -> (gamma [rad], d gamma / d s [rad])`` the optimal leg angle in the
        air block: the collocation polynomials of the solved phases, interval by
        interval (held at the ends outside [0, 1]).
    """

    leg: str
    stance_duration: float
    air_duration: float
    touchdown_time: float
    liftoff_time: float
    touchdown_angle: float
    liftoff_angle: float
    stance_torque: _PiecewiseConstant = field(repr=False)
    air_torque: _PiecewiseConstant = field(repr=False)
    air_angle: _PiecewisePolynomial = field(repr=False)

    def breakpoints(self, mode: str) -> list[float]:
        """Block times [s] (from the block's start) where the reference torque or the
        reference angle's rate jumps, in the block ``mode``."""
        if mode == "stance":
            return [s * self.stance_duration for s in self.stance_torque.breakpoints()]
        bp = set(self.air_torque.breakpoints()) | set(self.air_angle.breakpoints()) | {1.0}
        return sorted(s * self.air_duration for s in bp)

    def mode_at(self, t: float, period: float) -> tuple[str, float]:
        """(``"stance"`` or ``"air"``, time since that block began [s]) at stride time t."""
        since_td = (t - self.touchdown_time) % period
        if since_td < self.stance_duration:
            return "stance", since_td
        return "air", since_td - self.stance_duration


@dataclass
class GaitReference:
    """A solved stride, per leg, plus what the report compares against.

    Attributes
    ----------
    model : VirtualLegModel
        The model whose phase Functions the simulator integrates.
    sequence : list of str
        Phase names of the stride (cyclic).
    durations : numpy.ndarray
        (n,) phase durations [s].
    stride_time, stride_length : float
        [s], [m].
    params : numpy.ndarray
        (np,) parameter vector of phase 0 (design values, feet of phase 0 in place).
    start_phase : str
        Phase 0's name; ``start_state`` (nx,) its state at t = 0.
    start_state : numpy.ndarray
    legs : dict of str to LegReference
    reference_leg : str
        The leg whose touchdowns delimit a stride (the first leg to land in the
        sequence, counted from phase 0).
    apex_after : str or None
        Name of the phase before the apex flight (the first flight of the
        sequence), or None for a stride without flight.
    body_states : numpy.ndarray
        (5,) ``(y, theta, x_dot, y_dot, theta_dot)`` at t = 0: the stride
        section against which the simulated strides' drift is measured.
    phases : list
        The phase values as stored (for plots and tests).
    source : str
        Where the stride came from.
    design : dict
        The stored design (``k``, ``l0``, ``d``, ``k_leg``: the leg's own spring when
        the optimiser used a leg-soil series equivalent ``k``), if known.
    """

    model: VirtualLegModel
    sequence: list
    durations: np.ndarray
    stride_time: float
    stride_length: float
    params: np.ndarray
    start_phase: str
    start_state: np.ndarray
    legs: dict
    reference_leg: str
    apex_after: str | None
    body_states: np.ndarray
    phases: list = field(repr=False, default_factory=list)
    source: str = "solve"
    design: dict = field(default_factory=dict)

    @property
    def leg_names(self) -> tuple[str, str]:
        return tuple(self.model.layout.legs)

    def duty_factors(self) -> dict[str, float]:
        """Optimal duty factor per Hildebrand foot (stance time / stride time)."""
        return {HILDEBRAND_FEET[leg]: r.stance_duration / self.stride_time for leg, r in self.legs.items()}

    def contact_record(self, repeats: int = 8, samples: int = 400):
        """(t, {foot: 0/1}, y) of the optimal stride repeated: exact event times
        written twice (pre and post), for :func:`~spacegaits_ocp.analysis.hildebrand.classify`."""
        T = self.stride_time
        events = sorted({(r.touchdown_time + k * T) for r in self.legs.values() for k in range(-1, repeats + 1)}
                        | {(r.liftoff_time + k * T) for r in self.legs.values() for k in range(-1, repeats + 1)})
        grid = np.linspace(0.0, repeats * T, repeats * samples + 1)
        ev = np.array([e for e in events if 0.0 <= e <= repeats * T])
        t = np.sort(np.concatenate([grid, ev, ev]))
        contacts = {}
        for leg, r in self.legs.items():
            flags = np.zeros(t.size, dtype=int)
            for i, ti in enumerate(t):
                # the second copy of an event time carries the new state
                first = i + 1 < t.size and t[i + 1] == ti
                tt = ti - 1e-12 * T if first else ti + 1e-12 * T
                flags[i] = 1 if r.mode_at(tt, T)[0] == "stance" else 0
            contacts[HILDEBRAND_FEET[leg]] = flags
        return t, contacts


def _leg_blocks(sequence, model, leg):
    """Indices of the phases of the leg's stance block and air block, in order,
    starting at the phase where the leg lands (cyclic)."""
    n = len(sequence)
    stance = [leg in model.phase(nm).stance_legs for nm in sequence]
    if not any(stance):
        raise InputError("gait", "sequence", ", ".join(sequence), f"a stride in which the {leg} leg touches down")
    if all(stance):
        raise InputError("gait", "sequence", ", ".join(sequence), f"a stride in which the {leg} leg lifts off")
    starts = [j for j in range(n) if stance[j] and not stance[j - 1]]
    if len(starts) != 1:
        raise InputError("gait", "sequence", ", ".join(sequence),
                         f"one stance block of the {leg} leg per stride (found {len(starts)})")
    j0 = starts[0]
    order = [(j0 + k) % n for k in range(n)]
    st = [j for j in order if stance[j]]
    air = [j for j in order if not stance[j]]
    return j0, st, air


def _unwrapped_starts(phases, first: int, period: float) -> dict[int, float]:
    """Start time of each phase, unwrapped to come at or after phase ``first``'s start."""
    n = len(phases)
    out = {}
    t = phases[first].t_start
    for k in range(n):
        j = (first + k) % n
        out[j] = t
        t += phases[j].duration
    return out


def build_reference(model: VirtualLegModel, sequence, phases, stride_length: float,
                    source: str = "solve") -> GaitReference:
    """Per-leg reference of a solved stride.

    Parameters
    ----------
    model : VirtualLegModel
    sequence : list of str
        Phase names, cyclic.
    phases : list
        Per phase an object with ``name, t_start, duration, mesh_times,
        collocation_times, X, Xc, U, p`` (:class:`PhaseValues` or
        :class:`~spacegaits_ocp.records.quadruped.PhaseRecord`).
    stride_length : float
        [m].
    source : str
        Named in error messages.
    """
    if len(phases) != len(sequence) or any(ph.name != nm for ph, nm in zip(phases, sequence)):
        raise InputError(source, "phases", [ph.name for ph in phases], "the phases of the sequence, in order")
    durations = np.array([ph.duration for ph in phases], float)
    T = float(durations.sum())
    legs = {}
    first_td = {}
    layout = model.layout
    for i, leg in enumerate(layout.legs):
        j0, st, air = _leg_blocks(sequence, model, leg)
        starts = _unwrapped_starts(phases, j0, T)
        t_td = starts[j0]
        Ts = float(sum(durations[j] for j in st))
        Ta = T - Ts
        t_lo = t_td + Ts
        first_td[leg] = t_td
        # stance torque, piecewise constant
        edges, vals = [], []
        for j in st:
            ph = phases[j]
            e = (starts[j] + ph.mesh_times - t_td) / Ts
            edges.append(e[:-1])
            vals.append(ph.U[i])
        s_edges = np.r_[np.concatenate(edges), 1.0]
        stance_tau = _PiecewiseConstant(s_edges, np.concatenate(vals))
        # air: torque and the leg angle (a coordinate of every air-block phase)
        edges, vals, pieces = [], [], []
        for j in air:
            ph = phases[j]
            names = list(model.phase(ph.name).state_names)
            ig = names.index(f"{layout.leg_angle}_{leg}")
            e = (starts[j] + ph.mesh_times - t_lo) / Ta
            edges.append(e[:-1])
            vals.append(ph.U[i])
            N = ph.U.shape[1]
            d = ph.collocation_times.size // N
            for k in range(N):
                tk = np.r_[ph.mesh_times[k], ph.collocation_times[k * d:(k + 1) * d]]
                gk = np.r_[ph.X[ig, k], ph.Xc[ig, k * d:(k + 1) * d]]
                if tk[-1] < ph.mesh_times[k + 1] - 1e-12 * max(T, 1e-9):  # Legendre: end not collocated
                    tk = np.r_[tk, ph.mesh_times[k + 1]]
                    gk = np.r_[gk, ph.X[ig, k + 1]]
                pieces.append(((starts[j] + tk - t_lo) / Ta, gk))
        air_tau = _PiecewiseConstant(np.r_[np.concatenate(edges), 1.0], np.concatenate(vals))
        air_angle = _PiecewisePolynomial(pieces)
        legs[leg] = LegReference(
            leg=leg, stance_duration=Ts, air_duration=Ta, touchdown_time=t_td % T, liftoff_time=t_lo,
            touchdown_angle=air_angle(1.0)[0], liftoff_angle=air_angle(0.0)[0],
            stance_torque=stance_tau, air_torque=air_tau, air_angle=air_angle)
    # reference leg: the first to land counting from phase 0 (phase 0 itself included)
    reference_leg = min(layout.legs, key=lambda leg: first_td[leg] % T)
    flights = [j for j, nm in enumerate(sequence) if not model.phase(nm).stance_legs]
    apex_after = sequence[flights[0] - 1] if flights else None
    ph0 = phases[0]
    names0 = list(model.phase(ph0.name).state_names)
    x0 = np.asarray(ph0.X[:, 0], float)
    body = np.array([x0[names0.index(n)] for n in _body_names(layout)])
    return GaitReference(
        model=model, sequence=list(sequence), durations=durations, stride_time=T, stride_length=float(stride_length),
        params=np.asarray(ph0.p, float).copy(), start_phase=ph0.name, start_state=x0.copy(), legs=legs,
        reference_leg=reference_leg, apex_after=apex_after, body_states=body, phases=list(phases), source=source)


def _body_names(layout) -> list[str]:
    return [layout.vertical, layout.angle, f"{layout.horizontal}_dot", f"{layout.vertical}_dot", f"{layout.angle}_dot"]


def reference_from_solve(result, model: VirtualLegModel | None = None) -> GaitReference:
    """Reference of an in-process solve (a ``QuadrupedGaitResult``)."""
    return build_reference(model or sagittal_model(), result.sequence, result.phases, result.stride_length,
                           source="solve")


def reference_from_record(record) -> GaitReference:
    """Reference of a stored result (``load_result(result_dir)``)."""
    ref = build_reference(record.virtual_leg_model(), record.sequence, record.phases, record.stride_length,
                          source=str(record.path or record.problem))
    ref.design = dict(record.design)
    return ref


__all__ = [
    "HILDEBRAND_FEET",
    "GaitReference",
    "LegReference",
    "build_reference",
    "reference_from_record",
    "reference_from_solve",
]
