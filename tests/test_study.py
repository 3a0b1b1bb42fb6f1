"""The seed's study (spacegaits_ocp.experiments.studies): tables and findings on synthetic sweep
data, the continuation order, stored cases, and the fixed double-support pose constraint on a
coarse solve."""

import csv
import json

import numpy as np
import pytest
from conftest import PROBLEM_DIR, ROOT

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments import cases
from spacegaits_ocp.experiments.studies import PARTS, common, curves, fig2, fig2_hzd, gamma, parts, pose
from spacegaits_ocp.experiments.sweep import write_csv
from spacegaits_ocp.problem import from_dict, load
from spacegaits_ocp.solve import continuation
from spacegaits_ocp.transcription.biped_gait import fixed_pose

#: A coarse mesh: seconds per solve (not accurate enough for the checks to pass).
COARSE = {"transcription.intervals": 10, "transcription.degree": 3, "checks.max_refinements": 0}


def _comparison(path, rows):
    cols = ["cost", "stiffness", "success", "J1", "J2", "J3", "k"]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(r)


def _sweep_rows():
    """J1 falls from 100 (k = 0) to a minimum 2 at k = 2000; J2 is flat; one failed case."""
    rows = []
    i = 0
    for k in (0.0, 1000.0, 2000.0, 3000.0):
        for cost, J in (("J1", {0.0: 100.0, 1000.0: 10.0, 2000.0: 2.0, 3000.0: 4.0}[k]),
                        ("J2", {0.0: 0.05, 1000.0: 0.045, 2000.0: 0.04, 3000.0: 0.001}[k])):
            failed = cost == "J2" and k == 3000.0  # the lowest J2, but it failed its checks
            rows.append({"case": i, "design.k": k, "cost": cost, "success": not failed,
                         "status": "Solve_Succeeded", "reason": "failed checks: reintegration" if failed else "",
                         "J1": J if cost == "J1" else 50.0, "J2": J if cost == "J2" else 0.1, "J3": 1.0})
            i += 1
    return rows


def _optima():
    return {("J1", "zero"): common.Optimum("J1", "zero", True, {"J1": 120.0, "J2": 1, "J3": 1}, 0.0),
            ("J1", "free"): common.Optimum("J1", "free", True, {"J1": 1.9, "J2": 1, "J3": 1}, 2200.0),
            ("J2", "zero"): common.Optimum("J2", "zero", True, {"J1": 1, "J2": 0.04, "J3": 1}, 0.0),
            ("J2", "free"): common.Optimum("J2", "free", True, {"J1": 1, "J2": 0.035, "J3": 1}, 500.0)}


# --------------------------------------------------------------------------- Fig. 2 table
def test_sweep_csv_is_read_back_with_types(tmp_path):
    rows = _sweep_rows()
    write_csv(rows, tmp_path / "sweep.csv")  # the sweep's own writer
    back = common.read_rows(tmp_path / "sweep.csv")
    assert len(back) == len(rows)
    assert back[0]["design.k"] == 0.0 and back[0]["success"] is True and back[0]["reason"] is None
    assert back[-1]["success"] is False and back[-1]["J2"] == pytest.approx(0.001)


