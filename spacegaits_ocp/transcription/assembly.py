"""IPOPT's constraint Jacobian and Hessian of the Lagrangian, assembled from the interval
kernels' own derivative blocks.

CasADi's automatic derivatives of an MX NLP push one direction per colour of the sparsity
through every mapped interval kernel (biped, Radau 5, N = 30: 41 directions for the Hessian,
about 15 ms per evaluation).  Here each kernel's Jacobian and Hessian blocks are evaluated once
per interval (compiled, :mod:`.kernels`) and scattered into the NLP's matrices by one constant
sparse matrix each; only what lies outside the kernels (impact map, transitions, costs) is left
to CasADi.

Notation
--------
z        (n,) the decision vector IPOPT sees; w = s * z the physical one (s (n,) the scales).
f, g     objective and constraints (m,) as expressions of w; IPOPT's are c_f f(s z) and
         g(s z) / s_g, and its Lagrangian L(z) = sigma c_f f + lam^T (g / s_g).
F        an interval Function mapped over N intervals, Y = map(F)(Z_1, .., Z_m); Z_i (n_i, N),
         or (n_i, 1) for an input shared by all intervals (``reduced``).
Y        the map outputs of every kernel call, as symbols.  The assembly needs f and g affine
         in Y with constant coefficients c_Y (1, nY) and G_Y (m, nY) (outputs that enter the
         objective and constraints linearly); otherwise it declines and CasADi's derivatives
         are used.  f0(z), g0(z): f and g with Y = 0.
v        (n + n_q,) = [z; q].  Every kernel input entry is ``a * v[j]`` for one j (or a
         constant): an entry of z times its scale, or an entry of q, which collects the input
         entries that are not such a selection of z (e.g. a parameter written by a nonlinear
         transition), q = Q(z).  P_k selects interval k's stacked inputs z_k from v.
Ybar     (nY,) = sigma c_f c_Y^T + G_Y^T (lam / s_g), the multipliers of the outputs.
Jacobian J   = d(g0 / s_g)/dz + diag(1/s_g) G_Y blkdiag_k(dF/dz_k) P_k E,  E = dv/dz = [I; Q'(z)].
Hessian  H   = triu( hess_z L0 + E^T H_v E + sum_i qbar_i hess_z Q_i ),
         H_v = sum_k P_k^T hess_zk(Ybar_k^T F(z_k)) P_k,  qbar = d(Ybar^T Y)/dq,
         L0 = sigma c_f f0 + lam^T (g0 / s_g).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from pathlib import Path

import casadi as ca
import numpy as np

from spacegaits_ocp.fast_function import PerFunction
from spacegaits_ocp.transcription.kernels import (
    constraint_jacobian_kernel,
    lagrangian_hessian_kernel,
)

#: The interval kernels' derivative Functions, by kernel: a refined mesh's NLP has the same
#: interval Function (the collocation's kernel cache) and reuses them instead of loading them
#: from its library and wrapping them again.
_DERIVATIVE_KERNELS = PerFunction(32)


@dataclass
class KernelCall:
    """One mapped interval Function inside an NLP's graph.

    Attributes
    ----------
    F : casadi.Function
        The interval Function (SX, or the ``external`` of a compiled library).
    n : int
        Number of intervals (map size).
    reduced : tuple of int
        Inputs shared by every interval (``Function.map``'s ``reduce_in``).
    args : list of casadi.MX
        The map's inputs, expressions of the decision vector w.
    outputs : list of casadi.MX
        The map's outputs, as used in the objective and constraints.
    library : pathlib.Path or None
        The compiled library holding F's derivative blocks (None: build them from F's SX).
    """

    F: ca.Function
    n: int
    reduced: tuple
    args: list
    outputs: list
    library: Path | None = None

    @property
    def map_name(self) -> str:
        """Name of F's map (:meth:`mapped`)."""
        return _map_name(self.F)

    def mapped(self, fn: ca.Function) -> ca.Function:
        """``fn`` (with F's inputs first) mapped like F."""
        return fn.map(_map_name(fn), "serial", self.n, list(self.reduced), [])


