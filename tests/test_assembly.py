"""The constraint Jacobian and Hessian of the Lagrangian assembled from the interval kernels
(transcription/assembly.py) equal CasADi's automatic derivatives of the whole NLP graph, on
the biped and quadruped NLPs and on a small NLP whose kernel input is a nonlinear function of
the decision vector; and an NLP that uses a kernel output nonlinearly falls back to CasADi."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from spacegaits_ocp.models.biped import build_biped
from spacegaits_ocp.problem import load
from spacegaits_ocp.solve.backends.biped import uniform
from spacegaits_ocp.transcription.biped_gait import BipedGaitOCP
from spacegaits_ocp.transcription.nlp import NLP
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP
from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings

ROOT = Path(__file__).resolve().parent.parent


def _casadi_derivatives(nlp: NLP):
    """(g, jac_g) and triu(hess L) of the scaled NLP of :meth:`NLP.build_solver`, by CasADi's AD."""
    scaled = nlp.scaled_problem()
    z, f, g = scaled["x"], scaled["f"], scaled["g"]
    sigma, lam = ca.MX.sym("sigma"), ca.MX.sym("lam", g.numel())
    lag = sigma * f + ca.dot(lam, g)
    return (ca.Function("casadi_jac_g", [z], [g, ca.jacobian(g, z)]),
            ca.Function("casadi_hess_lag", [z, sigma, lam], [ca.triu(ca.hessian(lag, z)[0])]))


def _assert_same_derivatives(nlp: NLP, w0: np.ndarray, seed: int = 0) -> None:
    asm = nlp.assembled_derivatives()
    assert asm is not None, nlp.assembly_declined
    jac_ref, hess_ref = _casadi_derivatives(nlp)
    rng = np.random.default_rng(seed)
    for _ in range(2):
        z = w0 / nlp._wscale * (1 + 0.05 * rng.standard_normal(w0.size)) + 0.01 * rng.standard_normal(w0.size)
        lam = rng.standard_normal(nlp._gscale.size)
        sigma = rng.uniform(0.5, 2.0)
        g, J = asm["jac_g"](z, [])
        g_ref, J_ref = jac_ref(z)
        H, H_ref = asm["hess_lag"](z, [], sigma, lam).sparse(), hess_ref(z, sigma, lam).sparse()
        J, J_ref = J.sparse(), J_ref.sparse()
        np.testing.assert_allclose(np.array(g).ravel(), np.array(g_ref).ravel(), rtol=0, atol=1e-12)
        assert abs(J - J_ref).max() <= 1e-12 * max(1.0, abs(J_ref).max())
        assert abs(H - H_ref).max() <= 1e-12 * max(1.0, abs(H_ref).max())
        assert H.nnz == H_ref.nnz and J.nnz == J_ref.nnz


@pytest.mark.parametrize("name, changes", [
    ("biped_J1_k0", {"transcription.intervals": 6, "transcription.presolve": 0}),
    ("biped_J3_kfree", {"transcription.intervals": 5}),
    ("biped_J2_kfree", {"transcription.scheme": "legendre", "transcription.degree": 3, "transcription.presolve": 0,
                        "transcription.intervals": 4, "solver.compile": "never"}),
    ("biped_J3_k0", {"transcription.degree": 2, "transcription.intervals": 4, "solver.compile": "never"}),
])
def test_biped_assembled_derivatives_equal_casadis(name, changes):
    prob = load(ROOT / "problems" / f"{name}.toml").with_changes(changes)
    ocp = BipedGaitOCP(prob, build_biped(), uniform(prob["transcription"]["intervals"]))
    _assert_same_derivatives(ocp.nlp, ocp.guess_from_shape(ocp.default_shape()))
    ocp.nlp.build_solver({}, expand=False)
    assert ocp.nlp.derivatives_method["default"] == "kernels"


@pytest.mark.parametrize("settings", [
    dict(phases="bound", design="fixed", intervals=4),
    dict(phases="bound", design="free", intervals=3, cost="J3"),
    dict(phases="pace", model="coronal", intervals=3, compile="never"),
    dict(phases="bound_double", design="fixed", intervals=3, compile="never", degree=2),
], ids=["bound", "bound_free_J3", "coronal_pace", "bound_double_sx"])
def test_quadruped_assembled_derivatives_equal_casadis(settings):
    """The bound's later phases take foot positions written by the nonlinear touchdown maps:
    the assembly's q path (kernel inputs that are not selections of the decision vector)."""
    ocp = QuadrupedGaitOCP(QuadrupedGaitSettings(**settings))
    _assert_same_derivatives(ocp.nlp, ocp.nlp.initial_vector())


def _small_nlp(nonlinear_use: bool) -> NLP:
    """min sum of a kernel's outputs over 3 intervals; the kernel's shared input is sin(c)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    F = ca.Function("toy_interval", [x, p], [ca.vertcat(x[0] * x[1] * p, ca.exp(x[0]) - p * x[1] ** 2)],
                    ["x", "p"], ["y"])
    nlp = NLP()
    X = nlp.variable("X", (2, 3), -2, 2, 0.3, scale=np.array([1.0, 2.0]))
    c = nlp.variable("c", 1, -1, 1, 0.2, scale=0.5)
    (y,) = nlp.kernel_map(F, 3, [X, ca.sin(c) + c ** 2], reduced=[1])
    nlp.constraint("y0", y[0, :], -1, 1, scale=2.0)
    if nonlinear_use:
        nlp.minimize(ca.sumsqr(y[1, :]) + c ** 2)
    else:
        nlp.constraint("y1", y[1, :] - X[0, :], -5, 5)
        nlp.minimize(ca.sum2(y[1, :]) + ca.cos(c) * X[1, 0] ** 2)
    return nlp


def test_small_nlp_with_a_nonlinear_kernel_input_assembles_and_solves_as_casadi():
    nlp = _small_nlp(nonlinear_use=False)
    _assert_same_derivatives(nlp, nlp.initial_vector(), seed=4)
    nlp.build_solver({}, expand=False, name="kernels")
    nlp.build_solver({}, expand=False, name="casadi", derivatives="casadi")
    assert nlp.derivatives_method == {"kernels": "kernels", "casadi": "casadi"}
    a, b = nlp.solve(solver="kernels"), nlp.solve(solver="casadi")
    assert a.success and b.success
    np.testing.assert_allclose(a.w, b.w, atol=1e-7)


def test_nonlinear_use_of_a_kernel_output_falls_back_to_casadi():
    nlp = _small_nlp(nonlinear_use=True)
    assert nlp.assembled_derivatives() is None
    assert "nonlinear in a kernel output" in nlp.assembly_declined
    nlp.build_solver({}, expand=False)
    assert nlp.derivatives_method["default"] == "casadi"
    assert nlp.solve().success
