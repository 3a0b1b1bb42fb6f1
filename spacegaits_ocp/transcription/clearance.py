"""The swing foot's clearance profile (``gait.clearance_height``), shared by the biped's and the
quadruped's transcriptions and their checks."""

from __future__ import annotations

import casadi as ca
import numpy as np


def clearance_profile(height: float, s):
    """Least swing-foot height [m] at the normalised swing times ``s`` (any shape; numbers or a
    CasADi expression): ``height * 4 s (1 - s)``, zero at lift-off and touchdown and ``height``
    at mid-swing."""
    if not isinstance(s, (ca.MX, ca.SX, ca.DM)):
        s = np.asarray(s, float)
    return height * 4.0 * s * (1.0 - s)
