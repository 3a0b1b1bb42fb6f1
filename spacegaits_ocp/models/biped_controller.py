"""The biped's virtual-constraint controller: the constraints and the feedback law that enforces them.

The gait is a set of virtual constraints q_b = h_d(theta) (:class:`VirtualConstraints`):
Bezier polynomials in s = (theta - theta+) / (theta- - theta+) (an HZD result's solved
coefficients), or a quintic interpolating spline of q1..q4 against theta through the
samples of a trajectory (:func:`fit_virtual_constraints`; a polynomial in theta cannot
follow the spring gaits' leg oscillations: Bezier fits of degree 8-20 missed them by
0.1-0.3 rad / m).

Input-output linearising feedback with PD terms (:class:`VirtualConstraintController`):
``ddy = -kp y - kd dy``, kp = 1/eps^2, kd = 2/eps (:func:`gains`; for Bezier constraints
the model's ``controller`` / ``closed_loop`` Functions of
:class:`~spacegaits_ocp.models.biped_hzd.BipedHZDModel`, for a spline the same law in
numpy on the model's affine dynamics) drives y = q_b - h_d(q5) to zero.  Used by the
closed-loop simulation (:mod:`spacegaits_ocp.simulate.biped_closed_loop`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.fast_function import FastFunction
from spacegaits_ocp.models.biped import BipedModel
from spacegaits_ocp.models.biped_hzd import BipedHZDModel, build_affine_dynamics

#: Time constant eps of the output dynamics [s]: kp = 1 / eps^2, kd = 2 / eps.
EPSILON = 0.02


def gains(eps: float = EPSILON) -> np.ndarray:
    """(kp [1/s^2], kd [1/s]) of a critically damped output dynamics with time constant eps [s]."""
    return np.array([1.0 / eps**2, 2.0 / eps])


@dataclass
class VirtualConstraints:
    """A gait as virtual constraints.

    Attributes
    ----------
    a : numpy.ndarray or None
        (4, M+1) Bezier coefficients of q1..q4 in s [rad, m] (``source = "hzd"``).
    theta_plus, theta_minus : float
        theta at s = 0 and s = 1 [rad].
    source : str
        ``"hzd"`` (the solved Bezier coefficients) or ``"fit"`` (a spline through a trajectory).
    fit_error : float
        Largest |q_b - h_d(theta)| over the trajectory's samples (0 for HZD) [rad, m].
    spline : scipy.interpolate.BSpline or None
        h_d(theta) (4,) for ``source = "fit"``.
    """

    a: np.ndarray | None
    theta_plus: float
    theta_minus: float
    source: str
    fit_error: float = 0.0
    spline: object = None

    @property
    def degree(self) -> int:
        """Bezier degree M (0 for a spline)."""
        return 0 if self.a is None else self.a.shape[1] - 1


#: Quintic interpolating spline (h_d and its first two derivatives enter the feedback: a
#: cubic spline's jumps in the third derivative at every knot cost DOP853 ~50 000 right-hand
#: sides a step) through every FIT_STRIDE-th sample of the step.
FIT_ORDER = 5
FIT_STRIDE = 3


def fit_virtual_constraints(X: np.ndarray) -> VirtualConstraints:
    """Virtual constraints through a sampled step X (10, n): a quintic interpolating spline of
    q1..q4 against theta = q5 through every FIT_STRIDE-th sample (and the last), samples with
    non-increasing theta dropped.  ``fit_error`` is its largest deviation from all samples."""
    keep = np.r_[True, np.diff(X[4]) > 1e-9]
    X = X[:, keep]
    if X.shape[1] < 2 * (FIT_ORDER + 1):
        raise InputError("trajectory.csv", "q5", "too few increasing samples",
                         "theta = q5 strictly increasing over the step")
    idx = np.unique(np.r_[np.arange(0, X.shape[1], FIT_STRIDE), X.shape[1] - 1])
    sp = make_interp_spline(X[4, idx], X[:4, idx].T, k=FIT_ORDER)
    return VirtualConstraints(a=None, theta_plus=float(X[4, 0]), theta_minus=float(X[4, -1]), source="fit",
                              fit_error=float(np.max(np.abs(sp(X[4]).T - X[:4]))), spline=sp)


class VirtualConstraintController:
    """Input-output linearising feedback with PD terms onto virtual constraints (stance phase).

    Parameters
    ----------
    model : BipedModel
    hzd : BipedHZDModel or None
        Built for the constraints' degree (Bezier constraints); None for a spline.
    vc : VirtualConstraints
    p : numpy.ndarray
        Model parameter vector (k last).
    eps : float
        Output time constant [s].
    """

    def __init__(self, model: BipedModel, hzd: BipedHZDModel | None, vc: VirtualConstraints, p: np.ndarray,
                 eps: float = EPSILON):
        self.model, self.hzd, self.vc, self.p = model, hzd, vc, np.asarray(p, float)
        self._affine = FastFunction(build_affine_dynamics(model)) if vc.spline is not None else None
        self.gains = gains(eps)
        self._args = (vc.a, vc.theta_plus, vc.theta_minus, self.gains, self.p)

    def _spline_feedback(self, x):
        """(xdot, u, y, dy) of the same feedback law with h_d a spline (numpy)."""
        q, dq = x[:5], x[5:]
        th, thd = q[4], dq[4]
        sp = self.vc.spline
        h, dh, ddh = sp(th), sp(th, 1), sp(th, 2)
        f0, B = self._affine(q, dq, self.p)
        B = B.reshape(-1, f0.size).T  # column-major (5, 4)
        y = q[:4] - h
        dy = dq[:4] - dh * thd
        Lf = f0[:4] - dh * f0[4] - ddh * thd**2
        LgLf = B[:4] - np.outer(dh, B[4])
        u = np.linalg.solve(LgLf, -self.gains[0] * y - self.gains[1] * dy - Lf)
        return np.r_[dq, f0 + B @ u], u, y, dy

    def closed_loop(self, x: np.ndarray) -> np.ndarray:
        """(10,) xdot of the stance dynamics under the feedback at state x (10,)."""
        if self.vc.spline is not None:
            return self._spline_feedback(x)[0]
        return np.asarray(self.hzd.closed_loop(x, *self._args)[0]).ravel()

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """(8,) y and dy at state x (10,)."""
        if self.vc.spline is not None:
            return np.r_[self._spline_feedback(x)[2:]]
        return np.concatenate([np.array(v).ravel() for v in self.hzd.controller(x, *self._args)[1:]])

    def inputs(self, x: np.ndarray) -> np.ndarray:
        """(4, n) feedback inputs at states (10, n)."""
        n = x.shape[1]
        if self.vc.spline is not None:
            return np.column_stack([self._spline_feedback(x[:, i])[1] for i in range(n)])
        f = self.hzd.closed_loop.map(n)
        return np.array(f(x, *self._args)[1])


__all__ = [
    "EPSILON",
    "FIT_ORDER",
    "FIT_STRIDE",
    "VirtualConstraintController",
    "VirtualConstraints",
    "fit_virtual_constraints",
    "gains",
]