def _map_name(fn: ca.Function) -> str:
    return f"{fn.name()}_map"


class AssemblyDeclined(Exception):
    """The NLP's structure does not allow the assembly (the reason is the message)."""


@dataclass
class _CallLayout:
    """Where one call's stacked interval inputs and outputs sit."""

    call: KernelCall
    inputs_v: list      # the map's inputs with q's entries as symbols
    v_index: np.ndarray  # (N, nz) index into v of each stacked input entry (-1: constant)
    v_factor: np.ndarray  # (N, nz) its factor a
    y_index: np.ndarray  # (N, ny) index into Y of each stacked output entry
    has_q: bool


class KernelAssembly:
    """The NLP's structure around its kernel calls (see the module's Notation).

    Parameters
    ----------
    w : casadi.MX
        (n,) the physical decision vector (the vertcat of the NLP's block symbols).
    scale_w : numpy.ndarray
        (n,) s, w = s z.
    f, g : casadi.MX
        Objective (scalar) and constraints (m,) as expressions of w.
    objective_scale : float
        c_f.
    scale_g : numpy.ndarray
        (m,) s_g.
    calls : list of KernelCall
        Every mapped interval Function whose outputs f and g use.

    Raises
    ------
    AssemblyDeclined
        When the objective or a constraint is nonlinear in a kernel output, a kernel input or
        output is sparse, or a kernel call survives the substitution of its outputs.
    """

    def __init__(self, w: ca.MX, scale_w: np.ndarray, f: ca.MX, g: ca.MX, objective_scale: float,
                 scale_g: np.ndarray, calls: list[KernelCall]):
        n, m = w.numel(), g.numel()
        self.n, self.m = n, m
        self.z = z = ca.MX.sym("x", n)
        self.sigma = ca.MX.sym("lam_f")
        self.lam = ca.MX.sym("lam_g", m)
        self.inv_sg = 1.0 / np.asarray(scale_g, float)
        self.c_f = objective_scale
        zs = ca.DM(scale_w) * z
        # w's blocks replaced by slices of s z: flat graphs in z (a nested Function's
        # derivatives would differentiate all of its outputs, asked for or not)
        blocks = [ca.MX(v) for v in w.primitives()]
        pieces, k0 = [], 0
        for b in blocks:
            pieces.append(ca.reshape(zs[k0:k0 + b.numel()], b.shape))
            k0 += b.numel()

        outs = [y for c in calls for y in c.outputs]
        Y = [ca.MX.sym(f"y{i}", y.sparsity()) for i, y in enumerate(outs)]
        fY, gY = ca.graph_substitute([f, g], outs, Y)
        names = {c.map_name for c in calls}
        probe = ca.Function("substituted", [w, *Y], [fY, gY])
        for k in range(probe.n_instructions()):
            e = probe.instruction_MX(k)
            if e.is_call() and e.which_function().name() in names:
                raise AssemblyDeclined("a kernel call is left in the graph after substituting its outputs")
        Yv = ca.vertcat(*[ca.vec(y) for y in Y])
        dfY, dgY = ca.jacobian(fY, Yv), ca.jacobian(gY, Yv)
        if ca.depends_on(ca.vertcat(dfY, dgY), ca.vertcat(w, Yv)):
            raise AssemblyDeclined("the objective or a constraint is nonlinear in a kernel output")
        cf, cg = ca.Function("coefficients", [w, *Y], [dfY, dgY])(np.zeros(n), *[0] * len(Y))
        self.G_Y = _Csc(cg)  # (m, nY)
        c_Y = np.asarray(ca.densify(cf)).ravel()
        self.Ybar = self.sigma * objective_scale * ca.DM(c_Y) + ca.mtimes(
            ca.mtimes(ca.diag(ca.DM(self.inv_sg)), cg).T, self.lam)
        f0, g0 = ca.graph_substitute([f, g], outs, [ca.DM.zeros(y.sparsity()) for y in Y])
        self.f0, self.g0 = ca.substitute([f0, g0], blocks, pieces)
        self.g_full = ca.substitute([g], blocks, pieces)[0]

        # ----- kernel inputs as selections of v = [z; q]
        q_exprs: list[ca.MX] = []
        q_syms: list[ca.MX] = []
        self.layouts: list[_CallLayout] = []
        y_off = 0
        for c in calls:
            args_z = ca.substitute(list(c.args), blocks, pieces)
            inputs_v, v_col, v_val = [], [], []
            for i, a in enumerate(args_z):
                if not c.F.sparsity_in(i).is_dense():
                    raise AssemblyDeclined(f"input {c.F.name_in(i)} of {c.F.name()} is sparse")
                col, val, a_v = _as_selection(ca.vec(a), z, n, q_exprs, q_syms)
                inputs_v.append(ca.reshape(a_v, a.shape))
                v_col.append(col)
                v_val.append(val)
            vi, va = _per_interval([c.F.sparsity_in(i).numel() for i in range(c.F.n_in())], c.n,
                                   c.reduced, v_col, v_val)
            for j in range(c.F.n_out()):
                if not c.F.sparsity_out(j).is_dense():
                    raise AssemblyDeclined(f"output {c.F.name_out(j)} of {c.F.name()} is sparse")
            sizes_out = [c.F.sparsity_out(j).numel() for j in range(c.F.n_out())]
            y_start = y_off + np.r_[0, np.cumsum([c.n * s for s in sizes_out])]
            yi, _ = _per_interval(sizes_out, c.n, (), [y_start[j] + np.arange(c.n * s) for j, s in
                                                       enumerate(sizes_out)],
                                  [np.ones(c.n * s) for s in sizes_out])
            y_off = y_start[-1]
            self.layouts.append(_CallLayout(c, inputs_v, vi.astype(np.int64), va, yi.astype(np.int64),
                                            bool(np.any(vi >= n))))
        self.n_q = len(q_exprs)
        self.q = ca.vertcat(*q_syms) if q_syms else ca.MX(0, 1)
        self.Qz = ca.vertcat(*q_exprs) if q_exprs else ca.MX(0, 1)
        self.Qp = ca.jacobian(self.Qz, z) if q_exprs else None

    # ------------------------------------------------------------------ Jacobian
    def jacobian(self) -> ca.Function:
        """IPOPT's ``jac_g`` Function ``(x, p) -> (g, jac_g_x)`` in the scaled z."""
        n, n_v = self.n, self.n + self.n_q
        G = self.G_Y
        local_nz, rows, cols, vals, src = [], [], [], [], []
        src_off = 0
        for lay in self.layouts:
            _, nz_c, r_loc, c_loc, nnz = _mapped_blocks(
                lay, _DERIVATIVE_KERNELS.get(lay.call.F, partial(constraint_jacobian_kernel, lay.call.F, lay.call.library),
                                             "jacobian", lay.call.library))
            local_nz.append(nz_c)
            yk = lay.y_index[:, r_loc].ravel()        # Y entry of each (interval, local nonzero)
            vk = lay.v_index[:, c_loc].ravel()
            ak = lay.v_factor[:, c_loc].ravel()
            sk = src_off + np.arange(yk.size)
            # every constraint row that Y entry yk enters, with its coefficient
            counts = np.diff(G.indptr)[yk]
            keep = (vk >= 0) & (counts > 0)
            yk, vk, ak, sk, counts = yk[keep], vk[keep], ak[keep], sk[keep], counts[keep]
            starts = G.indptr[yk]
            idx = np.repeat(starts - np.r_[0, np.cumsum(counts)[:-1]], counts) + np.arange(counts.sum())
            rows.append(G.indices[idx])
            cols.append(np.repeat(vk, counts))
            vals.append(G.data[idx] * self.inv_sg[G.indices[idx]] * np.repeat(ak, counts))
            src.append(np.repeat(sk, counts))
            src_off += lay.call.n * nnz
        J_v = _scatter(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), np.concatenate(src),
                       (self.m, n_v), src_off, ca.vertcat(*local_nz))
        J = ca.jacobian(self.g0 * ca.DM(self.inv_sg), self.z) + J_v[:, :n]
        if self.n_q:
            J = J + ca.mtimes(J_v[:, n:], self.Qp)
            J = ca.Function("jac_q", [self.z, self.q], [J])(self.z, self.Qz)
        g = self.g_full * ca.DM(self.inv_sg)
        return ca.Function("nlp_jac_g", [self.z, ca.MX.sym("p", 0)], [g, J], ["x", "p"], ["g", "jac_g_x"])

    # ------------------------------------------------------------------- Hessian
    def hessian(self) -> ca.Function:
        """IPOPT's ``hess_lag`` Function ``(x, p, lam_f, lam_g) -> triu(H)`` in the scaled z."""
        n, n_v, z = self.n, self.n + self.n_q, self.z
        L0 = self.sigma * self.c_f * self.f0 + ca.dot(self.lam * ca.DM(self.inv_sg), self.g0)
        H = ca.triu(ca.hessian(L0, z)[0])
        local_nz, rows, cols, vals, src = [], [], [], [], []
        grads = []
        src_off = 0
        for lay in self.layouts:
            c = lay.call
            ybar = self._ybar_inputs(lay)
            out, nz_c, r_loc, c_loc, nnz = _mapped_blocks(
                lay, _DERIVATIVE_KERNELS.get(c.F, partial(lagrangian_hessian_kernel, c.F, c.library, gradient=lay.has_q),
                                             "hessian", c.library, lay.has_q), *ybar)
            if lay.has_q:
                grads.append((out[1], lay.v_index))
            local_nz.append(nz_c)
            vi, va = lay.v_index, lay.v_factor
            gr, gc = vi[:, r_loc], vi[:, c_loc]
            keep = (gr >= 0) & (gc >= 0)
            # an off-diagonal local entry landing on the diagonal stands for both of its halves
            fac = va[:, r_loc] * va[:, c_loc] * np.where((gr == gc) & (r_loc != c_loc), 2.0, 1.0)
            rows.append(np.minimum(gr, gc)[keep])
            cols.append(np.maximum(gr, gc)[keep])
            vals.append(fac[keep])
            src.append(src_off + np.flatnonzero(keep))  # row-major over (interval, local nonzero)
            src_off += c.n * nnz
        H_v = _scatter(np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), np.concatenate(src),
                       (n_v, n_v), src_off, ca.vertcat(*local_nz))
        if not self.n_q:
            H = H + H_v
        else:
            Qp = self.Qp
            B = H_v[:n, n:]
            T = H_v[n:, n:]
            Hqq = T + T.T - ca.diag(ca.diag(T))
            cross = ca.mtimes(B, Qp)
            H = H + H_v[:n, :n] + ca.triu(cross + cross.T + ca.mtimes(Qp.T, ca.mtimes(Hqq, Qp)))
            qbar = ca.MX(self.n_q, 1)
            for zbar, vi in grads:
                # scatter-add the kernels' input gradients at q's entries
                k_idx, e_idx = np.nonzero(vi >= n)
                S = _dm(vi[k_idx, e_idx] - n, k_idx * vi.shape[1] + e_idx, np.ones(k_idx.size),
                        (self.n_q, vi.size))
                qbar = qbar + ca.mtimes(S, ca.vec(zbar))
            cq = ca.MX.sym("cq", self.n_q)
            curv = ca.Function("q_curvature", [z, cq], [ca.triu(ca.hessian(ca.dot(cq, self.Qz), z)[0])])
            H = H + curv(z, qbar)
            H = ca.Function("hess_q", [z, self.sigma, self.lam, self.q], [H])(z, self.sigma, self.lam, self.Qz)
        return ca.Function("nlp_hess_l", [z, ca.MX.sym("p", 0), self.sigma, self.lam], [H],
                           ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])

    def _ybar_inputs(self, lay: _CallLayout) -> list[ca.MX]:
        """The output multipliers of one call, shaped like the map's outputs."""
        c = lay.call
        out, j0 = [], 0
        for j in range(c.F.n_out()):
            size = c.F.sparsity_out(j).numel()
            idx = lay.y_index[:, j0:j0 + size]  # (N, size)
            j0 += size
            rows, cols = c.F.size_out(j)
            if size == 0:
                out.append(ca.MX(rows, cols * c.n))
                continue
            start = int(idx[0, 0])
            out.append(ca.reshape(self.Ybar[start:start + c.n * size], rows, cols * c.n))
        return out


