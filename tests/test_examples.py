"""The scripts in ``examples/`` run with their small settings and print what they promise.

Each example is imported from its file (``examples/`` is not a package) and its ``main(out_dir)``
run into a temporary directory; ``classify_motion`` also classifies the stride that
``custom_sequence`` solved.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest

from spacegaits_ocp.errors import InputError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def example(name: str):
    """The module ``examples/<name>.py``."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["solve_and_sample", "custom_sequence", "classify_motion"])
def test_every_example_says_what_it_shows_and_how_to_run_it(name):
    module = example(name)
    assert module.__doc__ and f"python examples/{name}.py" in module.__doc__
    assert callable(module.main)


def test_solve_and_sample(tmp_path, capsys):
    result = example("solve_and_sample").main(tmp_path)
    out = capsys.readouterr().out
    assert result.success, result.reason
    assert "J1 = " in out and "grf_y" in out and str(tmp_path) in out
    assert {"summary.json", "trajectory.csv", "solution.json"} <= {p.name for p in tmp_path.iterdir()}


def test_custom_sequence_then_classify_its_stride(tmp_path, capsys):
    mod = example("custom_sequence")
    result, summary = mod.main(tmp_path / "stride")
    out = capsys.readouterr().out
    assert result.success, result.reason
    assert result.solution.result.sequence == mod.SEQUENCE
    for phase in mod.SEQUENCE:
        assert phase in out
    assert summary["hildebrand"]["label"] in out
    results = example("classify_motion").main(tmp_path / "classify", tmp_path / "stride" / "trajectory.csv")
    out = capsys.readouterr().out
    walk = results["walk.csv"]
    assert walk.label == "walking lateral-sequence" and walk.phase_relationship == pytest.approx(0.25, abs=0.01)
    assert all(v == pytest.approx(0.7, abs=0.01) for v in walk.duty_factor.values())
    stride = results[str(tmp_path / "stride" / "trajectory.csv")]
    assert stride.label == summary["hildebrand"]["label"]
    assert stride.duty_factor["hind"] == pytest.approx(summary["hildebrand"]["duty_factor"]["hind"], abs=0.02)
    assert "lateral-sequence" in out and "duty factors" in out


def test_a_sequence_without_its_transitions_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="gait.sequence"):
        example("custom_sequence").main(tmp_path, sequence=["rear_stance", "flight", "flight", "front_stance"])
