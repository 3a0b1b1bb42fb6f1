"""The design search over k: grid, a known two-basin answer, the certificate in summary.json, and
the multipliers in the problem file's terms against finite differences."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PROBLEM_DIR, assert_no_regression
from known_problems import TwoBasinBackend

from spacegaits_ocp import records
from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import problem_path
from spacegaits_ocp.solve import local_solve, solve
from spacegaits_ocp.solve.search import CERTIFICATE_TOLERANCE, profile_grid, searches


def _two_basin_problem(name: str, points: int, changes: dict | None = None):
    """biped_J1_kfree's settings with k in [0, 5] for :class:`TwoBasinBackend` (one start, a linear
    grid of ``points``), with ``changes`` on top."""
    return load(problem_path("biped_J1_kfree")).with_changes(
        {"design.k_min": 0.0, "design.k_max": 5.0, "design.k": 0.5, "solver.starts": 1, "search.points": points,
         "search.spacing": "linear", **(changes or {})}, name=name)


def test_log_grid_starts_positive_and_has_zero_as_its_own_point():
    prob = load(problem_path("biped_J1_kfree"))
    ks = profile_grid(prob.with_changes({"search.points": 5}))
    assert ks[0] == 0.0 and ks[1] > 0 and np.all(np.diff(np.log(ks[1:])) == pytest.approx(np.log(ks[2] / ks[1])))
    assert ks[-1] == prob["design"]["k_max"] and len(ks) == 5
    lin = profile_grid(prob.with_changes({"search.points": 3, "search.spacing": "linear", "search.k_low": 1000.0,
                                          "search.k_high": 5000.0}))
    np.testing.assert_allclose(lin, [1000.0, 3000.0, 5000.0])
    q = load(problem_path("quadruped_earth_design"))
    assert profile_grid(q)[0] == q["design"]["k_min"] > 0  # no zero point where k_min > 0


@pytest.fixture
def two_basins(monkeypatch, tmp_path):
    """The search on :class:`~known_problems.TwoBasinBackend` (registered for this test)."""
    from spacegaits_ocp.solve import backends
    from spacegaits_ocp.solve.search import search_solve

    be = TwoBasinBackend()
    monkeypatch.setitem(backends._INSTANCES, be.name, be)
    prob = _two_basin_problem("two_basins", points=11)
    local = local_solve(prob, workers=1, progress=None, backend=be)
    found = search_solve(prob, workers=1, progress=None, backend=be)
    return prob, local, found


def test_the_search_finds_the_better_basin(two_basins):
    """From the default guess the local solve stays in the worse basin; the search finds the
    global minimum, and its certificate holds."""
    _, local, found = two_basins
    (k_worse, f_worse), (k_star, f_star) = TwoBasinBackend.minima()
    assert local.solution.design["k"] == pytest.approx(k_worse, abs=1e-4)
    assert local.cost == pytest.approx(f_worse, abs=1e-8)
    assert found.solution.design["k"] == pytest.approx(k_star, abs=1e-4)
    assert found.cost == pytest.approx(f_star, abs=1e-8)
    cert = found.search["certificate"]
    assert cert["holds"] and cert["best_joint_objective"] <= cert["best_profile_objective"]
    assert len(found.search["profile"]) == 11 and all(p["success"] for p in found.search["profile"])


def test_local_points_hold_k_at_each_grid_value_and_bound_the_reported_optimum(monkeypatch):
    """``search.local_points``: the file's own local solve at every grid k with k held; the
    reported optimum is at or below each of them, and the search still finds the better basin."""
    from spacegaits_ocp.solve import backends
    from spacegaits_ocp.solve.search import search_solve

    be = TwoBasinBackend()
    monkeypatch.setitem(backends._INSTANCES, be.name, be)
    prob = _two_basin_problem("two_basins_local", points=6, changes={"search.local_points": True})
    found = search_solve(prob, workers=1, progress=None, backend=be)
    held = found.search["local_points"]
    k = np.array([h["k"] for h in held])
    grid = np.linspace(0.0, 5.0, 6)
    assert np.all(np.diff(k) > 0) and np.all(np.isin(grid, k))
    # two rounds of midpoints beside the two best points: more points, each halfway between two solved ones
    extra = sorted(set(k) - set(grid))
    assert 0 < len(extra) <= 2 * 2 * prob["search"]["local_rounds"]
    assert all(any(abs(e - 0.5 * (a + b)) < 1e-12 for a in k for b in k if a < e < b) for e in extra)
    assert all(h["success"] and h["joint"]["success"] for h in held)
    # with k held the best x is k: f = (k-1)^2 (k-4)^2 / 4 - k / 4 + 2
    assert [h["objective"] for h in held] == pytest.approx(list((k - 1) ** 2 * (k - 4) ** 2 / 4 - k / 4 + 2), abs=1e-8)
    assert found.cost <= min(h["objective"] for h in held) + 1e-9
    assert found.cost <= min(h["joint"]["objective"] for h in held) + 1e-9
    assert found.search["certificate"]["best_local_point_objective"] == pytest.approx(
        min(h["objective"] for h in held))
    assert found.solution.design["k"] == pytest.approx(TwoBasinBackend.minima()[1][0], abs=1e-4)


def test_final_candidates_refine_one_gait_per_basin(monkeypatch):
    """``search.final_candidates = 2``: the two lowest candidates of distinct k (one per basin)
    are each refined and checked, and the lower of the two is reported."""
    from spacegaits_ocp.solve import backends
    from spacegaits_ocp.solve.search import search_solve

    be = TwoBasinBackend()
    monkeypatch.setitem(backends._INSTANCES, be.name, be)
    prob = _two_basin_problem("two_basins_finals", points=11, changes={"search.final_candidates": 2})
    found = search_solve(prob, workers=1, progress=None, backend=be)
    finals = found.search["final_candidates"]
    assert len(finals) == 2 and all(f["success"] for f in finals)
    (k_worse, f_worse), (k_star, f_star) = TwoBasinBackend.minima()
    by_k = sorted((f["k"], f["objective"]) for f in finals)
    expected = sorted([(k_worse, f_worse), (k_star, f_star)])
    assert [k for k, _ in by_k] == pytest.approx([k for k, _ in expected], abs=1e-4)
    assert [f for _, f in by_k] == pytest.approx([f for _, f in expected], abs=1e-8)
    assert found.cost == pytest.approx(min(f["objective"] for f in finals)) == pytest.approx(f_star, abs=1e-8)


def test_when_the_lowest_candidate_fails_its_checks_the_next_one_is_reported(monkeypatch):
    """``search.final_candidates = 1`` and the better basin's gait fails a check: the next
    candidate of distinct k (the other basin) is refined too and, passing, reported."""
    from spacegaits_ocp.solve import backends
    from spacegaits_ocp.solve.result import Check, CheckReport
    from spacegaits_ocp.solve.search import search_solve

    (k_worse, f_worse), (k_star, _) = TwoBasinBackend.minima()
    be = TwoBasinBackend()
    be.check = lambda problem, sol: CheckReport(checks={"basin": Check("basin", float(abs(sol.k - k_star) < 0.5), 0.0)})
    monkeypatch.setitem(backends._INSTANCES, be.name, be)
    prob = _two_basin_problem("two_basins_fallback", points=11, changes={"search.final_candidates": 1})
    found = search_solve(prob, workers=1, progress=None, backend=be)
    finals = found.search["final_candidates"]
    assert [f["success"] for f in finals] == [False, True]
    assert found.success and found.solution.design["k"] == pytest.approx(k_worse, abs=1e-4)
    assert found.cost == pytest.approx(f_worse, abs=1e-8)


def test_a_held_point_warm_starts_as_the_fixed_k_file_does():
    """The search's held points choose their warm-start cost as ``design.k_mode = "fixed"`` does
    (biped J2: from J3; with k free: from J1), so a held point is the audit's fixed-k solve."""
    from spacegaits_ocp.solve.backends import backend_for
    from spacegaits_ocp.solve.driver import _as_stated

    prob = load(problem_path("biped_J2_kfree"))
    be = backend_for(prob)
    assert be.warm_start_cost(prob) == "J1"
    held = _as_stated(prob, {"k": (7000.0, 7000.0)}, "k")
    assert held["design"]["k_mode"] == "fixed" and held["design"]["k"] == 7000.0
    assert be.warm_start_cost(held) == be.warm_start_cost(prob.with_changes({"design.k_mode": "fixed"})) == "J3"
    assert _as_stated(prob, None, "k") is prob and _as_stated(prob, {"k": (1.0, 2.0)}, "k") is prob


