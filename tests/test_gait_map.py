"""The gait-selection map (spacegaits study gait_map): the grid, the ranking by J2 among the
successful cases, and a reduced map solved end to end (csv, md, png; failed and unsolved cases
kept)."""

import csv
import json

import pytest
from conftest import ROOT

from spacegaits_ocp import cli
from spacegaits_ocp.bodies import get_body
from spacegaits_ocp.experiments.studies import DEFAULT_RESULTS, PARTS, gait_map
from spacegaits_ocp.experiments.studies.gait_map import MapCase
from spacegaits_ocp.experiments.sweep import write_csv
from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import resolve_problem

#: A coarse mesh (seconds per case) with a re-integration tolerance it meets on the Moon.
COARSE = {"transcription.intervals": 4, "transcription.degree": 3, "checks.max_refinements": 0,
          "checks.state_tolerance": 1e-3}


def test_the_grid_is_every_walkable_body_below_its_escape_velocity():
    bodies = [b.name for b in gait_map.map_bodies()]
    assert bodies == ["Earth", "Moon", "Mars", "Titan", "Europa", "Itokawa", "Eros"]  # no Jupiter
    assert gait_map.body_speeds(get_body("Earth")) == (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
    assert gait_map.body_speeds(get_body("Eros")) == (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)  # 10.3 m/s
    assert gait_map.body_speeds(get_body("Itokawa")) == pytest.approx((0.05, 0.1, 0.15))  # 0.2 m/s
    total = sum(len(gait_map.body_speeds(b)) for b in gait_map.map_bodies()) * len(gait_map.SEQUENCES)
    assert total == 117
    assert gait_map.SEQUENCES == ("bound", "bound_double", "pronk")


def test_per_body_changes_scale_the_phase_durations_and_limit_take_off_on_asteroids():
    earth, moon, ito = (gait_map.body_changes(get_body(n)) for n in ("Earth", "Moon", "Itokawa"))
    assert earth == {"environment.body": "Earth", "gait.duration_max": 2.0, "gait.escape_limit": False}
    assert moon["gait.duration_max"] == pytest.approx(4.96) and not moon["gait.escape_limit"]
    assert ito["gait.duration_max"] == pytest.approx(633.0) and ito["gait.escape_limit"]
    assert gait_map.body_changes(get_body("Eros"))["gait.escape_limit"]
    base = load(resolve_problem(gait_map.GAIT_MAP_PROBLEM))
    assert base["search"]["method"] == "local" and base.values[""]["cost"] == "J2"
    assert base["design"]["k_mode"] == base["design"]["l0_mode"] == base["design"]["d_mode"] == "free"
    assert ito["gait.speed_min"] == 0.01 and "gait.speed_min" not in moon  # Itokawa's 0.05 m/s
    for b in gait_map.map_bodies():  # every case of the map is a valid problem
        for seq in gait_map.SEQUENCES:
            for v in gait_map.body_speeds(b):
                base.with_changes({**gait_map.body_changes(b), "gait.sequence": seq, "gait.speed": v})
    assert base["gait"]["speed_min"] == gait_map.BASE_SPEED_MIN


def test_ranking_is_by_J2_among_the_successful_cases_only():
    def case(speed, seq, ok, J2):
        return MapCase("Moon", speed, seq, ok, {"J2": J2, "success": ok})

    ranked = gait_map.rank_cases([case(1.0, "bound", True, 0.02), case(1.0, "pronk", False, 0.001),
                                  case(1.0, "bound_double", True, 0.01), case(2.0, "bound", False, 0.1),
                                  MapCase("Moon", 2.0, "pronk", False, {})])
    assert [c.rank for c in ranked] == [2, None, 1, None, None]
    win = gait_map.winners(ranked)
    assert win[("Moon", 1.0)].sequence == "bound_double"  # the failed pronk's lower J2 does not win
    assert win[("Moon", 2.0)] is None
    assert ranked[-1].reason == gait_map.NOT_SOLVED and not ranked[-1].solved


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow  # a study (a dozen solves of the map): run with -m slow
def test_a_reduced_map_is_solved_ranked_and_keeps_failed_and_unsolved_cases(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    kw = {"bodies": ["Moon"], "speeds": (0.5, 1.0), "sequences": ("bound", "pronk"), "changes": COARSE,
          "progress": None}
    cases = gait_map.run_gait_map(tmp_path, **kw)
    assert [(c.speed, c.sequence) for c in cases] == [(0.5, "bound"), (0.5, "pronk"), (1.0, "bound"), (1.0, "pronk")]
    rows = _read(tmp_path / "gait_map.csv")
    assert [(r["body"], float(r["speed"]), r["sequence"]) for r in rows] == \
        [("Moon", c.speed, c.sequence) for c in cases]
    assert (tmp_path / "gait_map.png").stat().st_size > 2_000
    # chains along speed: the second speed of each sequence from its predecessor
    sweep = _read(tmp_path / "gait_map_cases" / "moon" / "sweep.csv")
    assert {r["start"] for r in sweep if float(r["gait.speed"]) == 1.0} == {"continuation"}
    for speed in (0.5, 1.0):
        here = [c for c in cases if c.speed == speed]
        ok = sorted((c for c in here if c.success), key=lambda c: c.J2)
        assert [c.sequence for c in here if c.rank == 1] == ([ok[0].sequence] if ok else [])
        winner = [r for r in rows if float(r["speed"]) == speed and r["winner"] == "True"]
        assert [r["sequence"] for r in winner] == ([ok[0].sequence] if ok else [])
    runs = json.loads((tmp_path / "gait_map_cases" / "runs.json").read_text())
    assert len(runs) == 1 and runs[0]["solved"] == 4

    # a rerun reads every case back (no new run recorded)
    again = gait_map.run_gait_map(tmp_path, **kw)
    assert [c.J2 for c in again] == [c.J2 for c in cases]
    assert len(json.loads((tmp_path / "gait_map_cases" / "runs.json").read_text())) == 1

    # the best case at 1 m/s failed, the 0.5 m/s bound was never solved: both stay in the map
    stored = [dict(r) for r in sweep]
    at1 = [r for r in stored if float(r["gait.speed"]) == 1.0]
    best = min(at1, key=lambda r: float(r["J2"]))
    best.update(success="False", reason="failed checks: made up by the test")
    stored = [r for r in stored if not (float(r["gait.speed"]) == 0.5 and r["gait.sequence"] == "bound")]
    write_csv(stored, tmp_path / "gait_map_cases" / "moon" / "sweep.csv")
    edited = gait_map.run_gait_map(tmp_path, solve=False, **kw)
    rows = _read(tmp_path / "gait_map.csv")
    assert len(rows) == 4
    failed = next(r for r in rows if float(r["speed"]) == 1.0 and r["sequence"] == best["gait.sequence"])
    assert failed["success"] == "False" and failed["rank"] == "" and failed["winner"] == "False"
    assert failed["reason"] == "failed checks: made up by the test"
    other = next(c for c in edited if c.speed == 1.0 and c.sequence != best["gait.sequence"])
    assert (other.rank == 1) == other.success
    missing = next(r for r in rows if float(r["speed"]) == 0.5 and r["sequence"] == "bound")
    assert missing["status"] == missing["reason"] == gait_map.NOT_SOLVED
    text = (tmp_path / "gait_map.md").read_text()
    assert "`spacegaits study gait_map`" in text and "failed checks: made up by the test (1): Moon: " in text
    assert "1 not solved" in text and "- not solved (1): Moon 1" in text and "## Regeneration" in text


def test_the_study_command_writes_the_map_into_results_sweeps_by_default(tmp_path, monkeypatch):
    assert "gait_map" in PARTS and DEFAULT_RESULTS["gait_map"] == "results/sweeps"
    assert all(DEFAULT_RESULTS[p] == "results/biped" for p in ("fig2", "fig2_hzd", "gamma", "pose"))
    others = [p for p in PARTS if p not in ("fig2", "fig2_hzd", "gamma", "pose", "robustness")]
    assert all(DEFAULT_RESULTS[p] == "results/sweeps" for p in others) and DEFAULT_RESULTS["robustness"] == "results"
    monkeypatch.chdir(tmp_path)
    # nothing solved yet: every case "not solved", exit 1; no comparison.csv needed
    assert cli.main(["study", "gait_map", "--no-solve"]) == 1
    rows = _read(tmp_path / "results" / "sweeps" / "gait_map.csv")
    assert len(rows) == 117 and {r["status"] for r in rows} == {gait_map.NOT_SOLVED}
    assert (tmp_path / "results" / "sweeps" / "gait_map.png").is_file()
    assert not (tmp_path / "results" / "biped").exists()


def test_a_chain_with_rescue_solves_cold_only_where_the_start_from_the_predecessor_fails(monkeypatch):
    from types import SimpleNamespace

    import spacegaits_ocp.solve as solve_package
    from spacegaits_ocp.solve import continuation

    calls = []

    def result(name, ok, cost):
        return SimpleNamespace(success=ok, solution=SimpleNamespace(
            costs={"J2": cost}, solver=SimpleNamespace(iterations=1, start_index=0), name=name))

    def cold(prob, starts=None, **kw):
        calls.append(("cold", prob.name, starts))
        return result(prob.name, True, 2.0)

    def warm(prob, starts=0, warm=None, **kw):
        calls.append(("warm", prob.name, warm.name))
        return result(prob.name, prob.name != "b", 1.0)  # the start from a's optimum fails at b

    monkeypatch.setattr(solve_package, "solve", cold)
    monkeypatch.setattr(continuation, "local_solve", warm)
    probs = [SimpleNamespace(name=n, cost="J2") for n in "abc"]
    steps = continuation.problem_chain(probs, cold_first=1, cold_rest=0, rescue=True)
    assert calls == [("cold", "a", 1), ("warm", "b", "a"), ("cold", "b", 1), ("warm", "c", "b")]
    assert [s.source for s in steps] == ["cold 0", "cold 0", "continuation"]
    assert [s.result.success for s in steps] == [True, True, True]
    calls.clear()
    steps = continuation.problem_chain(probs, cold_first=1, cold_rest=0)  # without: b stays failed
    assert calls == [("cold", "a", 1), ("warm", "b", "a"), ("warm", "c", "b")]
    assert [s.result.success for s in steps] == [True, False, True]
