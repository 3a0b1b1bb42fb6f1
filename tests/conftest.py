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
    """``solved(name)`` -> SolveReport of ``problems/<name>.toml``, solved as ``spacegaits solve`` does."""
    from spacegaits_ocp.models.biped import build_biped
    from spacegaits_ocp.problem import load
    from spacegaits_ocp.solve import solve_problem

    model = build_biped()

    def get(name: str):
        if name not in _SOLVED:
            _SOLVED[name] = solve_problem(load(PROBLEM_DIR / f"{name}.toml"), model=model, progress=None)
        return _SOLVED[name]

    return get
