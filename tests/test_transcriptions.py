"""``spacegaits transcriptions``: the free collocation vs HZD table (from a synthetic
transcriptions.json; the solves and simulations behind it are tested elsewhere)."""

import json

from spacegaits_ocp import cli
from spacegaits_ocp.experiments import transcriptions


def _sim(steps, eig):
    return {"steps": steps, "stopped_because": "completed" if steps == 65 else "fall", "max_eigenvalue": eig,
            "orbitally_stable": eig is not None and eig < 1, "fixed_point_found": eig is not None,
            "fixed_point_failure": "" if eig is not None else "Newton did not converge", "fit_error": 0.0}


def _row(cost, stiffness, free_J, hzd_J):
    hzd = {"cost_value": hzd_J, "k": 8700.0, "success": True, "delta_zero_sq": 0.92, "solve_time_s": 1.5,
           "command_time_s": 3.0, "starts": 6, "per_start_s": 0.25, "step_time": 1.0, "step_length": 0.9,
           "simulation": {**_sim(65, 0.92), "delta_zero_sq_simulated": 0.92}}
    free = {"cost_value": free_J, "k": 4470.0, "success": True, "solve_time_s": 8.7, "starts": 6, "step_time": 0.9,
            "step_length": 0.76, "simulation": _sim(3, None)}
    return {"cost": cost, "stiffness": stiffness, "free": free, "hzd": hzd}


def test_the_table_is_rewritten_from_transcriptions_json(tmp_path, capsys):
    rows = [_row("J1", "free", 0.43, 42.8), _row("J2", "zero", 0.08, 0.07)]
    transcriptions.write_tables(tmp_path, rows, 65)
    (tmp_path / "transcriptions.md").unlink()
    assert cli.main(["transcriptions", "--results", str(tmp_path), "--table-only"]) == 0
    text = (tmp_path / "transcriptions.md").read_text()
    assert f"Regenerate: `{transcriptions.REGENERATE}`" in text
    assert "| J1 | free | 0.43 | 4470 | 8.7 | - | 3 (fall); no periodic orbit: Newton did not converge | 42.8 |" in text
    # J2: the HZD optimum below the free one is reported as a local optimum of the multistart
    assert "J2, k zero: the HZD optimum (0.07) is below the shipped free optimum (0.08)" in text
    assert json.loads((tmp_path / "transcriptions.json").read_text())["steps"] == 65


def test_table_only_without_json_is_an_input_error(tmp_path, capsys):
    assert cli.main(["transcriptions", "--results", str(tmp_path), "--table-only"]) == 2
    assert "transcriptions.json" in capsys.readouterr().err