def _mapped_blocks(lay: _CallLayout, fn: ca.Function, *extra: ca.MX):
    """``fn`` (a derivative Function of F: F's inputs, then ``extra``) mapped over the call's
    intervals.  Returns its outputs, the nonzeros of the first (a matrix per interval, interval
    after interval), that matrix's pattern (rows, cols) and its number of nonzeros."""
    out = lay.call.mapped(fn)(*lay.inputs_v, *extra)
    first = out if isinstance(out, ca.MX) else out[0]
    sp = fn.sparsity_out(0)
    if first.nnz() != lay.call.n * sp.nnz():
        raise AssemblyDeclined(f"unexpected sparsity of {fn.name()} mapped over {lay.call.n} intervals")
    rows, cols = (np.asarray(v, dtype=np.int64) for v in sp.get_triplet())
    return out, first.nz[:], rows, cols, sp.nnz()


def _per_interval(sizes: list[int], n: int, reduced, col: list, val: list) -> tuple[np.ndarray, np.ndarray]:
    """(n, sum sizes) arrays of ``col[i][e]`` and ``val[i][e]`` for each interval and stacked
    entry, e the entry's index in the vec of mapped argument i (an argument in ``reduced`` is
    shared: the same entries for every interval)."""
    sizes = np.asarray(sizes, dtype=np.int64)
    inp = np.repeat(np.arange(sizes.size), sizes)
    pos = np.arange(sizes.sum()) - np.r_[0, np.cumsum(sizes)][inp]
    shared = np.isin(inp, list(reduced))
    a = np.empty((n, sizes.sum()))
    b = np.empty((n, sizes.sum()))
    for i in range(sizes.size):
        cols = np.flatnonzero(inp == i)
        if not cols.size:
            continue
        step = 0 if shared[cols[0]] else sizes[i]
        entry = pos[cols][None, :] + step * np.arange(n)[:, None]  # (n, entries) into the argument
        a[:, cols] = np.asarray(col[i])[entry]
        b[:, cols] = np.asarray(val[i])[entry]
    return a, b


