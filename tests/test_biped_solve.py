"""Every shipped biped problem is solved and physically checked; the seed's findings."""

import csv
import json

import numpy as np
import pytest
from conftest import PROBLEM_DIR, assert_no_regression

from spacegaits_ocp import cli
from spacegaits_ocp.problem import load
from spacegaits_ocp.records.biped import TRAJECTORY_COLUMNS, write_results

#: The shipped free-collocation biped problems (the HZD ones are solved in test_hzd.py).
SHIPPED = sorted(p.stem for p in PROBLEM_DIR.glob("biped_*.toml")
                 if load(p)["transcription"]["method"] == "collocation")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_problem_converges_and_passes_every_check(solved, name):
    rep = solved(name)
    assert rep.solution.solver.success, rep.solution.solver.status
    assert rep.success, rep.reason
    checks = rep.checks.checks
    assert checks["reintegration"].value < 1e-4
    assert checks["impact_momentum"].value < 1e-9
    assert checks["dense_grf_unilateral"].value < 1e-3
    assert checks["dense_friction_cone"].value < 1e-3
    assert checks["passive_energy"].value < 1e-7
    sol = rep.solution
    assert_no_regression(name, sol.costs[rep.problem.cost])
    # The gait is inside its speed window and periodic through the impact map.
    assert 0.8 - 1e-6 <= sol.speed <= 0.85 + 1e-6
    np.testing.assert_allclose(sol.X[:, 0], sol.x_plus, atol=1e-7)


def test_the_robust_file_keeps_its_margins_on_the_dense_grid(solved, tmp_path):
    """biped_J1_kfree_robust: the friction use, the least normal force, the clearance above its
    profile and the actuator use, measured on the dense re-integrated grid, honour the file's
    margins (to the checks' force tolerance between the collocation points), and summary.json
    reports them beside the requested values; the nominal file uses more of the friction cone."""
    rep = solved("biped_J1_kfree_robust")
    gait, act = rep.problem["gait"], rep.problem["actuators"]
    assert rep.success, rep.reason
    found = write_results(rep, tmp_path, plots=False)["margins"]
    got, asked = found["achieved"], found["requested"]
    assert asked == {"gait.mu_margin": 0.8, "gait.normal_force_min": 0.1, "gait.clearance_height": 0.02,
                     "actuators.use_max": 0.9}
    assert got["friction_use"] <= gait["mu_margin"] + 1e-3
    assert got["impulse_friction_use"] <= gait["mu_margin"] + 1e-6
    assert got["normal_force_min"] >= gait["normal_force_min"] - 1e-3
    assert got["clearance_above_profile_min"] >= -1e-3 * rep.problem["robot"]["leg_length"]
    assert got["swing_foot_height_max"] >= gait["clearance_height"]
    assert got["actuator_use"] <= act["use_max"] + 1e-9
    nominal = solved("biped_J1_kfree").checks.details["margins"]
    assert nominal["friction_use"] > gait["mu_margin"] + 1e-3 or nominal["normal_force_min"] < 0.1 - 1e-3
    assert rep.cost >= solved("biped_J1_kfree").cost


def test_presolve_ladder_carries_the_coarse_optimum_to_the_file_mesh(solved):
    """``transcription.presolve = 6`` (biped_J1_k0): the multistart runs on 6 intervals, its
    optimum warm-starts 15 and then the file's 30; the coarse optima are in the history, the
    final one is on the file's mesh or a refinement of it."""
    from spacegaits_ocp.solve.backends.biped import presolve_ladder

    prob = load(PROBLEM_DIR / "biped_J1_k0.toml")
    assert prob["transcription"]["presolve"] == 6 and prob["transcription"]["intervals"] == 30
    assert presolve_ladder(6, 30) == [6, 15] and presolve_ladder(0, 30) == [] and presolve_ladder(12, 30) == [12]
    rep = solved("biped_J1_k0")
    ladder = [h for h in rep.history if h.get("role") == "presolve"]
    assert [h["mesh"] for h in ladder] == [6, 15]
    assert all(h["status"] == "Solve_Succeeded" for h in ladder)
    assert rep.solution.solver.meshes[:3] == [6, 15, 30] and rep.solution.N >= 30
    # The multistart's guesses were solved on the coarsest mesh.
    assert len(rep.starts) == prob["solver"]["starts"]


@pytest.mark.parametrize("cost, mode, setting, expected", [
    ("J2", "fixed", "auto", "J3"), ("J2", "free", "auto", "J1"), ("J3", "free", "auto", "J1"),
    ("J3", "fixed", "auto", None), ("J1", "free", "auto", None), ("J2", "free", "none", None),
    ("J2", "free", "J3", "J3"), ("J3", "fixed", "J1", "J1"), ("J1", "fixed", "J1", None),
])
def test_warm_start_cost_follows_the_file(cost, mode, setting, expected):
    from spacegaits_ocp.solve.backends.biped import warm_start_cost

    prob = load(PROBLEM_DIR / "biped_J1_k0.toml").with_changes(
        {"cost": cost, "design.k_mode": mode, "solver.warm_start": setting})
    assert warm_start_cost(prob) == expected