def test_the_certificate_is_in_summary_json(tmp_path):
    """A shipped k-free problem (the HZD J2 one, coarse) writes the profile, the certificate, the
    active constraints and profile.png."""
    prob = load(problem_path("biped_hzd_J2_kfree")).with_changes(
        {"search.points": 4, "solver.starts": 1, "transcription.intervals": 10}, name="hzd_search")
    records.solve_and_write(prob, tmp_path, plots=True, workers=1, progress=None)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    search = on_disk["search"]
    assert len(search["profile"]) == prob["search"]["points"]
    assert all({"k", "objective", "success"} <= set(p) for p in search["profile"])
    ok = [p["objective"] for p in search["profile"] if p["success"]]
    cert = search["certificate"]
    assert cert["best_profile_objective"] == pytest.approx(min(ok))
    assert cert["holds"] == (cert["best_joint_objective"] <= min(ok) * (1 + CERTIFICATE_TOLERANCE))
    assert (tmp_path / "profile.png").is_file() and "profile.png" in on_disk["files"]
    keys = {e["key"] for e in on_disk["active_constraints"]["by_key"]}
    assert keys and keys <= {
        "gait.leg_deflection_max", "actuators.torque_max", "actuators.force_max", "gait.step_time_min",
        "gait.step_time_max", "design.k_min", "design.k_max", "gait.torso_angle_max", "gait.liftoff_velocity_min",
        "gait.touchdown_velocity_min", "gait.speed_min", "gait.speed_max", "robot.friction",
        "transcription.stability_margin", "gait.mu_margin", "gait.normal_force_min", "actuators.use_max"}


