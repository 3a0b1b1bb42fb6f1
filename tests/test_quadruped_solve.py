"""Every shipped quadruped problem file solves from its default guess, through the CLI back end.

One session-scoped fixture solves each ``problems/quadruped_*.toml`` once (plots only for
one of them) and the tests check the written files against the physics: re-integration of
every phase with the optimal torques, energy of the passive bound, the escape-velocity
limit, the slope, the Hildebrand class of each gait, and the ``solution.json`` round trip
that the forward simulator reads (:func:`spacegaits_ocp.records.quadruped.load_result`).
The design optimisations (Earth, Mars) are the slow ones and are marked ``slow``.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import NamedTuple

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pytest
from conftest import assert_no_regression, local_problem

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.records import solve_and_write
from spacegaits_ocp.records.quadruped import load_result

ROOT = Path(__file__).parent.parent
SHIPPED = sorted((ROOT / "problems").glob("quadruped_*.toml"))
SLOW = {"quadruped_earth_design", "quadruped_mars_design"}
PLOTTED = "quadruped_earth_bound_fixed"


@pytest.fixture(scope="session")
def solved(tmp_path_factory):
    """``solved(name) -> (outcome, result_dir)``, each problem solved once per session."""
    cache: dict = {}
    base = tmp_path_factory.mktemp("quadruped")

    def get(name: str):
        if name not in cache:
            prob = local_problem(name)
            out = base / name
            result, summary = solve_and_write(prob, out, plots="all" if name == PLOTTED else "none", progress=None)
            cache[name] = (Outcome(result.success, summary), out)
        return cache[name]

    return get


class Outcome(NamedTuple):
    """A solve's verdict and its summary.json content."""

    success: bool
    summary: dict


def _params():
    return [pytest.param(p.stem, marks=pytest.mark.slow) if p.stem in SLOW else p.stem for p in SHIPPED]


def test_every_required_problem_is_shipped():
    names = {p.stem for p in SHIPPED}
    for required in ("quadruped_earth_design", "quadruped_mars_design", "quadruped_moon_pronk",
                     "quadruped_moon_bound", "quadruped_itokawa_hop", "quadruped_slope10_bound",
                     "quadruped_coronal_pace", "quadruped_passive_bound", "quadruped_earth_bound_robust",
                     "quadruped_mars_bound_robust"):
        assert required in names