def _scatter(rows, cols, vals, src, shape, n_src, local: ca.MX) -> ca.MX:
    """The sparse MX of ``shape`` whose (rows[t], cols[t]) entry sums vals[t] * local[src[t]].

    An entry with one term is a selection of ``local`` times a constant; the entries with
    several (the Hessian's blocks of neighbouring intervals, a parameter shared by every
    interval) come from one constant sparse matrix, which sums each entry's terms in the order
    of ``src``."""
    key = np.asarray(cols) * shape[0] + np.asarray(rows)
    uniq, target, counts = np.unique(key, return_inverse=True, return_counts=True)  # column-major
    target = target.ravel()
    src, vals = np.asarray(src), np.asarray(vals, float)
    single = counts[target] == 1  # the terms that are their entry's only one
    order = np.argsort(target[single])
    nz = local[src[single][order].tolist()] * ca.DM(vals[single][order].tolist())  # a list converts faster
    multi = np.flatnonzero(counts > 1)
    if multi.size:
        row_of = np.full(uniq.size, -1)
        row_of[multi] = np.arange(multi.size)
        nz = ca.vertcat(nz, ca.mtimes(_dm(row_of[target[~single]], src[~single], vals[~single],
                                          (multi.size, n_src)), local))
        # back to pattern order: nz holds the single-term entries first, then the others
        position = np.empty(uniq.size, dtype=np.int64)
        position[counts == 1] = np.arange(uniq.size - multi.size)
        position[multi] = uniq.size - multi.size + np.arange(multi.size)
        nz = nz[position.tolist()]
    return ca.MX(_pattern(uniq, shape), nz)


