"""Shared fixtures: each shipped problem is solved once per test session."""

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


@pytest.fixture(scope="session")
def solved():
    """``solved(name)`` -> SolveResult of ``problems/<name>.toml``, solved as ``spacegaits solve`` does."""
    from spacegaits_ocp.problem import load
    from spacegaits_ocp.solve import solve

    def get(name: str):
        if name not in _SOLVED:
            _SOLVED[name] = solve(load(PROBLEM_DIR / f"{name}.toml"), progress=None)
        return _SOLVED[name]

    return get
