"""Shared fixtures: each shipped problem is solved once per test session."""

import json
import os
import sys
from pathlib import Path

import pytest

from spacegaits_ocp import shipped

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).parent))

ROOT = Path(__file__).resolve().parent.parent
#: The shipped problem files (package data; ``problems/`` at the root is a symlink to it).
PROBLEM_DIR = shipped.PROBLEM_DIR

_SOLVED: dict = {}
#: Stored costs of the shipped problems (tests/stored_costs.json).
STORED_COSTS = json.loads((Path(__file__).parent / "stored_costs.json").read_text())["costs"]
#: A solve may land at most this much (relative) above its stored cost.
REGRESSION_TOLERANCE = 1e-4


def assert_no_regression(name: str, cost: float) -> None:
    """The solve of the shipped problem ``name`` is not costlier than its stored cost (within
    :data:`REGRESSION_TOLERANCE` relative, or 1e-12 absolute for a passive gait's zero cost)."""
    assert name in STORED_COSTS, f"{name}: no stored cost in tests/stored_costs.json (this solve reached {cost:.10g})"
    stored = STORED_COSTS[name]["cost"]
    assert cost <= stored * (1 + REGRESSION_TOLERANCE) + 1e-12, (
        f"{name}: cost {cost:.8g} is above the stored {stored:.8g} ({STORED_COSTS[name]['source']})")


def local_problem(name: str):
    """The shipped problem ``name`` with the local multistart instead of the design search (the
    default suite solves every shipped file so; the searches run in the slow suite)."""
    from spacegaits_ocp.problem import load

    return load(PROBLEM_DIR / f"{name}.toml").with_changes({"search.method": "local"})


@pytest.fixture(scope="session")
def solved():
    """``solved(name)`` -> SolveResult of ``problems/<name>.toml``, solved as ``spacegaits solve``
    does but with the local multistart for a free k (:func:`local_problem`)."""
    from spacegaits_ocp.solve import solve

    def get(name: str):
        if name not in _SOLVED:
            _SOLVED[name] = solve(local_problem(name), progress=None)
        return _SOLVED[name]

    return get