def _as_selection(a: ca.MX, z: ca.MX, q_offset: int, q_exprs: list, q_syms: list):
    """Each entry of the column ``a`` (an expression of z) as ``value * z[col]`` (col -1: a
    constant), or, where it is not, as a new entry of q (v index ``q_offset + len(q_exprs)``,
    appended to ``q_exprs`` / ``q_syms``).  Returns (col, value, a with q's entries as symbols)."""
    J = ca.jacobian(a, z)
    nonlinear = ({r for r in range(a.numel()) if ca.depends_on(J[r, :], z)} if ca.depends_on(J, z)
                 else set())
    Jn = ca.Function("selection", [z], [J])(np.zeros(z.numel()))
    r_nz, c_nz = (np.asarray(v, dtype=np.int64) for v in Jn.sparsity().get_triplet())
    counts = np.bincount(r_nz, minlength=a.numel())
    only_col = np.full(a.numel(), -1, dtype=np.int64)  # a row's column, where it has one entry
    only_val = np.ones(a.numel())
    only_col[r_nz], only_val[r_nz] = c_nz, np.asarray(Jn.nonzeros())
    col = np.where(counts == 1, only_col, -1)
    val = np.where(counts == 1, only_val, 1.0)
    lifted = sorted(nonlinear | set(np.flatnonzero(counts > 1).tolist()))
    if not lifted:
        return col, val, a
    entries = ca.vertsplit(a, 1)
    for r in lifted:
        col[r], val[r] = q_offset + len(q_exprs), 1.0
        q_exprs.append(entries[r])
        q_syms.append(ca.MX.sym(f"q{len(q_syms)}"))
        entries[r] = q_syms[-1]
    return col, val, ca.vertcat(*entries)


