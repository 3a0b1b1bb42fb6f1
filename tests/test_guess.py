"""``spacegaits solve PROBLEM --guess RESULT_DIR``: a solve started from a stored result.

Coarse problems are solved into a temporary directory and solved again on another mesh from
their ``solution.json`` (:func:`spacegaits_ocp.records.read_solution`); the warm-started solve
needs fewer IPOPT iterations than a cold one and finds the same optimum.  The stored solution
maps onto its own NLP exactly, and an incompatible, missing or pre-schema-2 directory is an
input error (exit 2) that names ``--guess``.
"""

from __future__ import annotations

import json
import os
import tomllib

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pytest

from spacegaits_ocp import cli, records
from spacegaits_ocp.problem import load
from spacegaits_ocp.records.biped import SOLUTION_FORMAT
from spacegaits_ocp.records.hzd import HZDStart
from spacegaits_ocp.records.quadruped import QuadrupedStart
from spacegaits_ocp.shipped import problem_path
from spacegaits_ocp.solve import backend_for
from spacegaits_ocp.transcription.solution import Solution

#: The coarse biped: 10 intervals, one start, no presolve ladder and no refinement.
COARSE_BIPED = {"transcription.presolve": 0, "solver.starts": 1, "checks.max_refinements": 0}


def write_problem(path, name: str, changes: dict) -> str:
    """The shipped problem ``name`` with ``{"table.key": value}`` changes, written as a TOML file."""
    raw = tomllib.loads(problem_path(name).read_text(encoding="utf-8"))
    for dotted, value in changes.items():
        table, _, key = dotted.rpartition(".")
        (raw.setdefault(table, {}) if table else raw)[key] = value
    lines = [f"{k} = {json.dumps(v)}" for k, v in raw.items() if not isinstance(v, dict)]
    for table, keys in raw.items():
        if isinstance(keys, dict):
            lines += [f"[{table}]"] + [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


def summary_of(out) -> dict:
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def coarse_biped(tmp_path_factory):
    """(problem, SolveResult, result_dir) of biped_J1_k0 on 10 intervals."""
    base = tmp_path_factory.mktemp("guess_biped")
    prob = load(write_problem(base / "coarse.toml", "biped_J1_k0", {**COARSE_BIPED, "transcription.intervals": 10}))
    result, _ = records.solve_and_write(prob, base / "coarse", plots=False, progress=None)
    assert result.success, result.reason
    return prob, result, base / "coarse"


def test_biped_solution_json_maps_onto_its_own_nlp_exactly(coarse_biped):
    prob, result, out = coarse_biped
    data = json.loads((out / "solution.json").read_text())
    assert data["format"] == SOLUTION_FORMAT and data["schema_version"] == 2
    assert data["method"] == "collocation" and np.array(data["Xc"]).shape == (10, 10 * 5)
    assert "solution.json" in summary_of(out)["files"]
    stored = records.read_solution(out, prob)
    assert isinstance(stored, Solution) and stored.N == 10
    t = np.linspace(0.0, stored.step_time, 37)
    np.testing.assert_allclose(stored.sample_states(t), result.solution.sample_states(t), rtol=0, atol=1e-12)
    backend = backend_for(prob)
    w_stored = backend.warm_guess(result.ocp, stored)
    w_memory = backend.warm_guess(result.ocp, result.solution)
    np.testing.assert_allclose(w_stored, w_memory, rtol=0, atol=1e-12)


def test_guess_on_another_mesh_needs_fewer_iterations(coarse_biped, tmp_path):
    """N = 10 -> N = 16: cold, this problem takes 55 iterations to a worse local optimum
    (J1 265.2 on a loaded machine); from the N = 10 result 18 iterations to J1 251.48."""
    _, result10, coarse = coarse_biped
    target = write_problem(tmp_path / "fine.toml", "biped_J1_k0", {**COARSE_BIPED, "transcription.intervals": 16})
    code = cli.main(["solve", target, "--out", str(tmp_path / "warm"), "--no-plots", "--guess", str(coarse)])
    assert code == 0
    warm = summary_of(tmp_path / "warm")
    cold, _ = records.solve_and_write(load(target), tmp_path / "cold", plots=False, progress=None)
    assert warm["transcription"]["intervals"] == 16 and len(warm["starts"]) == 1
    assert warm["solver"]["iterations"] < cold.solution.solver.iterations
    J1 = warm["costs"]["J1"]
    assert abs(J1 - result10.solution.costs["J1"]) < 5e-3 * J1  # the mesh moves the optimum a little
    assert J1 <= cold.solution.costs["J1"] + 1e-6 * J1


def test_an_incompatible_or_missing_guess_exits_2(coarse_biped, tmp_path, capsys):
    _, _, coarse = coarse_biped
    out = tmp_path / "never"

    def run(problem: str, guess) -> str:
        assert cli.main(["solve", problem, "--out", str(out), "--no-plots", "--guess", str(guess)]) == 2
        err = capsys.readouterr().err
        assert "--guess" in err and str(guess) in err
        return err

    err = run("biped_hzd_J1_k0", coarse)
    assert "solved by 'hzd'" in err and "holds model 'biped' solved by 'collocation'" in err
    assert "spacegaits-quadruped-solution/1" in run("quadruped_earth_bound_fixed", coarse)
    assert "not a directory" in run("biped_J1_k0", tmp_path / "missing")
    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.json").write_text(json.dumps({"model": "biped", "design": {"k": 0.0}}))  # schema 1
    err = run("biped_J1_k0", old)
    assert "schema_version 1" in err and "solve its problem again" in err
    (old / "summary.json").unlink()
    assert "not a result directory" in run("biped_J1_k0", old)
    (old / "solution.json").write_text("{not json")
    assert "not valid JSON" in run("biped_J1_k0", old)
    assert not out.exists()


def test_hzd_guess_maps_its_blocks_and_resamples_another_quadrature(tmp_path):
    """n = 16 -> n = 20: the stored blocks start the finer quadrature (same J1: the HZD cost
    barely moves with the quadrature)."""
    prob = load(write_problem(tmp_path / "h16.toml", "biped_hzd_J1_k0",
                              {"transcription.intervals": 16, "solver.starts": 1}))
    result, _ = records.solve_and_write(prob, tmp_path / "h16", plots=False, progress=None)
    assert result.success, result.reason
    stored = records.read_solution(tmp_path / "h16", prob)
    assert isinstance(stored, HZDStart) and set(stored.blocks) == set(result.solution.blocks)
    backend = backend_for(prob)
    np.testing.assert_allclose(backend.warm_guess(result.ocp, stored), result.nlp_result.w, rtol=0, atol=1e-12)
    target = write_problem(tmp_path / "h20.toml", "biped_hzd_J1_k0", {"transcription.intervals": 20})
    assert records.read_solution(tmp_path / "h16", load(target)).blocks["zd.theta_dot"].shape == (21, 1)
    other_degree = load(target).with_changes({"transcription.bezier_degree": 5})
    assert records.read_solution(tmp_path / "h16", other_degree).blocks is None  # fitted to the samples instead
    code = cli.main(["solve", target, "--out", str(tmp_path / "h20"), "--no-plots", "--guess", str(tmp_path / "h16")])
    assert code == 0
    warm = summary_of(tmp_path / "h20")
    cold_iterations = min(s["iterations"] for s in summary_of(tmp_path / "h16")["starts"])
    assert warm["solver"]["iterations"] < cold_iterations
    assert warm["costs"]["J1"] == pytest.approx(result.solution.costs["J1"], rel=1e-4)


def test_quadruped_round_trip(tmp_path, capsys):
    """Bound, 6 -> 8 intervals per phase: the same optimum as a cold solve on 8, in fewer
    iterations (by hand on a loaded machine: 19 against 53)."""
    coarse = load(write_problem(tmp_path / "q6.toml", "quadruped_earth_bound_fixed", {"transcription.intervals": 6}))
    result6, _ = records.solve_and_write(coarse, tmp_path / "q6", plots=False, progress=None)
    assert result6.success, result6.reason
    stored = records.read_solution(tmp_path / "q6", coarse)
    assert isinstance(stored, QuadrupedStart) and stored.costs == pytest.approx(result6.solution.costs)
    backend = backend_for(coarse)
    np.testing.assert_allclose(backend.warm_guess(result6.ocp, stored), backend.warm_guess(result6.ocp, result6.solution),
                               rtol=0, atol=1e-12)
    fine = str(problem_path("quadruped_earth_bound_fixed"))
    assert cli.main(["solve", fine, "--out", str(tmp_path / "q8"), "--no-plots", "--guess", str(tmp_path / "q6")]) == 0
    warm = summary_of(tmp_path / "q8")
    cold, _ = records.solve_and_write(load(fine), tmp_path / "q8_cold", plots=False, progress=None)
    assert warm["transcription"]["intervals_per_phase"][0] >= 8
    assert warm["solver"]["iterations"] < cold.solution.solver.iterations
    assert warm["costs"]["seed"] == pytest.approx(cold.solution.costs["seed"], rel=1e-5)
    # another contact sequence is not a start of this one
    capsys.readouterr()
    double = write_problem(tmp_path / "double.toml", "quadruped_earth_bound_fixed", {"gait.sequence": "bound_double"})
    assert cli.main(["solve", double, "--out", str(tmp_path / "never"), "--guess", str(tmp_path / "q6")]) == 2
    err = capsys.readouterr().err
    assert "--guess" in err and "double_stance" in err and "sequence" in err
