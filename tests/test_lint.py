"""The code passes ruff with the configuration in pyproject.toml (zero findings)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)], capture_output=True,
                         text=True, check=False, cwd=ROOT)
    assert run.returncode == 0, run.stdout + run.stderr