@pytest.mark.parametrize("name", _params())
def test_shipped_problem_converges_and_passes_every_check(solved, name):
    outcome, out = solved(name)
    s = json.loads((out / "summary.json").read_text())
    assert outcome.success, s["reason"]
    assert_no_regression(name, s["costs"][s["cost"]])
    assert s["success"] and s["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    # re-integration of every phase with the optimal piecewise-constant torques
    assert s["checks"]["reintegration"]["value"] < 1e-4
    for pp in s["checks_per_phase"]:
        assert pp["reintegration_error"] < 1e-4, pp
        assert pp["passive_energy_drift"] < 1e-7, pp
    for key in ("problem", "model", "cost", "success", "status", "costs", "design", "gait", "solver", "checks",
                "hildebrand"):
        assert key in s
    assert set(s["costs"]) == {"seed", "J1", "J2", "J3"}
    assert s["solver"]["starts"] == 1 and s["solver"]["iterations"] > 0


@pytest.mark.parametrize("name", ["quadruped_earth_bound_robust", "quadruped_mars_bound_robust"])
def test_the_robust_files_keep_their_margins_on_the_dense_grid(solved, name):
    """The robust bounds: friction use, least normal force inside the stance window, clearance
    above its profile and actuator use, measured on the dense re-integrated grid, honour the
    file's margins (to the checks' force tolerance between the collocation points), and
    summary.json reports them beside the requested values.  The nominal Earth bound (same
    design) uses more of the friction cone and costs less."""
    outcome, _ = solved(name)
    assert outcome.success, outcome.summary["reason"]
    prob = problem_file.load(ROOT / "problems" / f"{name}.toml")
    gait, act = prob["gait"], prob["actuators"]
    got, asked = outcome.summary["margins"]["achieved"], outcome.summary["margins"]["requested"]
    assert asked == {"gait.mu_margin": gait["mu_margin"], "gait.normal_force_min": gait["normal_force_min"],
                     "gait.normal_force_edge": gait["normal_force_edge"],
                     "gait.clearance_height": gait["clearance_height"], "actuators.use_max": act["use_max"]}
    assert gait["mu_margin"] < 1 and gait["normal_force_min"] > 0 and gait["clearance_height"] > 0
    assert got["friction_use"] <= gait["mu_margin"] + 1e-3
    assert got["normal_force_min"] >= gait["normal_force_min"] - 1e-3
    assert got["clearance_above_profile_min"] >= -1e-3 * prob["design"]["l0"]
    assert got["actuator_use"] <= act["use_max"] + 1e-9
    if name == "quadruped_earth_bound_robust":
        nominal = solved("quadruped_earth_bound_fixed")[0].summary
        assert nominal["margins"]["achieved"]["friction_use"] > gait["mu_margin"] + 0.1
        assert outcome.summary["costs"]["seed"] >= nominal["costs"]["seed"]


def test_passive_bound_is_found_at_zero_cost_and_conserves_energy(solved):
    """Massless legs, c = 0: the J1 optimum needs no torque; T + V is the same at every mesh
    point of the whole stride (no damper, no torque, no impact loss with massless legs)."""
    outcome, out = solved("quadruped_passive_bound")
    s = outcome.summary
    assert s["success"], s["reason"]
    assert s["costs"]["J1"] < 1e-10 and s["mean_abs_torque"] < 1e-5
    assert s["hildebrand"]["gait"] == "bound"
    rec = load_result(out)
    assert rec.parameters["c"] == 0.0 and rec.parameters["m_l"] == 0.0
    model = rec.virtual_leg_model()
    energies = []
    for ph in rec.phases:
        energy = model.phase(ph.name).energy
        for x in ph.X.T:
            e = energy(x=x, p=ph.p)
            energies.append(float(e["kinetic"]) + float(e["potential_gravity"]) + float(e["potential_spring"]))
    energies = np.array(energies)
    assert np.ptp(energies) < 1e-6 * energies.mean()
    # a stride that really moves: both legs touch down, the body advances one stride length
    assert rec.stride_length > 0.1 and set(rec.touchdown_angles) == {"rear", "front"}


def test_itokawa_hop_takes_off_below_the_escape_velocity(solved):
    outcome, out = solved("quadruped_itokawa_hop")
    rec = load_result(out)
    assert rec.parameters["g"] == pytest.approx(9.81e-5)
    model = rec.virtual_leg_model()
    for ph in rec.phases:
        if ph.stance_legs:
            continue
        v = np.array(model.phase(ph.name).outputs(x=ph.X[:, 0], xdot=np.zeros(len(ph.state_names)),
                                                  u=np.zeros(2), p=ph.p)["com_velocity"]).ravel()
        assert np.linalg.norm(v) <= 0.2 * (1 + 1e-6)
    assert outcome.summary["environment"]["escape_limit"] is True


def test_slope_and_gravity_enter_the_model(solved):
    _, out = solved("quadruped_slope10_bound")
    rec = load_result(out)
    assert rec.parameters["phi"] == pytest.approx(np.radians(10.0))
    assert rec.speed == pytest.approx(1.0, abs=1e-8)
    _, out = solved("quadruped_moon_bound")
    assert load_result(out).parameters["g"] == pytest.approx(0.163 * 9.81)


@pytest.mark.parametrize("name, gait", [
    ("quadruped_earth_bound_fixed", "bound"),
    ("quadruped_moon_bound", "bound"),
    ("quadruped_moon_pronk", "pronk"),
    ("quadruped_coronal_pace", "pace"),
])
def test_hildebrand_class_of_each_gait(solved, name, gait):
    outcome, _ = solved(name)
    h = outcome.summary["hildebrand"]
    assert h["gait"] == gait, h
    for v in h["duty_factor"].values():
        assert 0.0 < v < 1.0


def test_trajectory_columns_are_the_model_coordinates(solved):
    outcome, out = solved("quadruped_earth_bound_fixed")
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    for col in ("t", "phase", "x", "y", "theta", "x_dot", "gamma_rear", "gamma_front", "tau_rear", "tau_front",
                "leg_force_rear", "leg_force_front", "grf_rear_y", "contact_front"):
        assert col in header
    assert header[:2] == ["t", "phase"]
    assert {c["name"] for c in outcome.summary["trajectory_columns"]} == set(header)
    t = np.array([float(r[0]) for r in rows[1:]])
    # non-decreasing; a time repeats only at a phase change (the event's pre and post samples)
    phases = [r[1] for r in rows[1:]]
    dt = np.diff(t)
    assert np.all(dt >= 0) and all(phases[i] != phases[i + 1] for i in np.flatnonzero(dt == 0))
    assert t[-1] == pytest.approx(outcome.summary["gait"]["stride_time"])
    for png in ("stride_snapshots.png", "com_and_body_angle.png", "leg_forces.png", "footfall.png"):
        assert (out / png).stat().st_size > 1000
    _, out_c = solved("quadruped_coronal_pace")
    with open(out_c / "trajectory.csv") as fh:
        header_c = next(csv.reader(fh))
    for col in ("z", "y", "psi", "delta_left", "delta_right", "tau_left", "leg_force_right", "grf_left_z"):
        assert col in header_c


def test_solution_json_round_trip(solved):
    """load_result reproduces the stride: per-phase grids, states and torques, the design,
    the durations summing to the stride time, and the phase-to-phase maps of the model."""
    outcome, out = solved("quadruped_moon_bound")
    rec = load_result(out)
    s = outcome.summary
    assert rec.sequence == s["gait"]["sequence"] == ["rear_stance", "flight", "front_stance", "flight"]
    assert rec.durations.sum() == pytest.approx(rec.stride_time)
    assert rec.design["l0"] == pytest.approx(s["design"]["l0"])
    model = rec.virtual_leg_model()
    n = len(rec.phases)
    for j, ph in enumerate(rec.phases):
        N = ph.U.shape[1]
        assert ph.X.shape == (len(ph.state_names), N + 1) and ph.mesh_times[-1] == pytest.approx(ph.duration)
        np.testing.assert_array_equal(ph.torque(0.5 * (ph.mesh_times[0] + ph.mesh_times[1])), ph.U[:, 0])
        nxt = rec.phases[(j + 1) % n]
        post = model.transition(ph.name, nxt.name).map(x=ph.X[:, -1], p=ph.p)
        x_post = np.array(post["x_post"]).ravel()
        if j == n - 1:
            x_post[0] -= rec.stride_length
        np.testing.assert_allclose(x_post, nxt.X[:, 0], atol=1e-7)
    assert rec.initial_state["phase"] == "rear_stance"
    np.testing.assert_array_equal(rec.initial_state["x"], rec.phases[0].X[:, 0])
    assert rec.model_parameters().g == pytest.approx(rec.parameters["g"])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["quadruped_earth_design", "quadruped_mars_design"])
