"""The README's key tables are the ones the code validates against (no drift)."""

from pathlib import Path

import pytest

from spacegaits_ocp import problem
from spacegaits_ocp.terrain.files import schema_markdown as terrain_markdown

README = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("model", ["biped", "quadruped_sagittal"])
def test_problem_key_table_is_current(model):
    assert problem.schema_markdown(model) in README


def test_terrain_key_table_is_current():
    assert terrain_markdown() in README


def test_every_command_is_documented():
    from spacegaits_ocp.cli import COMMAND_MODULES

    for name in COMMAND_MODULES:
        assert f"| `{name}" in README, name


def test_ci_installs_as_the_readme_says():
    ci = (Path(__file__).resolve().parent.parent / ".ci" / "run").read_text(encoding="utf-8")
    install = next(line.strip() for line in README.splitlines() if line.strip().startswith("python -m pip install -e"))
    assert install in ci.splitlines()
    assert "python -m pytest" in ci.splitlines()
