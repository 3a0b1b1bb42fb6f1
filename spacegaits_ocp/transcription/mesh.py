"""Mesh refinement: split the intervals whose re-integration error or dense-grid
path violation is too large.

Notation
--------
fractions   (N,) interval lengths as fractions of the phase duration, sum 1.
local_error (N,) max state error integrating interval k alone from its start.
violation   (N,) largest relative path-constraint violation on interval k's dense grid.
d           collocation degree; the local error of an interval shrinks like h^(2d)
            (Radau) or h^(2d+1) (Legendre) at its end, so splitting an interval in
            m pieces divides it by about m^(2d).
"""

from __future__ import annotations

import math

import numpy as np


def refine(fractions: np.ndarray, local_error: np.ndarray, violation: np.ndarray, degree: int,
           state_tolerance: float, force_tolerance: float, max_intervals: int,
           global_error: float = 0.0, safety: float = 0.2) -> np.ndarray | None:
    """New interval fractions, or None when the mesh cannot grow any more.

    The whole-step error grows from the local errors through the (unstable)
    stance dynamics by about A = global_error / max(local_error); intervals with
    ``local_error > target = safety * state_tolerance / A`` are split into
    m = ceil((error / target)^(1/(2 d))) pieces (2..4); intervals with a path
    violation above ``safety * force_tolerance`` are halved.  When nothing is
    flagged, the quarter of intervals with the largest local errors is halved.
    """
    fractions = np.asarray(fractions, float)
    amplification = max(1.0, global_error / max(float(np.max(local_error)), 1e-300))
    target = safety * state_tolerance / amplification
    pieces = np.ones(len(fractions), dtype=int)
    for k, err in enumerate(local_error):
        if err > target:
            pieces[k] = min(4, max(2, math.ceil((err / target) ** (1.0 / (2 * degree)))))
    pieces[(violation > safety * force_tolerance) & (pieces < 2)] = 2
    if np.all(pieces == 1):
        worst = np.argsort(local_error)[-max(1, len(fractions) // 4):]
        pieces[worst] = 2
    if pieces.sum() > max_intervals:
        if len(fractions) >= max_intervals:
            return None
        # Split the worst intervals first until the budget is used.
        order = np.argsort(-local_error)
        budget = max_intervals - len(fractions)
        capped = np.ones_like(pieces)
        for k in order:
            extra = min(pieces[k] - 1, budget)
            capped[k] += extra
            budget -= extra
            if budget <= 0:
                break
        pieces = capped
    out = np.concatenate([np.full(m, f / m) for f, m in zip(fractions, pieces)])
    return out / out.sum()
