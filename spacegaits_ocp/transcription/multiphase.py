"""Direct collocation of a periodic sequence of contact phases (a multiphase OCP).

A stride is a cyclic list of phases of one hybrid model (one phase or more: the
biped's step is one single-support phase whose impact leads back to it).  Every
phase is a :class:`~spacegaits_ocp.transcription.collocation.PhaseGrid` with its
own free duration; consecutive phases are linked by the model's transitions, and
the last phase's transition leads back to the first phase (shifted forward by the
stride length when the model has a shift state).  The module knows nothing of legs:
a transition is *explicit*, any Function ``map(x, p) -> (x_post, p_post, ...)``
(the parameter vector may change at a transition: a touchdown writes the landing
foot's position into ``p_post``), or *implicit*, an :class:`ImplicitMap` of a
model's :class:`~spacegaits_ocp.models.phase.ImplicitTransition` whose own
variables and residual define the post-event state (the biped's impact).

Notation
--------
n              number of phases in the stride, j = 0 .. n-1; phase j's name is
               ``names[j]`` (a name may repeat, e.g. two flights in a bound), its
               block prefix ``"<j>_<name>"`` (:func:`phase_prefix`).
T_j            duration of phase j [s]; T = sum_j T_j the stride time [s];
               t_j = sum_{i<j} T_i the start time of phase j in the stride.
N_j, d         mesh intervals of phase j and the collocation degree (one scheme
               for the whole stride).
nx_j, nu, np   state size of phase j (phases may differ), input size (the same
               in every phase), parameter size (the same vector layout in every
               phase).
X_j            (nx_j, N_j + 1) states of phase j at its mesh points (phase-local
               time 0 .. T_j); x_j(0) = X_j[:, 0], x_j(T_j) = X_j[:, N_j].
p_j            (np,) parameter vector of phase j: p_0 is the caller's base vector
               with its *cyclic* entries replaced by decision variables;
               p_{j+1} = p_post of the transition map at the end of phase j.
Delta_j        transition at the end of phase j, from phase j to phase
               (j + 1) mod n: (x_post_j, p_post_j) = Delta_j(x_j(T_j), p_j); for
               an implicit one, x_post_j = post(x_j(T_j), z_j) with its own
               variables z_j and residual(x_j(T_j), z_j, p_j) = 0, p_post_j = p_j.
L              stride length [m], the advance of the shift coordinate (e.g. the
               horizontal CoM position x) over one stride.
S_x, S_p       the shift: S_x (nx_0,) is 1 at the shift state and 0 elsewhere;
               S_p (np,) is 1 at the shift parameters (e.g. foot positions along
               the ground) and 0 elsewhere.

Constraints
-----------
* collocation of every phase (see :mod:`~spacegaits_ocp.transcription.collocation`;
  with ``time_scaled`` its rows are h times the residual), its interval Functions
  optionally with the constants ``p_constant`` folded in and compiled to C
  (:mod:`~spacegaits_ocp.transcription.kernels`);
* implicit transitions: ``residual(x_j(T_j), z_j, p_j) = 0`` (block ``<name>.equations``);
* transitions ``x_{j+1}(0) = x_post_j`` for j = 0 .. n-2 (block ``transition.<j>``);
* periodicity ``x_0(0) = x_post_{n-1} - L S_x`` (block ``periodicity``): every
  state repeats after one stride except the shift state, which advances by L;
* cyclic parameters ``c = p_post_{n-1}[cyc] - L S_p[cyc]`` (block
  ``periodicity.params``), where ``cyc`` are the parameter entries that some
  transition of the stride writes and that a phase reads before any
  transition of the stride has written them (:meth:`MultiphaseOCP.cyclic_entries`;
  for a bound: the rear foot, placed at the touchdown that closes the stride);
* the shift state of x_0(0) is fixed at 0 (the problem is invariant to a
  translation along the ground; fixing it removes that null direction).

Decision-vector order contributed (block names), after whatever the caller
declared before :meth:`MultiphaseOCP.build` (e.g. design variables inside p, or
the durations themselves): ``durations`` (n,) unless the caller passed them,
``stride_length`` (1,) [m] when there is a shift state, ``cyclic_params``
(n_cyc,) when n_cyc > 0, then for j = 0 .. n-1 the blocks of phase j
(``<prefix_j>.X``, ``.Xc``, ``.U``, ``.A0`` [, ``.A1``] in the order of
``collocation.py``; prefix ``<j>_<name>``, or the caller's), then the implicit
transitions' own variables (``<name>.<variable>``).  Constraint groups are, per
phase, its collocation groups and what the caller's ``on_phase`` adds, then the
implicit transitions' ``<name>.equations``, ``transition.<j>``, ``periodicity``
and ``periodicity.params``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.phase import ImplicitTransition, Phase
from spacegaits_ocp.transcription.collocation import (
    CollocationScheme,
    GridScales,
    PhaseGrid,
)
from spacegaits_ocp.transcription.nlp import NLP, NLPResult


def _written(transition, n_p: int) -> np.ndarray:
    """(n_p,) which parameter entries a transition writes (an implicit one writes none)."""
    if isinstance(transition, ImplicitMap):
        return np.zeros(n_p, dtype=bool)
    return np.array(transition.which_depends("x", ["p_post"], 1, True), dtype=bool)


def phase_prefix(j: int, name: str) -> str:
    """Block-name prefix of phase j of the stride (``"1_flight"``)."""
    return f"{j}_{name}"


def validate_sequence(names: Sequence[str], phase_names: Sequence[str], has_transition: Callable[[str, str], bool],
                      source: str = "command line", key: str = "phases") -> list[str]:
    """Check a cyclic phase sequence against a model's phase graph.

    Parameters
    ----------
    names : sequence of str
        The stride's phases in order; the last one is followed by the first.
    phase_names : sequence of str
        Phases the model has.
    has_transition : callable
        ``has_transition(source, target) -> bool``.
    source, key : str
        Where the sequence came from, for the :class:`InputError` message.

    Returns
    -------
    list of str
        The validated sequence.

    Raises
    ------
    InputError
        For no phase, an unknown phase, or two consecutive phases (cyclically; a single
        phase follows itself) without a transition between them.
    """
    names = [str(n) for n in names]
    if not names:
        raise InputError(source, key, names, "a list of at least one phase (the last is followed by the first)")
    for n in names:
        if n not in phase_names:
            raise InputError(source, key, names, "phases among " + ", ".join(phase_names))
    for j, a in enumerate(names):
        b = names[(j + 1) % len(names)]
        if not has_transition(a, b):
            raise InputError(source, key, names,
                             f"consecutive phases with a transition between them (none from {a} to {b})")
    return names


@dataclass
class ImplicitMap:
    """An implicit transition of the stride (:class:`~spacegaits_ocp.models.phase.ImplicitTransition`)
    with the transcription's scales.

    Attributes
    ----------
    transition : ImplicitTransition
    variable_scales : dict
        Typical magnitude of each of its variables by name (default 1).
    residual_scale : float or numpy.ndarray
        Typical magnitude of the residual rows.
    """

    transition: ImplicitTransition
    variable_scales: dict = field(default_factory=dict)
    residual_scale: object = 1.0


@dataclass
class PhaseSetup:
    """Transcription settings of one phase of the stride.

    Attributes
    ----------
    fractions : numpy.ndarray
        (N,) mesh-interval lengths as fractions of the phase duration.
    duration_bounds : tuple of float
        (min, max) phase duration [s].
    duration_init : float
        Initial guess of the duration [s].
    x_bounds, u_bounds : tuple of numpy.ndarray
        Lower and upper bounds (nx,), (nu,) at every point of the phase.
    path, integrand : casadi.Function, optional
        As for :meth:`PhaseGrid.build`.
    scales : GridScales, optional
        IPOPT scaling of the phase's states, derivatives, inputs and residual rows.
    duration_scale : float, optional
        Typical duration [s] that scales the time-scaled collocation rows
        (:meth:`PhaseGrid.build`); None: h in seconds.
    """

    fractions: np.ndarray
    duration_bounds: tuple[float, float]
    duration_init: float
    x_bounds: tuple[np.ndarray, np.ndarray]
    u_bounds: tuple[np.ndarray, np.ndarray]
    path: ca.Function | None = None
    integrand: ca.Function | None = None
    scales: GridScales | None = None
    duration_scale: float | None = None


@dataclass
class PhaseValues:
    """Numeric values of one collocated phase of a solved (or guessed) stride.

    Attributes
    ----------
    name, prefix : str
        Phase name and block prefix.
    duration : float
        T_j [s].
    t_start : float
        Start time of the phase within the stride [s].
    mesh_times : numpy.ndarray
        (N+1,) phase-local times of the mesh points [s].
    collocation_times : numpy.ndarray
        (N d,) phase-local times of the collocation points [s].
    X : numpy.ndarray
        (nx, N+1) states at the mesh points.
    Xc : numpy.ndarray
        (nx, N d) states at the collocation points.
    U : numpy.ndarray
        (nu, N) inputs, constant per interval.
    p : numpy.ndarray
        (np,) parameter vector of the phase.
    """

    name: str
    prefix: str
    duration: float
    t_start: float
    mesh_times: np.ndarray
    collocation_times: np.ndarray
    X: np.ndarray
    Xc: np.ndarray
    U: np.ndarray
    p: np.ndarray


@dataclass
class MultiphaseOCP:
    """A periodic stride of collocated phases inside an :class:`NLP`.

    Build with :meth:`build`.  Symbolic attributes (MX of the decision vector):
    ``durations`` (n,), ``stride_length``, ``grids`` (one :class:`PhaseGrid` per
    phase), ``params`` (one (np,) vector per phase), ``x_post`` / ``p_post`` (the
    transition map's outputs at the end of each phase), ``cyclic`` (the indices
    of p that are cyclic decision variables).
    """

    nlp: NLP
    names: list[str]
    phases: list[Phase]
    scheme: CollocationScheme
    setups: list[PhaseSetup]
    durations: ca.MX
    stride_length: ca.MX
    grids: list[PhaseGrid]
    params: list[ca.MX]
    x_post: list[ca.MX]
    p_post: list[ca.MX]
    cyclic: list[int]
    shift_state: int | None
    shift_params: list[int]
    prefixes: list[str] = field(default_factory=list)
    transition_outputs: list[dict] = field(default_factory=list)
    transition_variables: list[dict] = field(default_factory=list)
    _values_fn: ca.Function | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def stride_time(self) -> ca.MX:
        """T = sum_j T_j [s]."""
        return ca.sum1(self.durations)

    def prefix(self, j: int) -> str:
        return self.prefixes[j] if self.prefixes else phase_prefix(j, self.names[j])

    def x_start(self, j: int) -> ca.MX:
        return self.grids[j].X[:, 0]

    def x_end(self, j: int) -> ca.MX:
        return self.grids[j].X[:, -1]

    # ------------------------------------------------------------------ build
    @staticmethod
    def cyclic_entries(phases: Sequence[Phase], maps: Sequence,
                       readers: Sequence[Sequence[ca.Function]] = ()) -> list[int]:
        """Parameter entries that must be cyclic decision variables of p_0.

        An entry is cyclic when some transition of the stride writes it (its
        ``p_post`` entry depends on the state) and some phase reads it (its
        residual, or one of ``readers[j]``, depends on it) before any transition
        of the stride, counted from phase 0, has written it.
        """
        n_p = phases[0].np
        written = [_written(m, n_p) for m in maps]
        ever = np.any(written, axis=0)
        defined = np.zeros(n_p, dtype=bool)
        cyclic = np.zeros(n_p, dtype=bool)
        for j, ph in enumerate(phases):
            fns = [ph.residual] + [f for f in (readers[j] if j < len(readers) else ()) if f is not None]
            reads = np.zeros(n_p, dtype=bool)
            for f in fns:
                reads |= np.array(f.which_depends("p", list(f.name_out()), 1, False), dtype=bool)
            cyclic |= reads & ever & ~defined
            defined |= written[j]
        return [int(i) for i in np.flatnonzero(cyclic)]

    @classmethod
    def build(
        cls,
        nlp: NLP,
        phases: Sequence[Phase],
        maps: Sequence,
        scheme: CollocationScheme,
        setups: Sequence[PhaseSetup],
        p: ca.MX,
        shift_state: str | None = None,
        shift_params: Sequence[str] = (),
        stride_length_bounds: tuple[float, float] = (-np.inf, np.inf),
        stride_length_init: float = 0.0,
        stride_length_scale: float = 1.0,
        cyclic_init: np.ndarray | None = None,
        p_constant: np.ndarray | None = None,
        compile: bool = False,
        time_scaled: bool = False,
        durations: ca.MX | None = None,
        prefixes: Sequence[str] | None = None,
        on_phase: Callable | None = None,
    ) -> MultiphaseOCP:
        """Declare the stride's variables and constraints in ``nlp``.

        Parameters
        ----------
        nlp : NLP
        phases : sequence of Phase
            The n phases in stride order.
        maps : sequence of casadi.Function or ImplicitMap
            n transitions from the end of phase j to the start of phase (j + 1) mod n:
            an explicit map ``maps[j](x, p)`` returning ``x_post`` (nx_{j+1},) and
            ``p_post`` (np,) (by those output names), or an :class:`ImplicitMap`.
        scheme : CollocationScheme
        setups : sequence of PhaseSetup
            One per phase.
        p : casadi.MX
            (np,) base parameter vector (constants and the caller's decision
            variables); its cyclic entries are replaced in p_0.
        shift_state : str, optional
            Name of the state that advances by L over a stride (``"x"``); it
            must be a state of every phase.  None: fully periodic, L unused.
        shift_params : sequence of str
            Parameter names that advance by L over a stride (feet along the ground).
        stride_length_bounds, stride_length_init, stride_length_scale : float
            Bounds, guess and typical magnitude of L [m].
        cyclic_init : numpy.ndarray, optional
            Initial guess of the cyclic parameters.
        p_constant : numpy.ndarray, optional
            (np,) values of the entries of p that are the same constants in every phase
            (NaN elsewhere); they are folded into the phases' interval Functions
            (:meth:`PhaseGrid.build`).  An entry that a transition writes, or that is a
            cyclic variable, must be NaN.
        compile : bool
            Use the interval Functions compiled to C (:mod:`.kernels`).  The interval
            Function does not depend on the number of intervals, so one library serves
            every mesh of a phase (and both flights of a bound).
        time_scaled : bool
            Collocation rows ``h residual`` (:meth:`PhaseGrid.interval_function`): the free
            durations enter the collocation equations bilinearly, not as 1 / h.
        durations : casadi.MX, optional
            (n,) phase durations the caller declared already (e.g. before its design
            variables); default: the block ``durations`` declared here from the setups.
        prefixes : sequence of str, optional
            Block prefix of each phase (default ``<j>_<name>``, :func:`phase_prefix`).
        on_phase : callable, optional
            ``on_phase(j, grid, p_j)``, called right after phase j's grid is built: the
            caller's path constraints of that phase are declared with it.
        """
        n = len(phases)
        if not (len(maps) == len(setups) == n):
            raise ValueError(f"{n} phases, {len(maps)} maps, {len(setups)} setups")
        names = [ph.name for ph in phases]
        param_names = list(phases[0].param_names)
        for ph in phases:
            if list(ph.param_names) != param_names or ph.nu != phases[0].nu:
                raise ValueError("every phase of a stride must share the input size and parameter layout")
        shift_idx = None
        if shift_state is not None:
            for ph in phases:
                if shift_state not in ph.state_names:
                    raise ValueError(f"shift state {shift_state!r} is not a state of phase {ph.name}")
            shift_idx = list(phases[0].state_names).index(shift_state)
        sp_idx = [param_names.index(s) for s in shift_params]
        S_p = np.zeros(len(param_names))
        S_p[sp_idx] = 1.0

        if durations is None:
            lo = np.array([s.duration_bounds[0] for s in setups], float)
            hi = np.array([s.duration_bounds[1] for s in setups], float)
            init = np.array([s.duration_init for s in setups], float)
            T = nlp.variable("durations", n, lo, hi, init, scale=np.maximum(init, 1e-3))
        else:
            T = durations
        if shift_idx is not None:
            L = nlp.variable("stride_length", 1, stride_length_bounds[0], stride_length_bounds[1],
                             stride_length_init, scale=stride_length_scale)
        else:
            L = ca.MX(0.0)

        readers = [[s.path, s.integrand] for s in setups]
        cyclic = cls.cyclic_entries(phases, maps, readers)
        if p_constant is not None:
            p_constant = np.asarray(p_constant, dtype=float)
            written = np.any([_written(m, len(param_names)) for m in maps], axis=0)
            bad = [param_names[i] for i in np.flatnonzero(~np.isnan(p_constant) & written)]
            bad += [param_names[i] for i in cyclic if not np.isnan(p_constant[i])]
            if bad:
                raise ValueError("p_constant must be NaN at the parameters that transitions write: "
                                 + ", ".join(sorted(set(bad))))
        p = ca.MX(p) if not isinstance(p, ca.MX) else p
        if cyclic:
            init = np.zeros(len(cyclic)) if cyclic_init is None else np.asarray(cyclic_init, float)
            c = nlp.variable("cyclic_params", len(cyclic), init=init)
            parts = [p[i] for i in range(p.shape[0])]
            for k, i in enumerate(cyclic):
                parts[i] = c[k]
            p0 = ca.vertcat(*parts)
        else:
            c = None
            p0 = p

        prefixes = list(prefixes) if prefixes is not None else [phase_prefix(j, ph.name) for j, ph in enumerate(phases)]
        grids, params, p_post, outputs = [], [], [], []
        x_post: list = [None] * n
        pj = p0
        for j, (ph, setup, mp) in enumerate(zip(phases, setups, maps)):
            grid = PhaseGrid.build(nlp, ph, scheme, setup.fractions, T[j], pj, setup.x_bounds, setup.u_bounds,
                                   path=setup.path, integrand=setup.integrand, prefix=prefixes[j],
                                   scales=setup.scales, p_constant=p_constant, compile=compile,
                                   time_scaled=time_scaled, duration_scale=setup.duration_scale)
            grids.append(grid)
            params.append(pj)
            if on_phase is not None:
                on_phase(j, grid, pj)
            if isinstance(mp, ImplicitMap):
                out, p_next = {}, pj
            else:
                out = mp(x=grid.X[:, -1], p=pj)
                p_next = out["p_post"]
                x_post[j] = out["x_post"]
            outputs.append(out)
            p_post.append(p_next)
            pj = p_next
        variables: list[dict] = []
        for j, mp in enumerate(maps):
            if not isinstance(mp, ImplicitMap):
                variables.append({})
                continue
            tr = mp.transition
            z = {v: nlp.variable(f"{tr.name}.{v}", size, scale=mp.variable_scales.get(v, 1.0))
                 for v, size in tr.variables}
            xe = grids[j].X[:, -1]
            nlp.constraint(f"{tr.name}.equations", tr.residual(xe, *z.values(), params[j]), 0, 0,
                           scale=mp.residual_scale)
            post = tr.post(xe, *z.values())
            post = [post] if isinstance(post, ca.MX) else list(post)
            outputs[j] = dict(zip(tr.post.name_out(), post))
            x_post[j] = post[0]
            variables.append(z)

        for j in range(n - 1):
            sc = setups[j + 1].scales.x if setups[j + 1].scales is not None else 1.0
            nlp.constraint(f"transition.{j}", grids[j + 1].X[:, 0] - x_post[j], 0, 0, scale=sc)
        S_x = np.zeros(phases[0].nx)
        if shift_idx is not None:
            S_x[shift_idx] = 1.0
        sc0 = setups[0].scales.x if setups[0].scales is not None else 1.0
        shifted = x_post[-1] - L * ca.DM(S_x) if shift_idx is not None else x_post[-1]
        nlp.constraint("periodicity", grids[0].X[:, 0] - shifted, 0, 0, scale=sc0)
        if cyclic:
            wrap = ca.vertcat(*[p_post[-1][i] - L * S_p[i] for i in cyclic])
            nlp.constraint("periodicity.params", c - wrap, 0, 0)
        if shift_idx is not None:
            # Anchor: x_0(0)[shift] = 0 (column 0 of the phase-0 mesh block).
            blk = nlp.blocks[f"{phase_prefix(0, names[0])}.X"]
            lb, ub = blk.lb.copy(), blk.ub.copy()
            lb[shift_idx, 0] = ub[shift_idx, 0] = 0.0
            nlp.set_bounds(blk.name, lb, ub)
            init = blk.init.copy()
            init[shift_idx, 0] = 0.0
            nlp.set_initial(blk.name, init)
        return cls(nlp=nlp, names=names, phases=list(phases), scheme=scheme, setups=list(setups), durations=T,
                   stride_length=L, grids=grids, params=params, x_post=x_post, p_post=p_post, cyclic=cyclic,
                   shift_state=shift_idx, shift_params=sp_idx, prefixes=prefixes, transition_outputs=outputs,
                   transition_variables=variables)

    # ---------------------------------------------------------- numbers out
    def _values_function(self) -> ca.Function:
        if self._values_fn is None:
            outs = [self.durations]
            for g, pj in zip(self.grids, self.params):
                outs += [g.X, g.Xc, g.U, pj]
            self._values_fn = ca.Function("multiphase_values", [self.nlp.w_sym()], outs)
        return self._values_fn

    def values(self, w) -> list[PhaseValues]:
        """Numeric :class:`PhaseValues` of every phase at decision vector ``w``
        (an :class:`NLPResult` or a vector)."""
        w = w.w if isinstance(w, NLPResult) else np.asarray(w, float)
        out = self._values_function()(w)
        out = [np.array(o) for o in out]
        durations = out[0].ravel()
        starts = np.r_[0.0, np.cumsum(durations)[:-1]]
        vals = []
        for j, g in enumerate(self.grids):
            X, Xc, U, pj = out[1 + 4 * j: 5 + 4 * j]
            times = g.times(float(durations[j]))
            vals.append(PhaseValues(name=self.names[j], prefix=self.prefix(j), duration=float(durations[j]),
                                    t_start=float(starts[j]), mesh_times=times["mesh"],
                                    collocation_times=times["collocation"], X=X, Xc=Xc, U=U, p=pj.ravel()))
        return vals

    def guess_vector(self, values: dict[str, np.ndarray], phase_states: Sequence[dict]) -> dict:
        """Block values of the stride's variables from per-phase guesses.

        Parameters
        ----------
        values : dict
            Block values already known (design variables, ...); updated in place.
        phase_states : sequence of dict
            One per phase with ``X`` (nx, N+1), ``Xc`` (nx, N d), ``U`` (nu, N),
            ``A0`` (nx, N) and, for Legendre, ``A1`` (nx, N).
        """
        radau = self.scheme.end_is_collocated
        for j, st in enumerate(phase_states):
            pre = self.prefix(j)
            values[f"{pre}.X"] = st["X"][:, :1] if radau else st["X"]
            values[f"{pre}.Xc"] = st["Xc"]
            values[f"{pre}.U"] = st["U"]
            values[f"{pre}.A0"] = st["A0"]
            if not radau:
                values[f"{pre}.A1"] = st["A1"]
        return values


__all__ = ["ImplicitMap", "MultiphaseOCP", "PhaseSetup", "PhaseValues", "phase_prefix", "validate_sequence"]
