"""The package's layers point down only (import-linter contracts in pyproject.toml):
CLI -> commands -> experiments -> records -> solve -> simulate -> plots -> analysis ->
transcription | terrain -> models -> leaves (problem schema, shipped files, errors, ...)."""

from __future__ import annotations

import importlib
from pathlib import Path

from importlinter.cli import lint_imports

from spacegaits_ocp.records.results import READERS, WRITERS
from spacegaits_ocp.solve.backends import BACKENDS

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_hold(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    code = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True)
    out = capsys.readouterr().out
    assert code == 0, out[-4000:]
    assert "1 kept, 0 broken" in out


def test_every_registered_back_end_imports_under_its_name():
    """The lazy registry: each entry's module has the class, and the class carries the name."""
    for entry in BACKENDS.values():
        assert getattr(importlib.import_module(entry.module), entry.cls).name == entry.name


def test_every_back_end_has_a_writer_and_a_reader_that_import():
    """The records' lazy registries name a callable for every registered back end, and no other."""
    for table in (WRITERS, READERS):
        assert set(table) == {entry.name for entry in BACKENDS.values()}
        for module, name in table.values():
            assert callable(getattr(importlib.import_module(module), name))
