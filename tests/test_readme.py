"""The README says what CI does and what a newcomer runs first.

The key tables, column tables and option tables it used to carry are in docs/ and checked by
tests/test_docs.py (with the README's size and links)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _commands() -> list[str]:
    """The README's indented command lines."""
    return [line.strip() for line in README.splitlines() if line.startswith("    ")]


def test_ci_installs_as_the_readme_says():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    install = next(line.strip() for line in README.splitlines() if line.strip().startswith("python -m pip install -e"))
    assert install == "python -m pip install -e '.[test,dask]'"
    assert install in ci.splitlines()
    assert "python -m pytest" in ci.splitlines()
    assert "python -m pytest" in _commands()


def test_the_main_job_and_the_slow_suite_are_shown():
    assert "spacegaits solve problems/biped_J1_kfree.toml" in _commands()
    assert "`spacegaits solve biped_J1_kfree`" in README  # a shipped name, from any directory
    assert "python -m pytest -m slow" in _commands()
    assert (ROOT / "problems" / "biped_J1_kfree.toml").is_file()


def test_the_layers_are_the_contracts():
    # the README's "where things are" names the layers that tests/test_layers.py enforces
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    for layer in ("commands", "experiments", "records", "solve", "simulate", "plots", "analysis",
                  "transcription", "terrain", "models"):
        assert f"spacegaits_ocp.{layer}" in pyproject, layer
        assert f"`{layer}" in README, layer
    assert "tests/test_layers.py" in README
