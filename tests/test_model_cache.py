"""The biped model's disk cache and the compiled column evaluation of its Functions.

A cached model must be the built one (the same serialized Functions, so the same kernel cache
keys and the same numbers), a damaged or stale file must never be read, and a compiled
evaluation must give the SX Function's numbers exactly.
"""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from spacegaits_ocp.fast_function import PerFunction
from spacegaits_ocp.models import biped
from spacegaits_ocp.solve.backends.biped import BipedCollocation
from spacegaits_ocp.transcription import kernels
from spacegaits_ocp.transcription.solution import evaluate_columns

BUILT = biped._functions()


def serialized(model: biped.BipedModel) -> dict[str, str]:
    """Every Function a transcription or check uses, serialized, by where it sits in the model."""
    st, tr = model.stance, model.impact_transition
    fns = {"ode": st.ode, "residual": st.residual, "outputs": st.outputs, "energy": st.energy,
           "impact": model.impact, "impact_residual": model.impact_residual, "impact_post": model.impact_post,
           "angular_momentum": model.angular_momentum, "kinematics": model.kinematics,
           "forward_dynamics": model.forward_dynamics, "transition.residual": tr.residual, "transition.post": tr.post}
    return {name: fn.serialize() for name, fn in fns.items()}


def not_built():
    raise AssertionError("the model was built although a valid cache file was there")


def test_a_cached_model_is_the_built_one(tmp_path, monkeypatch):
    first = biped.build_biped(tmp_path)
    path = biped.model_cache_path(tmp_path)
    assert path.is_file()
    monkeypatch.setattr(biped, "_functions", not_built)
    cached = biped.build_biped(tmp_path)
    assert serialized(cached) == serialized(first) == serialized(biped._model(BUILT))
    assert cached.impact_transition.residual is cached.impact_residual


@pytest.mark.parametrize("damage", ["flip", "truncate", "empty", "header"])
def test_a_damaged_cache_file_is_rebuilt(tmp_path, damage):
    biped.build_biped(tmp_path)
    path = biped.model_cache_path(tmp_path)
    text = path.read_text()
    if damage == "flip":  # one character of the payload: CasADi would deserialize it without a complaint
        i = len(text) // 2
        text = text[:i] + ("1" if text[i] != "1" else "2") + text[i + 1:]
    elif damage == "truncate":
        text = text[: len(text) // 3]
    elif damage == "empty":
        text = ""
    else:
        text = "another format" + text[text.index("\n"):]
    path.write_text(text)
    assert biped._read_functions(path) is None
    model = biped.build_biped(tmp_path)
    assert serialized(model) == serialized(biped._model(BUILT))
    assert biped._read_functions(path) is not None  # rewritten


def test_the_cache_file_is_named_by_the_source_and_the_casadi_version(tmp_path, monkeypatch):
    path = biped.model_cache_path(tmp_path)
    source = tmp_path / "biped.py"
    source.write_bytes(Path(biped.__file__).read_bytes() + b"\n# changed\n")
    with monkeypatch.context() as m:
        m.setattr(biped, "__file__", str(source))
        assert biped.model_cache_path(tmp_path) != path
    with monkeypatch.context() as m:
        m.setattr(ca, "__version__", "0.0.0")
        assert biped.model_cache_path(tmp_path) != path
    assert biped.model_cache_path(tmp_path) == path


def test_an_unusable_cache_directory_still_builds(tmp_path):
    blocked = tmp_path / "a_file"
    blocked.write_text("not a directory")
    model = biped.build_biped(blocked)
    assert serialized(model) == serialized(biped._model(BUILT))
    assert not biped.model_cache_path(blocked).exists()


def test_the_back_end_keeps_its_model_under_spacegaits_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(kernels.CACHE_ENV, str(tmp_path))
    assert BipedCollocation().model.stance.ode.name() == "biped_stance_ode"
    assert biped.model_cache_path(tmp_path / "kernels").is_file()


def test_compiled_columns_are_the_sx_functions_numbers(tmp_path, monkeypatch):
    monkeypatch.setenv(kernels.CACHE_ENV, str(tmp_path))
    st = biped._model(BUILT).stance
    rng = np.random.default_rng(3)
    for n in (1, 7, 50):
        X = rng.normal(0, 0.5, (10, n))
        U = rng.normal(0, 50, (4, n))
        P = np.tile(biped.BipedParameters().vector(rng.uniform(0, 5000))[:, None], n)
        (xdot,) = evaluate_columns(st.ode, X, U, P)
        assert xdot.shape == (10, n)
        assert np.array_equal(xdot, np.array(st.ode.map(n)(X, U, P)))
        outputs = evaluate_columns(st.outputs, X, xdot, U, P)
        expected = st.outputs.map(n)(X, xdot, U, P)
        assert len(outputs) == st.outputs.n_out()
        for got, want in zip(outputs, expected):
            assert np.array_equal(got, np.array(want))
    # an MX Function is evaluated as it is
    x = ca.MX.sym("x", 2)
    fn = ca.Function("mx_square", [x], [x * x])
    assert np.array_equal(evaluate_columns(fn, np.array([[1.0, 2.0], [3.0, 4.0]]))[0], [[1.0, 4.0], [9.0, 16.0]])


def test_per_function_values_follow_the_function_and_the_key():
    x = ca.SX.sym("x")
    f, g = ca.Function("f", [x], [x]), ca.Function("g", [x], [2 * x])
    memo = PerFunction(2)
    made = []

    def make(tag):
        made.append(tag)
        return tag

    assert memo.get(f, lambda: make("f")) == "f"
    assert memo.get(f, lambda: make("again")) == "f"  # kept
    assert memo.get(f, lambda: make("f1"), 1) == "f1"  # another key of the same Function
    assert memo.get(f, lambda: make("again")) == "f"  # now (f, 1) is the least recently used
    assert memo.get(g, lambda: make("g")) == "g"  # ... and goes
    assert memo.get(f, lambda: make("again")) == "f"
    assert memo.get(f, lambda: make("f1 again"), 1) == "f1 again"
    assert made == ["f", "f1", "g", "f1 again"]
