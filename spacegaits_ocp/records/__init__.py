"""Result directories: what a solve writes (``summary.json``, ``trajectory.csv``,
``solution.json``, plots) and reads back, one module per model family (``biped``, ``hzd``,
``quadruped``; ``common`` for what they share), and :mod:`.results` for any solve.

The names of :mod:`.results` (``write_result``, ``outcome_line``, ``solve_and_write``,
``read_solution``, ``READERS``, ``WRITERS``, ``PLOTS``) are available here too.  They load on
first use (PEP 562): the package's modules import CasADi and scipy through the solve layer,
and the command line builds its parser from ``records.common`` without them.
"""

from __future__ import annotations

from importlib import import_module

_RESULTS = ("READERS", "WRITERS", "PLOTS", "outcome_line", "read_solution", "solve_and_write", "write_result")


def __getattr__(name: str):
    if name in _RESULTS:
        return getattr(import_module("spacegaits_ocp.records.results"), name)
    raise AttributeError(f"module 'spacegaits_ocp.records' has no attribute {name!r}")


__all__ = list(_RESULTS)