#: Problems whose multipliers are checked against finite differences: (shipped file, changes, the
#: keys checked (None: every active one but robot.friction), at least how many).  The quadruped
#: case tightens the robust Earth bound's torque and normal-force margins until they hold the
#: optimum, and checks the margins' keys (the others are the biped's kind of bound).
MULTIPLIER_CASES = {
    "biped": ("biped_J1_k0", {"transcription.intervals": 12, "transcription.presolve": 0,
                              "transcription.degree": 3}, None, 2),
    "quadruped": ("quadruped_earth_bound_robust", {"transcription.intervals": 6, "gait.normal_force_min": 1.2,
                                                   "actuators.use_max": 0.3, "solver.compile": "never"},
                  {"gait.mu_margin", "robot.friction", "gait.normal_force_min", "actuators.use_max"}, 4),
}


@pytest.mark.parametrize("case", sorted(MULTIPLIER_CASES))
def test_multipliers_give_the_cost_change_per_unit_of_a_bound(case):
    """d J / d value from the multipliers (the envelope theorem) against central finite
    differences of re-solved optima, for the bounds that hold the optimum."""
    name, changes, keys, least = MULTIPLIER_CASES[case]
    prob = load(problem_path(name)).with_changes(changes)
    base = local_solve(prob, starts=1, workers=1, progress=None, refine=False)
    assert base.nlp_result.success
    by_key: dict = {}
    for e in base.ocp.nlp.sensitivities(base.nlp_result):
        if e["active_rows"] and (e["key"] in keys if keys else e["key"] != "robot.friction"):
            by_key[e["key"]] = by_key.get(e["key"], 0.0) + e["d_cost_d_value"]
    assert len(by_key) >= least, sorted(by_key)
    for key, d_cost in by_key.items():
        table, sub = key.split(".")
        v = prob[table][sub]
        h = 1e-4 * max(abs(v), 1e-2)
        # a margin at its default 0 (gait.clearance_height, gait.normal_force_min) can only grow,
        # and one at its upper end 1 (gait.mu_margin, actuators.use_max) only shrink: a one-sided
        # difference there, a central one elsewhere
        steps = (1, 0) if v == 0.0 else (0, -1) if (v == 1.0 and sub in ("mu_margin", "use_max")) else (1, -1)
        J = [local_solve(prob.with_changes({key: v + s * h}), starts=0, workers=1, also_from=[base.solution],
                         progress=None, refine=False).nlp_result.f for s in steps]
        fd = (J[0] - J[1]) / ((steps[0] - steps[1]) * h)
        assert d_cost == pytest.approx(fd, rel=1e-3, abs=1e-6 * base.cost), key


#: The shipped problems with a free stiffness (the design search is their default).
KFREE = sorted(p.stem for p in PROBLEM_DIR.glob("*.toml") if searches(load(p)))


@pytest.mark.slow
@pytest.mark.parametrize("name", KFREE)
def test_the_search_of_every_shipped_kfree_problem(name):
    """``spacegaits solve`` of each shipped k-free file (the search): checked, at or below the
    stored cost of the local multistart, and certified."""
    result = solve(load(PROBLEM_DIR / f"{name}.toml"), progress=None)
    assert result.success, result.reason
    assert_no_regression(name, result.cost)
    assert result.search["certificate"]["holds"]


def test_held_bounds_reach_the_multistart_workers():
    """A local solve with k held (the search's held points): the multistart's worker processes
    hold k too, so two workers give the one-process result, and k stays at the held value."""
    prob = load(problem_path("biped_J1_kfree")).with_changes(
        {"search.method": "local", "solver.starts": 2, "transcription.intervals": 8, "transcription.presolve": 0,
         "transcription.degree": 3, "design.k": 3000.0})
    held = {"k": (3000.0, 3000.0)}
    one = local_solve(prob, workers=1, progress=None, bounds=held, refine=False)
    two = local_solve(prob, workers=2, progress=None, bounds=held, refine=False)
    for r in (one, two):
        assert r.solution.design["k"] == pytest.approx(3000.0, rel=1e-9)
        assert [s["objective"] for s in r.starts] == pytest.approx([s["objective"] for s in one.starts], rel=1e-9)
