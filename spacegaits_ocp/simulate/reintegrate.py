"""Independent re-integration of a collocated phase with the same controls.

The inputs are constant on each mesh interval, exactly as the transcription
defines them; scipy's ``solve_ivp`` (DOP853, tight tolerances) integrates
interval by interval, restarting at each control jump, and its dense output
samples the physical trajectory between the collocation points.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from spacegaits_ocp.fast_function import FastFunction

RTOL = 1e-11
ATOL = 1e-11


@dataclass
class Reintegration:
    """Result of integrating a phase with piecewise-constant inputs.

    Attributes
    ----------
    mesh_states : numpy.ndarray
        (nx, N+1) integrated states at the mesh times, started from x(0).
    local_error : numpy.ndarray
        (N,) max |x_int(t_{k+1}) - X[:, k+1]| integrating interval k alone from X[:, k].
    global_error : float
        max over mesh and collocation points of |x_int - x_collocated|, integrating the
        whole phase from x(0) [state units].
    t_dense, x_dense, u_dense : numpy.ndarray
        Dense samples (n,), (nx, n), (nu, n) of the integrated trajectory.
    interval_dense : numpy.ndarray
        (n,) interval index of each dense sample.
    """

    mesh_states: np.ndarray
    local_error: np.ndarray
    global_error: float
    t_dense: np.ndarray
    x_dense: np.ndarray
    u_dense: np.ndarray
    interval_dense: np.ndarray


def _evaluator(ode):
    """``ode(x, u, p) -> xdot`` as numpy: a CasADi Function through a buffer
    (:class:`~spacegaits_ocp.fast_function.FastFunction`, the same arithmetic at a twentieth of
    a plain call's overhead), any other callable as it is."""
    if not isinstance(ode, ca.Function):
        return ode
    fast = FastFunction(ode)
    return lambda x, u, p: fast.call_nocopy(x, u, p)[0].copy()


def _rhs(ode, u: np.ndarray, p: np.ndarray):
    def f(_t, x):
        return np.asarray(ode(x, u, p)).ravel()

    return f


def reintegrate(ode: ca.Function, mesh_times: np.ndarray, X: np.ndarray, Xc_times: np.ndarray,
                Xc: np.ndarray, U: np.ndarray, p: np.ndarray, dense_points: int = 12) -> Reintegration:
    """Integrate ``ode(x, u, p)`` over the mesh with U[:, k] on interval k.

    Parameters
    ----------
    ode : casadi.Function
        ``ode(x, u, p) -> xdot``.
    mesh_times : numpy.ndarray
        (N+1,) [s].
    X : numpy.ndarray
        (nx, N+1) collocated states at the mesh times.
    Xc_times, Xc : numpy.ndarray
        (N d,) times and (nx, N d) collocated states at the collocation points.
    U : numpy.ndarray
        (nu, N) inputs.
    p : numpy.ndarray
        (np,) parameters.
    dense_points : int
        Samples per interval for the dense output (both ends included).
    """
    N = U.shape[1]
    nx = X.shape[0]
    d = Xc.shape[1] // N
    mesh_states = np.empty((nx, N + 1))
    mesh_states[:, 0] = X[:, 0]
    local = np.empty(N)
    glob = 0.0
    t_dense, x_dense, u_dense, k_dense = [], [], [], []
    x = X[:, 0].copy()
    ode = _evaluator(ode)
    for k in range(N):
        t0, t1 = mesh_times[k], mesh_times[k + 1]
        f = _rhs(ode, U[:, k], p)
        sol = solve_ivp(f, (t0, t1), x, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True)
        x = sol.y[:, -1]
        mesh_states[:, k + 1] = x
        tc = Xc_times[k * d : (k + 1) * d]
        glob = max(glob, float(np.max(np.abs(sol.sol(tc) - Xc[:, k * d : (k + 1) * d]))))
        glob = max(glob, float(np.max(np.abs(x - X[:, k + 1]))))
        loc = solve_ivp(f, (t0, t1), X[:, k], method="DOP853", rtol=RTOL, atol=ATOL)
        local[k] = float(np.max(np.abs(loc.y[:, -1] - X[:, k + 1])))
        td = np.linspace(t0, t1, dense_points)
        t_dense.append(td)
        x_dense.append(sol.sol(td))
        u_dense.append(np.tile(U[:, k : k + 1], dense_points))
        k_dense.append(np.full(dense_points, k))
    return Reintegration(
        mesh_states=mesh_states,
        local_error=local,
        global_error=glob,
        t_dense=np.concatenate(t_dense),
        x_dense=np.hstack(x_dense),
        u_dense=np.hstack(u_dense),
        interval_dense=np.concatenate(k_dense),
    )


def integrate_passive(ode: ca.Function, x0: np.ndarray, duration: float, nu: int, p: np.ndarray,
                      samples: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Integrate with u = 0 from x0 for ``duration`` [s]; returns (t (n,), x (nx, n))."""
    f = _rhs(_evaluator(ode), np.zeros(nu), p)
    t = np.linspace(0.0, duration, samples)
    sol = solve_ivp(f, (0.0, duration), x0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    return sol.t, sol.y