def test_fig2_normalises_by_the_lowest_successful_k0_cost_and_marks_the_joint_optimum():
    by_cost = {c.cost: c for c in curves.fig2_curves(_sweep_rows(), _optima(), costs=("J1", "J2"))}
    j1, j2 = by_cost["J1"], by_cost["J2"]
    # J1: the sweep's k = 0 (100) beats comparison.csv's (120); J2: comparison's 0.04 beats 0.05.
    assert j1.reference == 100.0 and j1.reference_source == "this sweep"
    assert j2.reference == 0.04 and j2.reference_source == "comparison.csv"
    np.testing.assert_allclose(j1.normalised, [1.0, 0.1, 0.02, 0.04])
    assert j1.joint_k == 2200.0 and j1.joint_normalised == pytest.approx(0.019)
    # the failed J2 case at 3000 is not the minimum although its cost is lowest
    assert j2.best_index == 2 and not j2.success[3]
    assert j1.least_cost_bracket == (1000.0, 3000.0)
    # within 10 % of the minimum 2: only k = 2000 (4 is 100 % above), widened by its neighbours
    assert j1.least_cost_region() == (1000.0, 3000.0)
    # within 150 %: 2000 and 3000, widened to [1000, 3000] (3000 is the end of the grid)
    assert j1.least_cost_region(1.5) == (1000.0, 3000.0)
    # within 500 %: 10 at k = 1000 too, widened to the k = 0 end
    assert j1.least_cost_region(5.0) == (0.0, 3000.0)
    # log-linear interpolation between k = 2000 (2) and 3000 (4) at 2200: 2 * 2 ** 0.2
    assert j1.curve_at(2200.0) == pytest.approx(2 * 2 ** 0.2)
    assert j1.curve_at(5000.0) is None


def test_fig2_findings_state_whether_the_joint_k_is_in_the_least_cost_region():
    found = curves.fig2_curves(_sweep_rows(), _optima(), costs=("J1", "J2"))
    text = fig2.fig2_markdown(found, ["J2 k = 3000: failed checks"])
    j1, j2 = curves.fig2_findings(found)
    assert "lies in the least-cost region" in j1 and "1.053 times the joint optimum" in j1 and "x10 (k = 0 -> 1000 N/m)" in j1
    # J2's joint k = 500 is outside [1000, 3000] around the grid minimum at 2000
    assert "does NOT lie" in j2
    assert "| 2000 | 2 | 0.02 | 0.04 | 1 |" in text
    assert "| 3000 | 4 | 0.04 | (0.001) | (0.025) |" in text  # the failed case in parentheses
    assert "J2 k = 3000: failed checks" in text


def test_fig2_keeps_the_lower_optimum_of_two_sources():
    rows = _sweep_rows() + [{"cost": "J1", "design.k": 1000.0, "success": True, "J1": 5.0,
                             "J2": 1.0, "J3": 1.0, "source": "continuation"},
                            {"cost": "J1", "design.k": 2000.0, "success": True, "J1": 3.0,
                             "J2": 1.0, "J3": 1.0, "source": "continuation"}]
    (j1,) = curves.fig2_curves(rows, _optima(), costs=("J1",))
    assert j1.J[1] == 5.0 and j1.source[1] == "continuation"
    assert j1.J[2] == 2.0 and j1.source[2] == "sweep"
    np.testing.assert_allclose(j1.by_source["continuation"][1:3], [5.0, 3.0])


def test_fig2_without_a_successful_k0_case_is_an_error():
    rows = [r for r in _sweep_rows() if r["design.k"] > 0]
    with pytest.raises(ValueError, match="k = 0"):
        curves.fig2_curves(rows, {}, costs=("J1",))


def test_continuation_starts_at_the_grid_k_nearest_to_the_joint_optimum_and_walks_outwards():
    grid = (0.0, 3000.0, 1000.0, 2000.0, 4000.0)
    assert continuation.nearest_value(grid, 2300.0) == 2000.0
    assert continuation.nearest_value(grid, None) == 2000.0
    order = continuation.outward_order(grid, 2000.0)
    assert order == [(2000.0, None), (3000.0, 2000.0), (4000.0, 3000.0), (1000.0, 2000.0), (0.0, 1000.0)]
    # every k once, every neighbour solved before the k that starts from it
    seen = set()
    for k, nb in order:
        assert nb is None or nb in seen
        seen.add(k)
    assert seen == set(grid)


def test_fig2_plot_is_written(tmp_path):
    from spacegaits_ocp.plots.study import plot_fig2

    path = plot_fig2(curves.fig2_curves(_sweep_rows(), _optima(), costs=("J1", "J2")), tmp_path / "f.png")
    assert path.stat().st_size > 5000


