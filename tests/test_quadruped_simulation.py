"""Hybrid forward simulation of solved quadruped gaits (issue 5 item 4).

Physics checks: energy conservation of the rigid-ground simulation in a passive case
(c = 0, tau = 0: constant between events, lost only at touchdown impacts), touchdown
time of a ballistic flight against its closed form, the per-stride energy balance of
the controlled run; the optimal Earth bound survives 65 strides with the optimiser's
duty factors; a Mars bound on regolith and the Earth bound on rock spikes run and report;
bad input to ``spacegaits simulate`` exits 2.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import itertools

import numpy as np
import pytest

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.quadruped_reference import reference_from_solve
from spacegaits_ocp.models.virtual_leg import PARAM_ROLES
from spacegaits_ocp.simulate.quadruped.files import write_simulation
from spacegaits_ocp.simulate.quadruped.hybrid import QuadrupedHybridSimulator
from spacegaits_ocp.simulate.quadruped.records import STOP_REASONS
from spacegaits_ocp.simulate.quadruped.run import simulate_gait, simulate_reference
from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings
from spacegaits_ocp.simulate.quadruped.state import HybridState
from spacegaits_ocp.terrain.files import load_terrain
from spacegaits_ocp.transcription.quadruped.nlp import solve_bound
from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings

ROOT = Path(__file__).resolve().parent.parent
TERRAINS = ROOT / "terrains"
_CACHE: dict = {}


def reference(body: str = "Earth"):
    """Reference of the fixed-design optimal bound on a body (solved once per session)."""
    if body not in _CACHE:
        res = solve_bound(QuadrupedGaitSettings(phases="bound", design="fixed", body=body))
        assert res.success, res.status
        _CACHE[body] = reference_from_solve(res)
    return _CACHE[body]


def earth_run():
    if "earth_run" not in _CACHE:
        _CACHE["earth_run"] = simulate_gait(reference("Earth"), SimulationSettings(strides=65))
    return _CACHE["earth_run"]


def _param(ref, role):
    return PARAM_ROLES.index(role)


# ----------------------------------------------------------------------------- passive physics


def test_passive_rigid_simulation_conserves_energy_between_impacts():
    """c = 0 and tau = 0: the total energy is constant on every continuous stretch (flight
    and stance, lift-off included: at zero force with c = 0 the leg is at l0), and drops
    at each touchdown by the plastic impact of the leg mass, never rises."""
    ref = reference("Earth")
    p = ref.params.copy()
    p[_param(ref, "damping")] = 0.0
    p[_param(ref, "friction")] = 10.0  # no slip: let the passive motion run on
    settings = SimulationSettings(strides=3, controller="passive", stride_feedback=False, return_map=False,
                                  rtol=1e-10, atol=1e-12)
    res = simulate_gait(ref, settings, params=p)
    assert res.stopped_because in STOP_REASONS
    e = res.samples["energy"]
    t = res.samples["t"]
    events = [ev for ev in res.events]
    assert len(events) >= 2, "the passive bound should at least lift off and land once"
    scale = float(np.mean(np.abs(e)))
    # split the record at the event times (each event time appears twice: pre and post)
    cuts = sorted({ev["t"] for ev in events})
    edges = [t[0]] + cuts + [t[-1]]
    checked = 0
    for a, b in itertools.pairwise(edges):
        sel = (t > a) & (t < b)
        if np.count_nonzero(sel) > 5:
            assert np.ptp(e[sel]) < 1e-8 * scale, (a, b, np.ptp(e[sel]))
            checked += 1
    assert checked >= 2
    for ev in events:
        i = np.flatnonzero(t == ev["t"])
        assert i.size >= 2
        jump = e[i[-1]] - e[i[0]]
        if ev["kind"] == "liftoff":
            assert abs(jump) < 1e-8 * scale
        else:
            assert jump <= 1e-10 * scale  # plastic impact: loses, never gains


def test_ballistic_flight_touchdown_time_is_closed_form():
    """Flight with every angular rate 0 and no torque: the whole robot translates rigidly
    (gravity gives no relative motion), so the lower foot lands at
    t = (vy + sqrt(vy^2 + 2 g h)) / g, h its initial height."""
    ref = reference("Earth")
    sim = QuadrupedHybridSimulator(ref, SimulationSettings(controller="passive", stride_feedback=False,
                                                           return_map=False, strides=1, rtol=1e-11, atol=1e-13))
    model = ref.model
    ph = model.phase("flight")
    names = list(ph.state_names)
    x = np.zeros(ph.nx)
    vals = {"x": 0.0, "y": 0.36, "theta": 0.05, "gamma_rear": -0.1, "gamma_front": 0.15,
            "x_dot": 0.8, "y_dot": 0.4}
    for k, v in vals.items():
        x[names.index(k)] = v
    p = ref.params.copy()
    g = float(p[_param(ref, "gravity")])
    st = HybridState(0.0, "flight", x, p, {"rear": ("air", -0.2), "front": ("air", -0.2)},
                     {"rear": True, "front": True}, {"rear": 0.0, "front": 0.0})
    sim.spots = {}
    out = sim.run(st, strides=1, record=False)
    l0, d = float(p[_param(ref, "rest_length_a")]), float(p[_param(ref, "half_distance")])
    hip_rear_y = 0.36 - d * math.sin(0.05)
    h = hip_rear_y - l0 * math.cos(-0.1)  # rear foot height (the lower one)
    h_front = 0.36 + d * math.sin(0.05) - float(p[_param(ref, "rest_length_b")]) * math.cos(0.15)
    assert h < h_front
    vy = 0.4
    t_star = (vy + math.sqrt(vy**2 + 2 * g * h)) / g
    first = out.events[0]
    assert first["kind"] == "touchdown" and first["leg"] == "rear"
    assert first["t"] == pytest.approx(t_star, abs=1e-9)


# ----------------------------------------------------------------------------- the Earth bound


def test_earth_bound_survives_65_strides_with_the_optimal_duty_factors():
    res = earth_run()
    assert res.stopped_because == "completed", res.stop_detail
    assert res.strides_completed == 65
    for foot, opt in res.optimal["duty_factor"].items():
        assert abs(res.simulated["duty_factor"][foot] - opt) < 0.02
    assert res.simulated["gait"] == res.optimal["gait"] == "bound"
    assert abs(res.simulated["phase_relationship"] - res.optimal["phase_relationship"]) < 0.02
    # the orbit is the optimal one: the drift stays at the collocation error level
    assert res.drift_max < 1e-3
    speed = reference("Earth").stride_length / reference("Earth").stride_time
    assert res.energy_per_stride["mean_speed"] == pytest.approx(speed, rel=1e-3)


def test_earth_bound_energy_balance_per_stride():
    """Per stride: E_end - E_start = actuator work + damper work - impact loss (rigid ground),
    to the integration tolerance; the damper and the impacts take energy, the hips give it."""
    res = earth_run()
    for s in res.strides:
        assert abs(s.energy_balance_error) < 1e-6 * s.actuator_abs_work
        assert s.damper_work < 0 and s.impact_loss > 0 and s.actuator_work > 0


def test_return_map_is_unstable_open_loop_and_stable_with_stride_feedback():
    """Feed-forward + flight PD alone: a multiplier above 1 (the stride diverges, as the
    open-loop run shows); the apex LQR stride feedback brings every multiplier of the
    numerically linearised closed-loop map below 1."""
    res = earth_run()
    fb = res.stride_feedback
    assert fb is not None
    assert fb.open_loop_moduli[0] > 1.0
    assert fb.closed_loop_moduli[0] < 1.0
    rm = res.return_map
    assert rm is not None and rm.stable
    assert rm.moduli[0] < 1.0
    assert rm.fixed_point_residual < 1e-4
    # the predicted closed-loop multipliers agree with the re-linearised ones
    assert rm.moduli[0] == pytest.approx(fb.closed_loop_moduli[0], abs=0.05)


def test_stride_feedback_recovers_from_a_perturbation():
    """A pitch-rate kick of 0.05 rad/s at the start: with the stride feedback the drift
    decays stride by stride (multiplier ~0.34) back to the collocation-error floor.  The
    optimal bound uses the whole friction cone (mu = 0.8 is reached), so any correction
    slips there; mu = 1.2 separates the stability question from that zero margin."""
    ref = reference("Earth")
    p = ref.params.copy()
    p[_param(ref, "friction")] = 1.2
    sim = QuadrupedHybridSimulator(ref, SimulationSettings(strides=25, return_map=False), params=p)
    sim.feedback = earth_run().stride_feedback
    st = sim.initial_state()
    st.x[list(ref.model.phase(st.phase).state_names).index("theta_dot")] += 0.05
    out = sim.run(st, strides=25, record=False)
    assert out.stop[0] == "completed", out.stop[1]
    drift = [s.drift["max_abs"] for s in out.strides]
    assert drift[0] > 1e-2
    assert drift[-1] < 1e-3 * drift[0]
    assert drift[-1] < 1e-4


def test_open_loop_run_drifts_away_as_the_multiplier_says():
    ref = reference("Earth")
    res = simulate_gait(ref, SimulationSettings(strides=12, stride_feedback=False, return_map=False, record=False))
    drift = [s.drift["max_abs"] for s in res.strides]
    assert len(drift) >= 6
    # growth by a factor of several per stride once above round-off
    grow = [b / a for a, b in itertools.pairwise(drift) if a > 1e-6]
    assert grow and np.median(grow) > 2.0


def test_simulation_files_are_written(tmp_path):
    res = earth_run()
    summary = write_simulation(res, reference("Earth"), tmp_path, plots=True)
    data = json.loads((tmp_path / "simulation.json").read_text())
    for key in ("strides_completed", "stopped_because", "duty_factor", "phase_relationship", "gait",
                "return_map_eigenvalues"):
        assert key in data
    assert data["strides_completed"] == 65
    assert set(data["duty_factor"]) == {"hind", "fore"}
    assert all(isinstance(m, float) and m >= 0 for m in data["return_map_eigenvalues"])
    header = (tmp_path / "simulation.csv").read_text().splitlines()[0].split(",")
    for col in ("t", "phase", "x", "y", "theta", "tau_rear", "leg_force_front", "contact_hind", "contact_fore"):
        assert col in header
    for name in ("sim_com_pitch.png", "sim_footfall.png", "sim_forces.png", "sim_drift.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert summary["success"] is True
    # the CSV classifies like the run did (spacegaits classify reads it)
    from spacegaits_ocp.analysis.hildebrand import classify, read_motion_csv

    t, contacts, y = read_motion_csv(tmp_path / "simulation.csv")
    again = classify(t, contacts, y)
    assert again.duty_factor["hind"] == pytest.approx(res.simulated["duty_factor"]["hind"], abs=1e-9)


# ----------------------------------------------------------------------------- terrains


def test_mars_bound_on_regolith_runs_and_reports():
    """The Mars-optimal bound (rigid ground, mu 0.8) on Martian regolith (shape deformation,
    mu 0.6): the feet sink into the soil, the soil force carries the leg's load (small foot
    mass), and the run ends with a named reason."""
    ref = reference("Mars")
    terrain = load_terrain(TERRAINS / "mars_regolith.toml")
    res = simulate_reference(ref, terrain, SimulationSettings(strides=5, return_map=False, stride_feedback=False))
    assert res.stopped_because in STOP_REASONS and res.stop_detail
    tab = res.samples
    depth = np.maximum(tab["soil_depth_rear"], tab["soil_depth_front"])
    assert 1e-4 < depth.max() < 0.05  # millimetres, not metres
    stance = tab["contact_hind"] == 1
    weight = (9.0 + 2 * 0.62) * 3.708
    # quasi-static foot: the soil force is the leg's normal load up to the foot's inertia
    assert np.median(np.abs(tab["soil_force_rear"][stance] - tab["grf_rear_y"][stance])) < 0.05 * weight
    # shape deformation leaves footprints: permanent sinkage, lambda_r grown by the memory law (eq. 19)
    assert res.footprints and all(0 < fp["surface_depth"] < 0.05 for fp in res.footprints)
    soil = terrain.grounds[terrain.ground_index[0]].soil
    for fp in res.footprints:
        assert fp["lambda_c"] == 1.0
        assert fp["lambda_r"] == pytest.approx(min(soil.lambda_r * soil.growth ** fp["impacts"], soil.lambda_max))
    if res.stopped_because == "slip":
        assert res.slip.mu == pytest.approx(0.6) and res.slip.force_ratio > 0.6 - 0.01 * weight
    assert any("gravity" in n or "soil" in n for n in res.notes)


def test_stiffening_soil_approaches_the_rigid_ground_stride():
    """The compliant-foot stance (foot mass on a Hunt-Crossley soil) tends to the model's
    pinned-foot stance as the soil stiffens: the body state after one stride differs from
    the rigid-ground one by less and less (roughly with the sinkage)."""
    from spacegaits_ocp.terrain.files import terrain_from_dict

    ref = reference("Earth")
    st = SimulationSettings(strides=1, return_map=False, stride_feedback=False)
    rigid = simulate_gait(ref, st).strides[0]
    diffs, depths = [], []
    for K in (1e8, 1e9):
        terrain = terrain_from_dict({"length": 5.0, "ground": "stiff", "grounds": {
            "stiff": {"law": "hunt-crossley", "K": K, "B": 100.0 * K, "mu": 0.8}}}, source="stiff")
        res = simulate_reference(ref, terrain, st)
        assert res.strides_completed == 1, res.stop_detail
        soft = res.strides[0]
        diffs.append(max(abs(soft.drift[k] - rigid.drift[k]) for k in rigid.drift if k != "max_abs"))
        depths.append(float(np.max(res.samples["soil_depth_rear"])))
        assert soft.soil_work < 0  # the soil's damping takes energy
        assert abs(soft.energy_balance_error) < 1e-3 * soft.actuator_abs_work
    assert depths[1] < depths[0] / 3
    assert diffs[1] < diffs[0] / 3 and diffs[1] < 1e-3


def test_bound_on_rock_spikes_runs_and_reports():
    ref = reference("Earth")
    terrain = load_terrain(TERRAINS / "rock_spikes.toml")
    res = simulate_reference(ref, terrain, SimulationSettings(strides=20, return_map=False),
                             feedback=earth_run().stride_feedback)
    assert res.stopped_because in STOP_REASONS and res.stop_detail
    assert res.strides_completed >= 1
    # the feet landed on uneven ground: not all touchdown heights are 0
    feet_y = res.samples["foot_rear_y"][res.samples["contact_hind"] == 1]
    assert np.ptp(feet_y) > 1e-4


# ----------------------------------------------------------------------------- command line


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "spacegaits_ocp", *args], capture_output=True, text=True, check=False,
                          cwd=cwd, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})


def test_simulate_bad_input_exits_2(tmp_path):
    r = _cli("simulate", str(tmp_path / "missing"))
    assert r.returncode == 2 and "RESULT_DIR" in r.stderr
    (tmp_path / "empty").mkdir()
    r = _cli("simulate", str(tmp_path / "empty"))
    assert r.returncode == 2 and "summary.json" in r.stderr
    d = tmp_path / "quad"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps({"model": "quadruped_sagittal"}))
    bad = tmp_path / "bad.toml"
    bad.write_text('kind = "path"\nlenght = 3.0\n')
    r = _cli("simulate", str(d), "--terrain", str(bad))
    assert r.returncode == 2 and "lenght" in r.stderr and str(bad) in r.stderr
    r = _cli("simulate", str(d))  # no solution.json
    assert r.returncode == 2 and "solution.json" in r.stderr
    (d / "summary.json").write_text(json.dumps({"model": "tripod"}))
    r = _cli("simulate", str(d))
    assert r.returncode == 2 and "tripod" in r.stderr
    r = _cli("simulate", str(d), "--strides", "0")
    assert r.returncode == 2


@pytest.mark.slow
def test_simulate_command_on_a_solved_result(tmp_path):
    out = tmp_path / "res"
    r = _cli("solve", str(ROOT / "problems" / "quadruped_earth_bound_fixed.toml"), "--out", str(out), "--no-plots")
    assert r.returncode == 0, r.stderr
    r = _cli("simulate", str(out), "--strides", "65")
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads((out / "simulation" / "simulation.json").read_text())
    assert data["strides_completed"] == 65 and data["stopped_because"] == "completed"


def test_settings_validation():
    from spacegaits_ocp.errors import InputError

    with pytest.raises(InputError):
        SimulationSettings(strides=0).validate()
    with pytest.raises(InputError):
        SimulationSettings(controller="magic").validate()
    with pytest.raises(InputError):
        dataclasses.replace(SimulationSettings(), pd_frequency=-1.0).validate()


@pytest.mark.parametrize("key", ["friction_tolerance", "slip_tolerance"])
def test_a_negative_tolerance_is_named_in_the_error(key):
    """Bad settings name the key that is wrong and what is allowed."""
    with pytest.raises(InputError) as err:
        SimulationSettings(**{key: -0.1}).validate("simulate.toml")
    assert (err.value.key, err.value.value) == (key, -0.1) and ">= 0" in err.value.message()
