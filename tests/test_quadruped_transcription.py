"""How the quadruped's multiphase NLP is written: compiled interval kernels, time-scaled
collocation rows and the path rows at distinct states give the same equations as the
plain SX transcription (values and derivatives), and one kernel library serves every mesh
and both design modes."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import casadi as ca
import numpy as np
import pytest

from spacegaits_ocp.transcription import kernels
from spacegaits_ocp.transcription.collocation import PhaseGrid
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP
from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings


def _ocp(**kw) -> QuadrupedGaitOCP:
    """A small bound; the SX interval Functions unless ``compile="auto"`` is asked for."""
    base = dict(phases="bound", design="fixed", intervals=3, compile="never")
    base.update(kw)
    return QuadrupedGaitOCP(QuadrupedGaitSettings(**base))


def _interval_functions(ocp: QuadrupedGaitOCP) -> list[ca.Function]:
    return [PhaseGrid.interval_function(ph, ocp.scheme, st.path, st.integrand, ocp.p_constant, time_scaled=True)
            for ph, st in zip(ocp.phases, ocp.ocp.setups)]


def _derivatives(ocp: QuadrupedGaitOCP, w: np.ndarray, lam: np.ndarray) -> tuple[np.ndarray, ...]:
    """g, dg/dw and the Hessian of f + lam' g at w (physical units, MX through the kernels)."""
    nlp = ocp.nlp
    x = nlp.w_sym()
    g = nlp.g_sym()
    lag = nlp._f + ca.dot(ca.DM(lam), g)
    fn = ca.Function("derivs", [x], [g, ca.jacobian(g, x), ca.hessian(lag, x)[0]])
    return tuple(np.array(v.full()) for v in fn(w))


@pytest.mark.skipif(not kernels.compiler_available(), reason="no C compiler")
@pytest.mark.parametrize("design", ["fixed", "free"])
def test_compiled_kernels_give_the_sx_nlp_values_and_derivatives(design):
    """The NLP through the compiled interval kernels and through the SX interval Functions:
    constraints, their Jacobian and the Hessian of the Lagrangian agree to 1e-12 (relative
    to each matrix's largest entry) at the default guess, with random multipliers; with the
    design free, k, l0 and d are inputs of the kernels."""
    compiled, plain = _ocp(design=design, compile="auto"), _ocp(design=design)
    assert compiled.nlp.blocks.keys() == plain.nlp.blocks.keys()
    w = compiled.guess()
    np.testing.assert_array_equal(w, plain.guess())
    lam = np.random.default_rng(4).normal(size=compiled.nlp.g_sym().shape[0])
    for a, b in zip(_derivatives(compiled, w, lam), _derivatives(plain, w, lam)):
        scale = max(np.max(np.abs(b)), 1.0)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale)
    if design == "free":
        for name in ("k", "l0", "d"):
            assert np.isnan(compiled.p_constant[compiled._pidx(compiled.role(
                {"k": "stiffness", "l0": "rest_length_a", "d": "half_distance"}[name]))])


def test_one_kernel_library_serves_every_mesh_and_both_design_modes():
    """The interval Function of each phase (what the library is keyed by) does not depend on
    the number of intervals or on whether k, l0, d are fixed or free; both flights of a
    bound share theirs."""
    keys = {}
    for N in (3, 5):
        for design in ("fixed", "free"):
            fns = _interval_functions(_ocp(design=design, intervals=N))
            keys[(N, design)] = [kernels._library_key(f) for f in fns]
    first = keys[(3, "fixed")]
    assert all(v == first for v in keys.values())
    assert first[1] == first[3] and len({first[0], first[1], first[2]}) == 3
    # the mass properties are folded in: another robot is another library
    heavier = QuadrupedGaitOCP(QuadrupedGaitSettings(phases="bound", design="fixed", intervals=3, compile="never"),
                               params=_ocp().params.__class__(m=10.0))
    assert kernels._library_key(_interval_functions(heavier)[0]) != first[0]