# --------------------------------------------------------------------------- gamma and pose tables
def _points():
    # share gamma J1 / J3: 0.2, 0.4, 0.7 (and a failed point)
    return [gamma.GammaPoint(0.001, 20.0, 0.08, 0.001 * 20.0 + 0.08, 1000.0, True),
            gamma.GammaPoint(0.003, 10.0, 0.045, 0.003 * 10 + 0.045, 2000.0, True),
            gamma.GammaPoint(0.005, 14.0, 0.03, 0.005 * 14 + 0.03, 4000.0, True),
            gamma.GammaPoint(0.01, 1.0, 0.5, 0.51, 3000.0, False)]


def test_gamma_share_regimes_and_the_equal_share_crossing():
    p = _points()
    assert p[0].share_J1 == pytest.approx(0.2) and p[0].regime == "J2 dominates"
    assert p[1].share_J1 == pytest.approx(0.4) and p[1].regime == "mixed"
    assert p[2].share_J1 == pytest.approx(0.7) and p[2].regime == "J1 dominates"
    # linear in log gamma between (0.003, 0.4) and (0.005, 0.7): a third of the way
    assert gamma.equal_share_gamma(p) == pytest.approx(0.003 * (0.005 / 0.003) ** (1 / 3))
    # the failed point at 0.01 is ignored
    assert gamma.equal_share_gamma(p[:2]) is None


def test_gamma_markdown_reports_shares_ranges_and_cold_start_local_optima():
    p = _points()
    cold = {0.003: gamma.GammaPoint(0.003, 300.0, 0.05, 0.95, 0.0, True)}
    text = gamma.gamma_markdown(p, cold, _optima())
    assert "| 0.003 | 10 | 0.045 | 0.075 | 40 % | mixed | 2000 |" in text
    assert "Equal contributions at gamma = 0.003557" in text
    assert "k_opt 1000 to 4000 N/m" in text  # the failed point (3000 at 0.01) is not in the ranges
    assert "12.7 times higher at gamma = 0.003" in text


def test_pose_rows_give_the_increase_beside_the_seed():
    summaries = {"J1": {"costs": {"J1": 2.85}, "design": {"k": 3000.0}, "success": True,
                        "gait": {"step_length": 0.765, "step_time": 0.92}},
                 "J2": {"costs": {"J2": 0.03}, "design": {"k": 100.0}, "success": True, "gait": {}}}
    rows = {r.cost: r for r in pose.pose_rows(summaries, _optima())}
    assert rows["J1"].increase == pytest.approx(0.5) and rows["J1"].seed_increase == pytest.approx(13.81 / 7.587 - 1)
    assert rows["J2"].increase == pytest.approx(0.03 / 0.035 - 1)
    text = pose.pose_markdown(list(rows.values()), summaries, np.pi / 8)
    assert "| J1 | 1.9 | 2.85 | +50 % |" in text and "+82 %" in text
    assert "**J1:** 1.9 -> 2.85 (+50 %): holds" in text
    assert "does NOT hold: no increase (the pose gait is feasible" in text  # J2 fell, same (unknown) meshes
    # A pose optimum on a refined mesh is not compared like for like with one on the file's mesh.
    summaries["J2"]["transcription"] = {"intervals": 58}
    optima = dict(_optima())
    optima[("J2", "free")] = common.Optimum("J2", "free", True, {"J1": 1, "J2": 0.035, "J3": 1}, 500.0, 30)
    rows = pose.pose_rows(summaries, optima)
    assert [(r.intervals_free, r.intervals_pose) for r in rows if r.cost == "J2"] == [(30, 58)]
    text = pose.pose_markdown(rows, summaries, np.pi / 8)
    assert "different meshes (58 intervals with the pose, after refinement, against 30)" in text