@pytest.mark.parametrize("name", ["biped_J2_kfree", "biped_J3_kfree"])
def test_k_free_J2_and_J3_start_from_the_J1_optimum(solved, name):
    """``solver.warm_start = "auto"``: the multistart ran on J1 (on the file's presolve ladder),
    its optimum on the file's mesh started the problem's own cost."""
    rep = solved(name)
    prob = load(PROBLEM_DIR / f"{name}.toml")
    first = [h for h in rep.history if h["cost"] == "J1"]
    assert first and first[-1]["role"] == "warm start" and first[-1]["mesh"] == prob["transcription"]["intervals"]
    assert all(h["cost"] == prob.cost for h in rep.history[len(first):])
    assert rep.solution.stiffness > 1000.0


def test_compare_starts_each_case_from_the_finished_optima_of_its_stiffness():
    """compare's cases in ORDER: J1 from guesses; J3 at k = 0 also from J1's optimum; J3 with
    k free from J1 k free, also from J3 k = 0; J2 at k = 0 from J3, also from J1; J2 with k
    free from J1 k free, also from J3 k free and J2 k = 0."""
    from types import SimpleNamespace

    from spacegaits_ocp.experiments.compare import ORDER, case_problem, case_starts

    base = load(PROBLEM_DIR / "biped_J1_kfree.toml")
    done, seen = {}, {}
    for cost, stiff in ORDER:
        warm, also = case_starts(case_problem(base, cost, stiff), cost, stiff, done)
        seen[(cost, stiff)] = (warm, also)
        done[(cost, stiff)] = SimpleNamespace(report=SimpleNamespace(solution=f"{cost}_{stiff}"))
    assert seen[("J1", "zero")] == (None, []) and seen[("J1", "free")] == (None, ["J1_zero"])
    assert seen[("J3", "zero")] == (None, ["J1_zero"])
    assert seen[("J3", "free")] == ("J1_free", ["J3_zero"])
    assert seen[("J2", "zero")] == ("J3_zero", ["J1_zero"])
    assert seen[("J2", "free")] == ("J1_free", ["J3_free", "J2_zero"])


def test_compare_takes_each_case_from_the_file_that_states_it():
    """Several files: each is the (cost, k = 0 / k free) case it states, as it stands; a file of
    another robot, a second file of one case or a file with k fixed elsewhere than 0 is refused,
    naming the file and the key."""
    from spacegaits_ocp.errors import InputError
    from spacegaits_ocp.experiments.compare import case_files, case_of

    names = [f"biped_{c}_{k}" for c in ("J1", "J2", "J3") for k in ("k0", "kfree")]
    files = case_files([load(PROBLEM_DIR / f"{n}.toml") for n in names])
    assert {case: prob.name for case, prob in files.items()} == {
        (c, "zero" if k == "k0" else "free"): f"biped_{c}_{k}" for c in ("J1", "J2", "J3") for k in ("k0", "kfree")}
    assert files[("J2", "free")]["transcription"]["presolve"] == 6  # the J2 file's own ladder
    j1 = load(PROBLEM_DIR / "biped_J1_kfree.toml")
    with pytest.raises(InputError, match="design.k"):
        case_of(j1.with_changes({"design.k_mode": "fixed", "design.k": 3000.0}))
    with pytest.raises(InputError, match="one file per case"):
        case_files([j1, j1])
    with pytest.raises(InputError, match=r"\[robot\]"):
        case_files([j1, load(PROBLEM_DIR / "biped_J2_kfree.toml").with_changes({"robot.hip_mass": 20.0})])


def test_inverse_dynamics_inputs_recover_the_inputs_that_made_the_accelerations():
    """On states with accelerations from the stance dynamics under known piecewise-constant
    inputs, the guess's least squares returns those inputs; outside the bounds it clips."""
    from spacegaits_ocp.models.biped import build_biped
    from spacegaits_ocp.solve.backends.biped import uniform
    from spacegaits_ocp.transcription.biped_gait import BipedGaitOCP

    prob = load(PROBLEM_DIR / "biped_J1_kfree.toml").with_changes({"transcription.intervals": 6})
    model = build_biped()
    ocp = BipedGaitOCP(prob, model, uniform(6))
    N, d = 6, ocp.scheme.degree
    rng = np.random.default_rng(3)
    Xc = np.vstack([rng.uniform(-0.4, 0.4, (2, N * d)), rng.uniform(-0.05, 0.05, (2, N * d)),
                    rng.uniform(-0.3, 0.3, (1, N * d)), rng.uniform(-1, 1, (5, N * d))])
    U = np.vstack([rng.uniform(-50, 50, (2, N)), rng.uniform(100, 600, (2, N))])
    p = ocp.params.vector(2500.0)
    ddq = np.array(model.stance.ode.map(N * d)(Xc, np.repeat(U, d, axis=1), np.tile(p[:, None], N * d)))[5:]
    np.testing.assert_allclose(ocp.inverse_dynamics_inputs(Xc, ddq, p), U, rtol=1e-8, atol=1e-8)
    big = np.array(model.stance.ode.map(N * d)(Xc, np.repeat(100 * U, d, axis=1), np.tile(p[:, None], N * d)))[5:]
    act = prob["actuators"]
    clipped = ocp.inverse_dynamics_inputs(Xc, big, p)
    assert np.all(np.abs(clipped[:2]) <= act["torque_max"]) and np.all(np.abs(clipped[2:]) <= act["force_max"])
    assert np.any(np.abs(clipped[2:]) == act["force_max"])