def _dm(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]) -> ca.DM:
    """The (shape) DM whose (rows[t], cols[t]) entry sums vals[t] (canonical CSC: sorted, no
    duplicates)."""
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    uniq, target = np.unique(cols * shape[0] + rows, return_inverse=True)
    data = np.bincount(target.ravel(), weights=np.asarray(vals, float), minlength=uniq.size)
    return ca.DM(_pattern(uniq, shape), data.tolist())


def _pattern(keys: np.ndarray, shape: tuple[int, int]) -> ca.Sparsity:
    """The Sparsity of ``shape`` with a nonzero at each of the sorted, distinct column-major
    positions ``keys`` (col * nrow + row), built from its compressed columns."""
    colind = np.r_[0, np.cumsum(np.bincount(keys // shape[0], minlength=shape[1]))]
    # one list [nrow, ncol, colind, row] converts faster than two
    return ca.Sparsity.compressed(np.r_[shape[0], shape[1], colind, keys % shape[0]].tolist())


class _Csc:
    """The compressed-column arrays of a DM: ``indptr`` (ncol + 1), ``indices`` (row of each
    nonzero) and ``data``."""

    def __init__(self, A: ca.DM):
        sp = A.sparsity()
        self.indptr = np.asarray(sp.colind(), dtype=np.int64)
        self.indices = np.asarray(sp.row(), dtype=np.int64)
        self.data = np.asarray(A.nonzeros(), float)