# --------------------------------------------------------------------------- stored cases
def test_a_stored_case_is_read_back_only_for_the_same_problem_starts_and_guess(tmp_path):
    prob = load(PROBLEM_DIR / "biped_J1_k0.toml")
    blocks = {"k": np.array([[2.0]]), "a": np.arange(6.0).reshape(2, 3)}
    summary = {"success": True, "costs": {"J1": 3.0}, "design": {"k": 2.0}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    stamp = cases.case_stamp(prob, 2, guess=blocks)
    cases.mark_case(tmp_path, stamp, 1.5, also_from=1, blocks=blocks)
    back = cases.read_case(tmp_path, stamp)
    assert back.reused and back.summary == summary and back.wall == 1.5 and back.cost("J1") == 3.0
    assert cases.guess_digest(back.blocks) == stamp["guess"]  # a read-back case seeds its neighbours alike
    assert back.start().blocks is back.blocks and back.start().design == {"k": 2.0} and back.k == 2.0
    for other in (cases.case_stamp(prob, 1, guess=blocks), cases.case_stamp(prob, 2),
                  cases.case_stamp(prob.with_changes({"design.k": 5.0}), 2, guess=blocks)):
        assert cases.read_case(tmp_path, other) is None
    with pytest.raises(InputError, match="case.json"):
        cases.solve_case(prob, tmp_path, 3, solve=False)
    worse = cases.StoredCase({"success": True, "costs": {"J1": 4.0}, "design": {"k": 0.0}})
    failed = cases.StoredCase({"success": False, "costs": {"J1": 1.0}, "design": {"k": 0.0}})
    assert cases.lower_case(back, worse, "J1") is back and cases.lower_case(failed, worse, "J1") is worse
    assert cases.lower_case(None, None, "J1") is None


def test_missing_results_are_an_input_error(tmp_path):
    with pytest.raises(InputError):
        common.read_rows(tmp_path / "nothing.csv")
    with pytest.raises(InputError, match="part"):
        parts.run("fig3", tmp_path)
    with pytest.raises(InputError, match="comparison.csv"):  # no `spacegaits compare` results
        parts.run("pose", tmp_path, solve=False)
    _comparison(tmp_path / "comparison.csv", [
        {"cost": "J1", "stiffness": "free", "success": True, "J1": 0.5, "J2": 0.09, "J3": 0.09, "k": 4400.0}])
    with pytest.raises(InputError, match="cases"):  # nothing solved yet
        parts.run("gamma", tmp_path, solve=False)


# --------------------------------------------------------------------------- fixed pose constraint
def test_pose_keys_default_off_and_are_validated():
    prob = load(PROBLEM_DIR / "biped_J1_k0.toml")
    assert prob["gait"]["fixed_pose"] is False and prob["gait"]["pose_angle"] == pytest.approx(np.pi / 8)
    with pytest.raises(InputError, match="gait.pose_angle"):
        from_dict({"gait": {"pose_angle": 2.0}})
    shipped = load(PROBLEM_DIR / "study_pose_J1_kfree.toml")
    assert shipped["gait"]["fixed_pose"] is True and shipped["design"]["k_mode"] == "free"
    np.testing.assert_allclose(fixed_pose(0.3), [0.3, -0.3, 0.0, 0.0, 0.3])


def test_the_pose_of_the_table_is_the_pose_of_the_constraint():
    for a in (0.2, np.pi / 8):
        np.testing.assert_array_equal(pose.pose_configuration(a), fixed_pose(a))


def test_fixed_pose_holds_at_the_solution_of_a_coarse_solve():
    from spacegaits_ocp.solve import solve

    prob = load(PROBLEM_DIR / "study_pose_J1_kfree.toml").with_changes(
        {**COARSE, "solver.starts": 1, "search.method": "local"})
    rep = solve(prob, progress=None)
    sol = rep.solution
    assert sol.solver.success, sol.solver.status
    a = prob["gait"]["pose_angle"]
    np.testing.assert_allclose(sol.X[:5, -1], fixed_pose(a), atol=1e-8)
    # relabelled through the impact: the mirrored pose at t = 0
    np.testing.assert_allclose(sol.X[:5, 0], [-a, a, 0.0, 0.0, -a], atol=1e-8)
    # the pose puts the swing foot on the ground, one pose step length ahead
    assert sol.step_length == pytest.approx(2 * prob["robot"]["leg_length"] * np.sin(a), abs=1e-8)
    # without the key the same coarse problem ends elsewhere
    free = solve(prob.with_changes({"gait.fixed_pose": False}), progress=None).solution
    assert np.max(np.abs(free.X[:5, -1] - fixed_pose(a))) > 1e-3


# --------------------------------------------------------------------------- the study commands (coarse)
def test_gamma_continuation_and_pose_commands_write_their_tables(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    _comparison(tmp_path / "comparison.csv", [
        {"cost": "J1", "stiffness": "free", "success": True, "J1": 0.5, "J2": 0.09, "J3": 0.09, "k": 4400.0},
        {"cost": "J2", "stiffness": "free", "success": True, "J1": 26.0, "J2": 0.005, "J3": 0.09, "k": 2500.0}])
    monkeypatch.setattr(gamma, "GAMMA_STARTS", 1)
    points = gamma.run_gamma(tmp_path, values=(0.002, 0.006), changes=COARSE, progress=None)
    assert [p.gamma for p in points] == [0.002, 0.006]
    for p in points:
        assert p.J3 == pytest.approx(p.gamma * p.J1 + p.J2, rel=1e-6)
        info = json.loads((tmp_path / "gamma_cases" / f"gamma={p.gamma:g}" / cases.MARKER).read_text())
        assert info["also_from"] >= 1  # the descending pass starts from the ascending optimum
    text = (tmp_path / "gamma.md").read_text()
    assert "| 0.002 |" in text and "| 0.006 |" in text and (tmp_path / "gamma.png").is_file()
    # read back, not solved again
    again = gamma.run_gamma(tmp_path, values=(0.002, 0.006), changes=COARSE, progress=None)
    assert [p.J3 for p in again] == [p.J3 for p in points]
    # the pose cases by the local multistart here (the design search is tested in test_search.py)
    rows = pose.run_pose(tmp_path, changes={**COARSE, "solver.starts": 1, "search.method": "local"}, progress=None)
    assert {r.cost for r in rows} == {"J1", "J2"}
    assert "| J1 |" in (tmp_path / "pose.md").read_text() and (tmp_path / "pose.csv").is_file()


def test_fig2_chain_solves_each_k_once_from_its_neighbour(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(fig2, "FIG2_ANCHOR_STARTS", 1)
    rows = fig2.fig2_chain("J1", str(tmp_path), 1900.0, grid=(0.0, 2000.0, 4000.0), changes=COARSE)
    assert [r["design.k"] for r in rows] == [2000.0, 4000.0, 0.0]
    for r in rows[1:]:
        info = json.loads((tmp_path / "fig2_cases" / "J1" / f"k={r['design.k']:g}" / cases.MARKER).read_text())
        assert info["also_from"] == 1
    assert all(r["source"] == "continuation" for r in rows)


@pytest.mark.slow
@pytest.mark.parametrize("part", PARTS)
def test_study_part_regenerates_from_the_problem_files(part, tmp_path, monkeypatch):
    """The full study part (tens of minutes, more for the comparison it needs first): every part
    but fig2_hzd and gait_map reads the Table II optima of `spacegaits compare`, solved here into
    tmp_path."""
    from spacegaits_ocp.experiments.compare import run_comparison

    monkeypatch.chdir(ROOT)
    if part not in ("fig2_hzd", "gait_map"):
        run_comparison(load(PROBLEM_DIR / "biped_J1_kfree.toml"), tmp_path, plots="none")
    out = parts.run(part, tmp_path, workers=1, progress=None)
    assert (tmp_path / f"{part}.md").is_file() and (tmp_path / f"{part}.png").is_file()
    assert out


# --------------------------------------------------------------------------- Fig. 2 by HZD
#: A coarse HZD quadrature (not accurate enough for every check to pass).
COARSE_HZD = {"transcription.intervals": 10}


def test_fig2_hzd_chain_continues_from_neighbours_and_reads_back(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    grid = (0.0, 4000.0, 8000.0)
    out = fig2_hzd.fig2_hzd_chain("J1", str(tmp_path), grid=grid, changes=COARSE_HZD)
    rows = out["rows"]
    assert [(r["source"], r["design.k"]) for r in rows] == \
        [("cold start", k) for k in grid] + [("continuation", k) for k in grid]
    root = tmp_path / "fig2_hzd_cases" / "J1"
    joint_k = out["joint"]["design"]["k"]
    anchor = continuation.nearest_value(grid, json.loads((root / "kfree" / "summary.json").read_text())["design"]["k"])
    for k in grid:
        cold = json.loads((root / "cold" / f"k={k:g}" / cases.MARKER).read_text())
        cont = json.loads((root / "continuation" / f"k={k:g}" / cases.MARKER).read_text())
        assert cold["starts"] == 1 and cold["guess"] is None
        assert cont["starts"] == 0 and cont["guess"] is not None  # only the neighbour's (or joint) optimum
        assert json.loads((root / "cold" / f"k={k:g}" / "summary.json").read_text())["design"]["k"] == k
    # the anchor starts from the joint optimum's blocks, the next k from the better one at the anchor
    kfree = json.loads((root / "kfree" / cases.MARKER).read_text())
    blocks = {n: np.array(v) for n, v in kfree["blocks"].items()}
    assert json.loads((root / "continuation" / f"k={anchor:g}" / cases.MARKER).read_text())["guess"] \
        == cases.guess_digest(blocks)
    # the joint optimum is no costlier than any successful fixed-k optimum
    ok = [r["J1"] for r in rows if r["success"]]
    if ok and out["joint"]["success"]:
        assert out["joint"]["costs"]["J1"] <= min(ok) * (1 + 1e-6)
    assert joint_k >= -1e-3  # k >= 0 up to IPOPT's bound tolerance (scaled by 1e4)
    # read back, not solved again (solve=False raises for a missing case)
    again = fig2_hzd.fig2_hzd_chain("J1", str(tmp_path), grid=grid, changes=COARSE_HZD, solve=False)
    assert [r["J1"] for r in again["rows"]] == [r["J1"] for r in rows]
    with pytest.raises(InputError, match=cases.MARKER):
        fig2_hzd.fig2_hzd_chain("J1", str(tmp_path), grid=grid + (2000.0,), changes=COARSE_HZD, solve=False)


def test_fig2_hzd_markdown_states_the_findings_and_table2_beside_the_seed():
    rows = [{"cost": "J1", "design.k": k, "success": True, "J1": J, "J2": 1.0, "J3": 1.0, "source": src}
            for k, J in ((0.0, 250.0), (5000.0, 45.0), (10000.0, 43.0)) for src in ("cold start", "continuation")]
    optima = {("J1", "free"): common.Optimum("J1", "free", True, {"J1": 42.8, "J2": 1, "J3": 1}, 8700.0)}
    found = curves.fig2_curves(rows, optima, costs=("J1",), optima_source="biped_hzd_<cost>_kfree")
    text = fig2_hzd.fig2_hzd_markdown(found, [], (0.0, 5000.0, 10000.0))
    assert text.startswith(fig2_hzd.FIG2_HZD_TITLE) and "`spacegaits study fig2_hzd`" in text
    assert "| 10000 | 43 | 0.172 |" in text and "J1 k = 8700" in text
    assert "jointly optimised k = 8700 N/m with J = 42.8 (0.171 of J(k = 0))" in text
    assert "J1: seed 209.3 -> 7.587 (ratio 0.0363); here 250 -> 42.8 at k = 8700 N/m, ratio 0.171" in text
    assert "lies in the least-cost region" in text


def test_study_parts_include_fig2_hzd_and_it_needs_no_comparison(tmp_path):
    assert "fig2_hzd" in PARTS
    with pytest.raises(InputError, match="fig2_hzd_cases"):  # nothing solved yet, and no comparison.csv needed
        parts.run("fig2_hzd", tmp_path, solve=False)
