"""Shim: the quadruped gait NLP moved to :mod:`spacegaits_ocp.transcription.quadruped`
(``nlp``, ``settings``, ``guess``, ``result``).

Kept only for ``solve_quadruped.py``, which is being rewritten elsewhere; remove once it
imports :mod:`spacegaits_ocp.transcription.quadruped.nlp` and
:mod:`spacegaits_ocp.transcription.quadruped.settings`.
"""

from spacegaits_ocp.transcription.quadruped.guess import GuessShape
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP, solve_bound, solve_gait
from spacegaits_ocp.transcription.quadruped.result import QuadrupedGaitResult
from spacegaits_ocp.transcription.quadruped.settings import COSTS, SEQUENCES, QuadrupedGaitSettings

__all__ = [
    "COSTS",
    "SEQUENCES",
    "GuessShape",
    "QuadrupedGaitOCP",
    "QuadrupedGaitResult",
    "QuadrupedGaitSettings",
    "solve_bound",
    "solve_gait",
]