def test_freeing_k_lowers_J1_by_more_than_ten(solved):
    zero, free = solved("biped_J1_k0"), solved("biped_J1_kfree")
    assert free.solution.costs["J1"] < 0.1 * zero.solution.costs["J1"]
    assert free.solution.stiffness > 100.0


def test_free_stiffness_with_the_k0_start_never_costs_more(solved):
    """k = 0 is feasible for the k-free problem: started also from the k = 0 optimum (as
    ``compare`` does), the free optimum cannot be costlier."""
    from spacegaits_ocp.problem import load
    from spacegaits_ocp.solve import solve

    zero = solved("biped_J3_k0")
    prob = load(PROBLEM_DIR / "biped_J3_kfree.toml").with_changes({"solver.starts": 1, "search.method": "local"})
    free = solve(prob, also_from=[zero.solution], progress=None)
    assert free.success, free.reason
    assert free.solution.costs["J3"] <= zero.solution.costs["J3"] * 1.0001


def test_each_optimum_is_best_on_its_own_cost_among_the_k0_solutions(solved):
    sols = {c: solved(f"biped_{c}_k0").solution for c in ("J1", "J2", "J3")}
    # J1 optimum has the lowest J1, J2 optimum the lowest J2 (up to local optima of the others).
    assert sols["J1"].costs["J1"] <= min(s.costs["J1"] for s in sols.values()) * 1.0001
    assert sols["J2"].costs["J2"] <= min(s.costs["J2"] for s in sols.values()) * 1.0001


def test_outputs_summary_and_trajectory(solved, tmp_path):
    rep = solved("biped_J1_kfree")
    summary = write_results(rep, tmp_path, plots="all")
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["success"] is True and on_disk["problem"] == "biped_J1_kfree"
    for key in ("problem", "model", "cost", "success", "status", "costs", "design", "gait", "solver", "checks",
                "hildebrand"):
        assert key in on_disk
    assert set(on_disk["costs"]) == {"J1", "J2", "J3"}
    assert on_disk["solver"]["iterations"] > 0 and 0 < on_disk["solver"]["function_eval_share"] <= 1
    assert on_disk["hildebrand"]["duty_factor"]["left"] == pytest.approx(0.5, abs=0.01)
    with open(tmp_path / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header == [c for c, _, _ in TRAJECTORY_COLUMNS]
    assert header[:2] == ["t", "phase"] and header[2:7] == [f"q{i}" for i in range(1, 6)]
    t = np.array([float(r[0]) for r in rows[1:]])
    assert t[0] == 0.0 and t[-1] == pytest.approx(rep.solution.step_time)
    assert np.all(np.diff(t) > 0)
    for png in ("stick_figure.png", "joints.png", "leg_forces.png", "com.png", "grf.png"):
        assert (tmp_path / png).stat().st_size > 6_000  # two empty panels: about 4.7 kB
    assert on_disk["files"] == ["summary.json", "trajectory.csv", "solution.json", "stick_figure.png", "joints.png",
                                "leg_forces.png", "com.png", "grf.png"]
    # by default a result directory keeps two figures
    write_results(rep, tmp_path / "default")
    assert sorted(p.name for p in (tmp_path / "default").iterdir()) == \
        ["leg_forces.png", "solution.json", "stick_figure.png", "summary.json", "trajectory.csv"]
    assert summary["metrics"]["max_stance_spring_energy"] > 1.0


def test_a_coarse_mesh_fails_its_checks_honestly(tmp_path, capsys):
    """Implicit Euler on 8 intervals without refinement cannot meet 1e-4: exit 1, results written."""
    text = (PROBLEM_DIR / "biped_J1_k0.toml").read_text()
    text = text.replace("degree = 5", "degree = 1").replace("intervals = 30", "intervals = 8")
    text = text.replace("max_refinements = 4", "max_refinements = 0")
    path = tmp_path / "coarse.toml"
    path.write_text(text)
    out = tmp_path / "out"
    code = cli.main(["solve", str(path), "--out", str(out), "--no-plots"])
    assert code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is False
    assert "reintegration" in summary["reason"]
    assert summary["checks"]["reintegration"]["passed"] is False
    assert (out / "trajectory.csv").exists()