def test_design_optimum_within_seed_bounds(solved, name):
    """Seed eq. (24): 100 <= k <= 20000, 0.20 <= l0 <= 0.40, 0.20 <= d <= 0.30,
    0.1 <= speed <= 5, l0 + 0.01 <= apex <= l0 + 0.10; Table 3 robot."""
    outcome, _ = solved(name)
    s = outcome.summary
    d = s["design"]
    assert 100 - 1e-3 <= d["k"] <= 20000 + 1e-3
    assert 0.20 - 1e-7 <= d["l0"] <= 0.40 + 1e-7 and 0.20 - 1e-7 <= d["d"] <= 0.30 + 1e-7
    assert 0.1 - 1e-7 <= s["gait"]["speed"] <= 5.0 + 1e-7
    assert d["l0"] + 0.01 - 1e-6 <= s["gait"]["apex_height"] <= d["l0"] + 0.10 + 1e-6
    p = s["model_parameters"]
    assert (p["m"], p["m_l"], p["c"], p["I"]) == (9.0, 0.62, 10.0, 0.56)


def test_soil_enters_as_series_stiffness_and_damping(tmp_path):
    """environment.soil = "seed_demo" (K = 30000, B = 22500, n = 1.5): linearised under half
    the weight, x_s = (F / K)^(1/n), k_g = n K x_s^(n-1), c_g = B x_s^n; the dynamics use
    k k_g / (k + k_g) and c c_g / (c + c_g) (spec contact.md)."""
    from spacegaits_ocp.solve.backends.quadruped import quadruped_setup
    from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP

    text = (ROOT / "problems" / "quadruped_moon_bound.toml").read_text().replace(
        'body = "moon"', 'body = "moon"\nsoil = "seed_demo"')
    path = tmp_path / "soil.toml"
    path.write_text(text)
    setup = quadruped_setup(problem_file.load(path))
    m_t = 9.0 + 2 * 0.62
    F = 0.5 * m_t * 0.163 * 9.81
    xs = (F / 30000.0) ** (1 / 1.5)
    kg, cg = 1.5 * 30000.0 * xs**0.5, 22500.0 * xs**1.5
    assert setup.soil["k_ground"] == pytest.approx(kg, rel=1e-12)
    assert setup.soil["c_ground"] == pytest.approx(cg, rel=1e-12)
    ocp = QuadrupedGaitOCP(setup.settings, setup.params)
    p0 = ocp.ocp.values(ocp.guess())[0].p
    assert p0[ocp.names.index("k")] == pytest.approx(4200.0 * kg / (4200.0 + kg), rel=1e-12)
    assert p0[ocp.names.index("c")] == pytest.approx(10.0 * cg / (10.0 + cg), rel=1e-12)