def test_time_scaled_collocation_rows_are_h_times_the_residual():
    """dynamics of the time-scaled interval Function = h x dynamics of the plain one, at
    random inputs (every other output unchanged)."""
    ocp = _ocp()
    rng = np.random.default_rng(1)
    for ph, st in zip(ocp.phases[:2], ocp.ocp.setups[:2]):
        plain = PhaseGrid.interval_function(ph, ocp.scheme, st.path, st.integrand, ocp.p_constant)
        scaled = PhaseGrid.interval_function(ph, ocp.scheme, st.path, st.integrand, ocp.p_constant, time_scaled=True)
        args = [rng.uniform(-0.5, 0.5, plain.size_in(i)) for i in range(plain.n_in())]
        args[plain.index_in("h")] = np.array([[0.013]])
        a, b = plain(*args), scaled(*args)
        for i, name in enumerate(plain.name_out()):
            expect = 0.013 * np.array(a[i]) if name == "dynamics" else np.array(a[i])
            np.testing.assert_allclose(np.array(b[i]), expect, rtol=1e-12, atol=1e-12)


def test_time_scaling_needs_a_residual_affine_in_xdot():
    from spacegaits_ocp.models.phase import Phase

    ocp = _ocp()
    ph = ocp.phases[0]
    x, xdot, u, p = (ca.SX.sym(n, ph.residual.size1_in(i)) for i, n in enumerate(["x", "xdot", "u", "p"]))
    bent = ca.Function("bent", [x, xdot, u, p], [ph.residual(x, xdot, u, p) + xdot**2], ["x", "xdot", "u", "p"],
                       ["res"])
    other = Phase(name="bent", ode=ph.ode, residual=bent, outputs=ph.outputs, energy=ph.energy,
                  state_names=ph.state_names, input_names=ph.input_names, param_names=ph.param_names)
    with pytest.raises(ValueError, match="affine"):
        PhaseGrid.interval_function(other, ocp.scheme, None, None, time_scaled=True)


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_state_rows_are_kept_once_per_distinct_state(scheme):
    """The columns of the path values kept for rows of x alone: every column left out holds
    the value of a kept one (the same state), ``start`` / ``end`` are the path at
    x_j(0) / x_j(T_j), and every collocation point is kept."""
    ocp = _ocp(scheme=scheme, degree=3)
    rng = np.random.default_rng(2)
    w = ocp.guess() * (1 + 0.05 * rng.normal(size=ocp.nlp.w_sym().shape[0]))
    for j, (ph, grid, groups) in enumerate(zip(ocp.phases, ocp.ocp.grids, ocp._path_rows)):
        cols = ocp._state_point_columns(grid)
        path = ocp.ocp.setups[j].path
        G, X = (np.array(v) for v in ca.Function("pv", [ocp.nlp.w_sym()], [grid.path_values, grid.X])(w))
        state_rows = [r for kind, _, rows in groups if kind != "friction" for r in range(rows.start, rows.stop)]
        kept = G[np.ix_(state_rows, cols["columns"])]
        for c in set(range(G.shape[1])) - set(cols["columns"]):
            diff = np.min(np.max(np.abs(kept - G[state_rows, c][:, None]), axis=0))
            assert diff < 1e-12, (ph.name, c)
        pj = np.array(ca.Function("p", [ocp.nlp.w_sym()], [ocp.ocp.params[j]])(w)).ravel()
        for key, col in (("start", 0), ("end", grid.N)):
            direct = np.array(path(X[:, col], np.zeros(ph.nx), np.zeros(ph.nu), pj)).ravel()
            np.testing.assert_allclose(G[state_rows, cols[key]], direct[state_rows], rtol=1e-12, atol=1e-12)
        d = ocp.scheme.degree
        npts = G.shape[1] // grid.N
        assert {k * npts + i for k in range(grid.N) for i in range(d)} <= set(cols["columns"])
