"""The seed's quadruped studies (``spacegaits study gravity`` ...): tables, trends, failed cases."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from spacegaits_ocp.experiments.studies import DEFAULT_RESULTS, PARTS, SWEEP_PARTS
from spacegaits_ocp.experiments.studies.common import read_rows
from spacegaits_ocp.experiments.studies.seed_sweeps import STUDIES, run_study, with_grid
from spacegaits_ocp.experiments.studies.seed_trends import TRENDS, context, measure, spearman, verdict

#: A reduced gravity study: Earth, three stiffnesses (a chain from the stiff end), coarse mesh.
GRID = {"environment.body": ("Earth",), "design.k": (8500.0, 7000.0, 5600.0)}
COARSE = {"transcription.intervals": 6}


def test_spearman_is_the_rank_correlation_with_ties():
    scipy_stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    x = rng.integers(0, 5, 12).astype(float)  # ties
    y = x * 0.5 + rng.normal(0, 1, 12)
    assert spearman(x, y) == pytest.approx(scipy_stats.spearmanr(x, y).statistic, abs=1e-12)
    assert spearman([1, 2, 3, 4], [10, 9, 2, 1]) == pytest.approx(-1.0)
    assert math.isnan(spearman([1, 2, 3], [5, 5, 5]))  # no change: undefined, so the trend does not hold
    assert verdict(math.nan, +1, [0.5, 0.5, 0.5]) == "does not hold"
    assert verdict(0.3, -1, [0.1, 0.2, 0.3]) == "does not hold"
    assert verdict(-0.5, -1, [0.3, 0.2, 0.25]) == "holds weakly"
    assert verdict(0.0, 0, [0.30, 0.32, 0.33]) == "holds" and verdict(0.0, 0, [0.30, 0.36]) == "does not hold"


def test_quadruped_parts_are_registered_with_their_results_directory():
    assert set(SWEEP_PARTS) <= set(PARTS)
    assert {DEFAULT_RESULTS[p] for p in SWEEP_PARTS} == {"results/sweeps"}
    assert DEFAULT_RESULTS["fig2"] == "results/biped"


@pytest.mark.slow  # a study (solves on several gravities): run with -m slow
def test_reduced_gravity_study_writes_tables_trends_and_keeps_unsolved_cases(tmp_path):
    rows = run_study("gravity", tmp_path, grid=GRID, changes=COARSE, progress=None)
    for ext in ("csv", "md", "png"):
        assert (tmp_path / f"gravity.{ext}").stat().st_size > 0
    assert (tmp_path / "gravity.png").read_bytes()[:4] == b"\x89PNG"
    assert [r["k"] for r in rows] == [5600.0, 7000.0, 8500.0] and all(r["success"] for r in rows)
    csv_rows = read_rows(tmp_path / "gravity.csv")
    assert [r["duty_factor"] for r in csv_rows] == pytest.approx([r["duty_factor"] for r in rows])
    # the k trend of trends.md is Spearman's rho of the table's own numbers
    direct = spearman([r["k"] for r in csv_rows], [r["duty_factor"] for r in csv_rows])
    trend = next(t for t in TRENDS if t.study == "gravity" and t.x == "k")
    assert measure(trend, csv_rows).rho == pytest.approx(direct)
    line = next(ln for ln in (tmp_path / "trends.md").read_text().splitlines() if ln.startswith(f"| {trend.statement}"))
    assert f"{direct:+.2f} (mean over body: Earth {direct:+.2f})" in line
    assert f"**{verdict(direct, trend.sign, [r['duty_factor'] for r in csv_rows])}**" in line
    # a grid value without a result stays in the tables as failed and out of the trend
    more = {**GRID, "design.k": (8500.0, 7000.0, 5600.0, 4200.0)}
    rows = run_study("gravity", tmp_path, grid=more, changes=COARSE, solve=False, progress=None)
    assert len(rows) == 4 and [r["success"] for r in rows] == [False, True, True, True]
    md = (tmp_path / "gravity.md").read_text()
    assert re.search(r"\| Earth \| 4200 \|.*\| FAILED \(not solved", md)
    assert "(3/4 converged)" in md
    assert measure(trend, read_rows(tmp_path / "gravity.csv")).n == 3


def test_a_failed_solve_is_a_failed_row(tmp_path):
    rows = run_study("gravity", tmp_path, grid={"environment.body": ("Earth",), "design.k": (4200.0,)},
                     changes={**COARSE, "solver.max_iter": 3}, progress=None)
    assert len(rows) == 1 and not rows[0]["success"] and rows[0]["reason"]
    assert "| Earth | 4200 |" in (tmp_path / "gravity.md").read_text()
    assert "FAILED (" in (tmp_path / "gravity.md").read_text()


def test_a_failed_phase_trend_says_that_the_phase_follows_the_duty_factor():
    trend = next(t for t in TRENDS if t.panel == "speed" and t.y == "phase_relationship")
    rows = [{"panel": "speed", "success": True, "speed": v, "duty_factor": 0.4 - 0.05 * v,
             "phase_relationship": 0.414 - 0.05 * v, "cost": 1.0 + v} for v in (0.6, 1.0, 1.4, 2.0)]
    m = measure(trend, rows)
    assert m.rho == pytest.approx(-1.0) and m.verdict == "does not hold"
    text = context(trend, rows)
    assert "4 of 4 strides" in text and "+1.4 to +1.4 points" in text and "1.6-1.6 at speed = 0.6" in text


def test_panel_changes_survive_a_reduced_grid():
    study = STUDIES["design_parameters"]
    mass = next(p for p in study.panels if p.name == "body_mass")
    assert mass.changes == {"solver.compile": "never"}
    reduced = with_grid(study, {"robot.body_mass": (8.0, 9.0)})
    mass = next(p for p in reduced.panels if p.name == "body_mass")
    assert mass.changes == {"solver.compile": "never"} and mass.settings[0].values == (8.0, 9.0)
