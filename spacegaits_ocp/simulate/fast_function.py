"""Shim: :class:`FastFunction` moved to :mod:`spacegaits_ocp.fast_function` (a leaf module, so
that models and transcriptions may use it too).

Kept only for ``analysis/checks.py`` and ``solve_hzd.py``, which are being rewritten
elsewhere; remove once they import :mod:`spacegaits_ocp.fast_function`.
"""

from spacegaits_ocp.fast_function import FastFunction

__all__ = ["FastFunction"]
