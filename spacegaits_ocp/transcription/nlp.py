"""A nonlinear program assembled from named blocks, solved with IPOPT.

Notation
--------
w        the decision vector: the blocks in the order they were declared, each
         block stored column-major (``casadi.MX.sym(name, rows, cols)``).
g        the constraint vector: the named constraint groups in declaration order.
lbw, ubw, lbg, ubg   bounds of the same shapes.

Values are read back by block name (:meth:`NLPResult.block`), never by stride.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from spacegaits_ocp.transcription.assembly import (
    AssemblyDeclined,
    KernelAssembly,
    KernelCall,
)

#: IPOPT options for a solve warm-started from a nearby solution (another mesh, a neighbouring
#: problem): a small initial barrier and bound push, so that IPOPT does not first pull the
#: guess away from the bounds it sits on.
WARM_OPTIONS = {"mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6}


def _fit(value, shape: tuple[int, int]) -> np.ndarray:
    """A scalar broadcast to ``shape``, or an array of exactly ``shape[0] * shape[1]`` entries."""
    a = np.asarray(value, dtype=float)
    if a.size == 1:
        return np.full(shape, float(a.ravel()[0]))
    if a.size != shape[0] * shape[1]:
        raise ValueError(f"value of {a.shape} does not fit a block of shape {shape}")
    return a.reshape(shape, order="F") if a.ndim == 1 else a.reshape(shape).copy()


@dataclass
class _Block:
    name: str
    sym: ca.MX
    shape: tuple[int, int]
    offset: int
    lb: np.ndarray
    ub: np.ndarray
    init: np.ndarray
    scale: np.ndarray

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass
class _KeyTerm:
    """How a problem-file value moves a bound or enters a constraint (:meth:`NLP.key_bound`,
    :meth:`NLP.key_expression`)."""

    key: str
    target: str
    kind: str
    lower: object
    upper: object
    derivative: object
    unit: str


@dataclass
class NLPResult:
    """What one IPOPT run returned.

    Attributes
    ----------
    w : numpy.ndarray
        Decision vector at the solution.
    lam_w, lam_g : numpy.ndarray
        Multipliers of the bounds and constraints of the physical problem (the Lagrangian is
        f + lam_g^T g + lam_w^T w; positive where an upper bound is active, negative where a
        lower one is): d f* / d(active bound) = -lam.
    g : numpy.ndarray
        Constraint values at the solution.
    f : float
        Objective value.
    status : str
        IPOPT's return status (``Solve_Succeeded``, ``Infeasible_Problem_Detected``, ...).
    success : bool
        IPOPT reported success (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``).
    iterations : int
    wall_time : float
        Wall time of the solver call [s].
    time_function_eval : float
        Wall time spent in function evaluations (objective, constraints,
        derivatives) [s], from ``solver.stats()``.
    max_violation : float
        Largest constraint or bound violation at the solution.
    """

    w: np.ndarray
    lam_w: np.ndarray
    lam_g: np.ndarray
    g: np.ndarray
    f: float
    status: str
    success: bool
    iterations: int
    wall_time: float
    time_function_eval: float
    max_violation: float
    blocks: dict = field(repr=False, default_factory=dict)

    def block(self, name: str) -> np.ndarray:
        """Value of a named block, with its declared shape."""
        b = self.blocks[name]
        return self.w[b.offset : b.offset + b.size].reshape(b.shape, order="F")


class NLP:
    """Builder of an NLP from named variable blocks and constraint groups."""

    def __init__(self):
        self._blocks: dict[str, _Block] = {}
        self._size = 0
        self._g: list[tuple[str, ca.MX, np.ndarray, np.ndarray]] = []
        self._f = ca.MX(0)
        self._solvers: dict[str, ca.Function] = {}
        self._kernel_calls: list[KernelCall] = []
        self._assembled: dict[str, ca.Function] | None = None
        #: How IPOPT's constraint Jacobian and Hessian of the Lagrangian are computed, per solver
        #: name: ``"kernels"`` (assembled from the interval kernels' blocks, :mod:`.assembly`) or
        #: ``"casadi"`` (CasADi's automatic differentiation of the whole graph).
        self.derivatives_method: dict[str, str] = {}
        #: Why the kernel assembly was declined (None when it was not).
        self.assembly_declined: str | None = None
        #: IPOPT minimises objective_scale * f (a typical magnitude of f's inverse).
        self.objective_scale = 1.0
        self._keys: list[_KeyTerm] = []

    # ----- declaration -----
    def variable(self, name: str, shape, lb=-np.inf, ub=np.inf, init=0.0, scale=1.0) -> ca.MX:
        """Declare a block of decision variables; returns its MX symbol (shape).

        ``scale`` (scalar, (rows,) or shape) is the block's typical magnitude in its
        physical unit: IPOPT works on w / scale.  Everything outside the solver call
        (symbols, bounds, guesses, results) stays physical.
        """
        if name in self._blocks:
            raise ValueError(f"variable block {name!r} declared twice")
        shape = (shape, 1) if isinstance(shape, int) else tuple(shape)
        sym = ca.MX.sym(name, *shape)
        sc = np.asarray(scale, float)
        if sc.ndim == 1 and sc.size == shape[0] and shape[1] > 1:
            sc = np.tile(sc[:, None], (1, shape[1]))
        self._blocks[name] = _Block(name, sym, shape, self._size, _fit(lb, shape), _fit(ub, shape),
                                    _fit(init, shape), _fit(sc, shape))
        self._size += shape[0] * shape[1]
        return sym

    def constraint(self, name: str, expr, lb, ub, scale=1.0) -> None:
        """Add ``lb <= expr <= ub`` (expr flattened column-major).

        ``scale`` (scalar, or one value per row of a matrix expr, or one per entry) is the
        constraint's typical magnitude: IPOPT sees expr / scale.
        """
        expr = ca.MX(expr) if not isinstance(expr, ca.MX) else expr
        rows, cols = expr.shape
        sc = np.asarray(scale, float)
        if sc.ndim == 1 and sc.size == rows and cols > 1:
            sc = np.tile(sc, cols)
        expr = ca.vec(expr)
        n = expr.shape[0]
        self._g.append((name, expr, np.broadcast_to(np.asarray(lb, float), (n,)).copy(),
                        np.broadcast_to(np.asarray(ub, float), (n,)).copy(),
                        np.broadcast_to(sc, (n,)).copy()))

    def kernel_map(self, F: ca.Function, n: int, args: list, reduced=(), library=None) -> list[ca.MX]:
        """``F`` mapped over ``n`` intervals and called on ``args`` (inputs in ``reduced`` are
        shared by all intervals); returns the outputs.  The NLP remembers the call, so that the
        constraint Jacobian and the Hessian of the Lagrangian can be assembled from F's own
        derivative blocks (:meth:`assembled_derivatives`; ``library``: the compiled library holding
        them, see :func:`.kernels.compiled_kernel`; None: from F's SX)."""
        call = KernelCall(F, n, tuple(reduced), list(args), [], library)
        outs = call.mapped(F)(*args)
        call.outputs = [outs] if isinstance(outs, ca.MX) else list(outs)
        self._kernel_calls.append(call)
        return call.outputs

    def minimize(self, f) -> None:
        self._f = ca.MX(f)

    # ----- what moves with a problem-file value -----
    def key_bound(self, key: str, target: str, lower=0.0, upper=0.0, unit: str = "") -> None:
        """Record that the problem-file value ``key`` sets the bounds of ``target`` (a variable block
        or a constraint group): d lb / d key = ``lower``, d ub / d key = ``upper`` (scalars or one
        value per entry), for :meth:`sensitivities`."""
        self._keys.append(_KeyTerm(key, target, "bound", lower, upper, None, unit))

    def key_expression(self, key: str, group: str, derivative, unit: str = "") -> None:
        """Record that the problem-file value ``key`` enters constraint group ``group`` itself:
        ``derivative`` (an expression of w, one entry per row, or a constant) is d g / d key."""
        self._keys.append(_KeyTerm(key, group, "expression", 0.0, 0.0, derivative, unit))

    def sensitivities(self, res: NLPResult, active_tolerance: float = 1e-6) -> list[dict]:
        """First-order change of the optimal objective per unit of each recorded problem-file value,
        at ``res`` (the envelope theorem: d f* / d p = lam^T (d g / d p - d(active bound) / d p)),
        summed over the mesh; with the number of rows whose multiplier is active (|lam| above
        ``active_tolerance`` times the largest multiplier).

        Returns
        -------
        list of dict
            ``key``, ``constraint`` (block or group), ``d_cost_d_value``, ``active_rows``,
            ``rows``, ``unit``, in declaration order; one entry per (key, constraint).
        """
        groups = {name: (off, size) for name, off, size in self.constraint_groups()}
        lam_all = np.r_[np.abs(res.lam_w), np.abs(res.lam_g)]
        floor = active_tolerance * max(float(lam_all.max()) if lam_all.size else 0.0, 1e-300)
        # every symbolic d g / d key at res.w, from one Function of w
        symbolic = [t for t in self._keys if t.kind == "expression" and isinstance(t.derivative, (ca.MX, ca.SX))]
        evaluated = {}
        if symbolic:
            values = self.function("key_derivatives", ca.vertcat(*[ca.vec(t.derivative) for t in symbolic]))(res.w)
            values = np.array(values).ravel()
            ends = np.cumsum([t.derivative.numel() for t in symbolic])
            evaluated = {id(t): v for t, v in zip(symbolic, np.split(values, ends[:-1]))}
        out = []
        for term in self._keys:
            if term.target in self._blocks:
                b = self._blocks[term.target]
                lam = res.lam_w[b.offset:b.offset + b.size]
            else:
                off, size = groups[term.target]
                lam = res.lam_g[off:off + size]
            n = lam.size
            if term.kind == "bound":
                dlb = np.broadcast_to(np.ravel(np.asarray(term.lower, float), order="F"), (n,)) \
                    if np.size(term.lower) in (1, n) else np.ravel(term.lower, order="F")
                dub = np.broadcast_to(np.ravel(np.asarray(term.upper, float), order="F"), (n,)) \
                    if np.size(term.upper) in (1, n) else np.ravel(term.upper, order="F")
                value = float(-np.sum(np.where(lam > 0, lam * dub, lam * dlb)))
            else:
                d = evaluated.get(id(term), term.derivative)
                value = float(np.sum(lam * np.broadcast_to(np.asarray(d, float).ravel(), (n,))))
            out.append({"key": term.key, "constraint": term.target, "d_cost_d_value": value,
                        "active_rows": int(np.sum(np.abs(lam) > floor)), "rows": int(n), "unit": term.unit})
        return out

    def active_groups(self, res: NLPResult, active_tolerance: float = 1e-6) -> list[dict]:
        """The inequality constraint groups and variable blocks with active rows at ``res``: name,
        rows active, largest |lam| (the physical multiplier)."""
        lam_all = np.r_[np.abs(res.lam_w), np.abs(res.lam_g)]
        floor = active_tolerance * max(float(lam_all.max()) if lam_all.size else 0.0, 1e-300)
        out = []
        for name, off, size in self.constraint_groups():
            _, _, lb, ub, _ = self._g[[g[0] for g in self._g].index(name)]
            if np.all(lb == ub):
                continue  # equalities are always active
            lam = np.abs(res.lam_g[off:off + size])
            if np.any(lam > floor):
                out.append({"name": name, "kind": "constraint", "active_rows": int(np.sum(lam > floor)),
                            "rows": int(size), "max_multiplier": float(lam.max())})
        for name, b in self._blocks.items():
            lam = np.abs(res.lam_w[b.offset:b.offset + b.size])
            fixed = np.ravel(b.lb, order="F") == np.ravel(b.ub, order="F")
            lam = np.where(fixed, 0.0, lam)
            if np.any(lam > floor):
                out.append({"name": name, "kind": "bound", "active_rows": int(np.sum(lam > floor)),
                            "rows": int(b.size), "max_multiplier": float(lam.max())})
        return out

    # ----- access -----
    @property
    def blocks(self) -> dict[str, _Block]:
        return self._blocks

    def set_bounds(self, name: str, lb=None, ub=None) -> None:
        b = self._blocks[name]
        if lb is not None:
            b.lb = _fit(lb, b.shape)
        if ub is not None:
            b.ub = _fit(ub, b.shape)

    def set_initial(self, name: str, value) -> None:
        b = self._blocks[name]
        b.init = _fit(value, b.shape)

    def initial_vector(self) -> np.ndarray:
        return np.concatenate([b.init.ravel(order="F") for b in self._blocks.values()])

    def vector(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """Decision vector from block values (missing blocks take their initial value)."""
        parts = []
        for name, b in self._blocks.items():
            parts.append(_fit(values.get(name, b.init), b.shape).ravel(order="F"))
        return np.concatenate(parts)

    def w_sym(self) -> ca.MX:
        return ca.vertcat(*[ca.vec(b.sym) for b in self._blocks.values()])

    def g_sym(self) -> ca.MX:
        return ca.vertcat(*[e for _, e, _, _, _ in self._g])

    def constraint_groups(self) -> list[tuple[str, int, int]]:
        """(name, offset, size) of every constraint group."""
        out, off = [], 0
        for name, e, _, _, _ in self._g:
            out.append((name, off, e.shape[0]))
            off += e.shape[0]
        return out

    def function(self, name: str, expr) -> ca.Function:
        """A Function of the decision vector w, e.g. to evaluate a cost on a solution."""
        return ca.Function(name, [self.w_sym()], [expr])

    # ----- solving -----
    def assembled_derivatives(self) -> dict[str, ca.Function] | None:
        """IPOPT's ``jac_g`` and ``hess_lag`` Functions assembled from the kernel calls (in the
        scaled variables of :meth:`build_solver`), or None when there are no kernel calls or the
        NLP's structure does not allow it (:attr:`assembly_declined` says why).  Built once."""
        if self._assembled is None and self._kernel_calls and self.assembly_declined is None:
            self._scales()
            try:
                asm = KernelAssembly(self.w_sym(), self._wscale, self._f, self.g_sym(), self.objective_scale,
                                     self._gscale, self._kernel_calls)
                self._assembled = {"jac_g": asm.jacobian(), "hess_lag": asm.hessian()}
            except AssemblyDeclined as why:
                self.assembly_declined = str(why)
        return self._assembled

    def scaled_problem(self) -> dict[str, ca.MX]:
        """The NLP as IPOPT sees it: ``{"x": z, "f": c_f f(s z), "g": g(s z) / s_g}`` (z the
        scaled decision vector, s the blocks' scales, c_f :attr:`objective_scale`, s_g the
        constraint scales)."""
        self._scales()
        z = ca.MX.sym("z", self._size)
        fg = ca.Function("fg", [self.w_sym()], [self._f, self.g_sym()])
        f, g = fg(ca.DM(self._wscale) * z)
        return {"x": z, "f": f * self.objective_scale, "g": g / ca.DM(self._gscale)}

    def _scales(self) -> None:
        self._wscale = np.concatenate([b.scale.ravel(order="F") for b in self._blocks.values()])
        self._gscale = np.concatenate([sc for _, _, _, _, sc in self._g]) if self._g else np.zeros(0)

    def build_solver(self, ipopt_options: dict | None = None, expand: bool = True,
                     name: str = "default", derivatives: str = "kernels") -> float:
        """Create an IPOPT solver of this NLP under ``name`` (several may coexist, e.g. cold-
        and warm-start options); returns the build time [s].

        ``derivatives``: ``"kernels"`` assembles the constraint Jacobian and the Hessian of the
        Lagrangian from the interval kernels' blocks (:meth:`assembled_derivatives`; not with
        ``expand``; CasADi's when the assembly declines), ``"casadi"`` leaves both to CasADi's
        automatic differentiation.  Both give the same matrices to rounding (tests/test_assembly.py).
        """
        if derivatives not in ("kernels", "casadi"):
            raise ValueError(f"derivatives must be 'kernels' or 'casadi', got {derivatives!r}")
        t0 = time.perf_counter()
        nlp = self.scaled_problem()
        opts = {
            "expand": expand,
            "record_time": True,
            "print_time": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "max_iter": 3000,
                "tol": 1e-8,
                "hessian_approximation": "exact",
                "linear_solver": "mumps",
                # MUMPS's workspace: 100 % above its estimate (IPOPT's default 1000 % allocated
                # and zeroed a tenth of the factorisation time on the biped; IPOPT enlarges it
                # when MUMPS asks for more)
                "mumps_mem_percent": 100,
            },
        }
        if ipopt_options:
            opts["ipopt"].update(ipopt_options)
        assembled = self.assembled_derivatives() if derivatives == "kernels" and not expand else None
        if assembled is not None:
            opts.update(assembled)
        self.derivatives_method[name] = "kernels" if assembled is not None else "casadi"
        self._solvers[name] = ca.nlpsol(f"gait_nlp_{name}", "ipopt", nlp, opts)
        self._lbg = np.concatenate([lb for _, _, lb, _, _ in self._g])
        self._ubg = np.concatenate([ub for _, _, _, ub, _ in self._g])
        return time.perf_counter() - t0

    def solve(self, w0: np.ndarray | None = None, lam_g0=None, lam_w0=None,
              solver: str = "default") -> NLPResult:
        """Solve from w0 (physical units) with the solver built under ``solver``."""
        if solver not in self._solvers:
            self.build_solver(name=solver)
        ipopt = self._solvers[solver]
        lbw = np.concatenate([b.lb.ravel(order="F") for b in self._blocks.values()])
        ubw = np.concatenate([b.ub.ravel(order="F") for b in self._blocks.values()])
        w0 = self.initial_vector() if w0 is None else np.asarray(w0, float)
        w0 = np.clip(w0, lbw, ubw)
        ws, gs = self._wscale, self._gscale
        args = dict(x0=w0 / ws, lbx=lbw / ws, ubx=ubw / ws, lbg=self._lbg / gs, ubg=self._ubg / gs)
        if lam_g0 is not None:
            args["lam_g0"] = np.asarray(lam_g0) * gs * self.objective_scale
        if lam_w0 is not None:
            args["lam_x0"] = np.asarray(lam_w0) * ws * self.objective_scale
        t0 = time.perf_counter()
        sol = ipopt(**args)
        wall = time.perf_counter() - t0
        st = ipopt.stats()
        w = np.array(sol["x"]).ravel() * ws
        g = np.array(sol["g"]).ravel() * gs
        viol = max(
            float(np.max(np.r_[0.0, self._lbg - g, g - self._ubg])),
            float(np.max(np.r_[0.0, lbw - w, w - ubw])),
        )
        t_fun = sum(
            v for key, v in st.items() if key.startswith("t_wall_nlp_") and isinstance(v, float)
        )
        status = str(st.get("return_status", "unknown"))
        return NLPResult(
            w=w,
            lam_w=np.array(sol["lam_x"]).ravel() / (ws * self.objective_scale),
            lam_g=np.array(sol["lam_g"]).ravel() / (gs * self.objective_scale),
            g=g,
            f=float(sol["f"]) / self.objective_scale,
            status=status,
            success=status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
            iterations=int(st.get("iter_count", -1)),
            wall_time=wall,
            time_function_eval=t_fun,
            max_violation=viol,
            blocks=self._blocks,
        )
