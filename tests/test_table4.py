"""``spacegaits table4``: Table 4 and the list of solved gaits from result directories (synthetic
summaries and trajectories here: the tables, not the solves, are under test)."""

import csv
import json

from spacegaits_ocp import cli
from spacegaits_ocp.experiments import table4


def _result(root, name, body, k, speed):
    """A quadruped result directory with the keys and columns the tables read."""
    d = root / name
    d.mkdir(parents=True)
    summary = {
        "problem": name, "model": "quadruped_sagittal", "cost": "seed", "success": True,
        "environment": {"body": body, "slope_deg": 0.0},
        "costs": {"seed": 1.25, "J1": 2.0, "J2": 0.3, "J3": 0.31},
        "design": {"k": k, "l0": 0.27, "d": 0.2},
        "gait": {"sequence": ["rear_stance", "flight", "front_stance", "flight"], "speed": speed,
                 "apex_height": 0.33, "stride_time": 0.4},
        "hildebrand": {"mean_duty_factor": 0.3, "phase_relationship": 0.1, "label": "running bound"},
        "solver": {"iterations": 40, "wall_s": 3.5},
    }
    (d / "summary.json").write_text(json.dumps(summary))
    with open(d / "trajectory.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "phase", "com_y", "x_dot", "theta_dot"])
        w.writerows([[0.0, "rear_stance", 0.30, 0.7, 0.0], [0.1, "flight", 0.34, 0.81, 0.05],
                     [0.15, "flight", 0.36, 0.79, 0.02], [0.2, "flight", 0.35, 0.78, 0.01],
                     [0.3, "front_stance", 0.31, 0.75, 0.0], [0.35, "flight", 0.40, 0.9, 0.3]])


def test_table4_is_written_from_the_result_directories(tmp_path, capsys):
    _result(tmp_path, "quadruped_earth_design", "Earth", 5600.4, 0.8)
    _result(tmp_path, "quadruped_mars_design", "Mars", 6001.0, 0.95)
    _result(tmp_path, "quadruped_moon_bound", "Moon", 3000.0, 0.5)
    assert cli.main(["table4", "--results", str(tmp_path)]) == 0
    assert capsys.readouterr().out.split() == [str(tmp_path / n) for n in ("table4.md", "table4.csv", "gaits.md",
                                                                          "gaits.csv")]
    text = (tmp_path / "table4.md").read_text()
    assert f"Regenerate: `{table4.REGENERATE}`" in text and "spacegaits table4 --solve" in text
    assert "| k | N/m | 5631 | 5600 | 6000 | 6001 |" in text
    # the apex of the first flight phase (the highest com_y of its rows), not of a later one
    assert "| y_0 | m | 0.34 | 0.36 | 0.37 | 0.36 |" in text and "| xdot_0 | m/s | 0.79 | 0.79 |" in text
    gaits = (tmp_path / "gaits.md").read_text()
    assert gaits.count("\n| quadruped_") == 3 and "| quadruped_moon_bound | quadruped_sagittal | Moon |" in gaits


def test_table4_without_results_writes_empty_columns_and_bad_problems_exit_2(tmp_path, capsys):
    ok, files = table4.run(tmp_path / "none")
    assert ok == [] and "| k | N/m | 5631 | - | 6000 | - |" in files[0].read_text()
    assert cli.main(["table4", "--results", str(tmp_path), "--solve", "--problems", str(tmp_path / "missing")]) == 2
    assert "--problems" in capsys.readouterr().err


def test_the_shipped_quadruped_problems_are_the_ones_solved():
    names = [p.stem for p in table4.quadruped_problems()]
    assert set(table4.DESIGN_PROBLEMS.values()) <= set(names) and all(n.startswith("quadruped_") for n in names)
