"""Bad input: exit code 2 and one clear message naming file, key, value and what is allowed."""

from pathlib import Path

import pytest

from spacegaits_ocp import cli
from spacegaits_ocp.problem import SCHEMA, from_dict, load, schema_markdown

PROBLEMS = sorted((Path(__file__).parent.parent / "problems").glob("*.toml"))
GOOD = (Path(__file__).parent.parent / "problems" / "biped_J1_kfree.toml").read_text()


def write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_solve(path, capsys, out):
    code = cli.main(["solve", str(path), "--out", str(out)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("text, key, value_text, allowed_text", [
    ("cost = \"J1\"\n[gait\nspeed_min = 1", "TOML syntax", "", "valid TOML"),
    ("cost = \"J1\"\nspeed = 0.8\n", "speed", "0.8", "top-level keys"),
    ("[robot]\nhip_mas = 15.0\n", "robot.hip_mas", "15.0", "keys of [robot]"),
    ("[robot]\nhip_mass = \"heavy\"\n", "robot.hip_mass", "'heavy'", "a number > 0 [kg]"),
    ("[robot]\nleg_mass = -4.0\n", "robot.leg_mass", "-4.0", "a number >= 0 [kg]"),
    ("[gait]\nstep_time_min = 1.0\nstep_time_max = 0.5\n", "gait.step_time_min", "1.0", "reversed bounds"),
    ("[gait]\nspeed_min = 0.8\nspeed_max = 0.8\n", "gait.speed_min", "0.8", "empty window"),
    ("cost = \"J4\"\n", "cost", "'J4'", "one of 'J1', 'J2', 'J3'"),
    ("model = \"hexapod\"\n", "model", "'hexapod'", "one of 'biped'"),
    ("[transcription]\ndegree = 7\n", "transcription.degree", "7", "an integer >= 1 and <= 5"),
    ("[transcription]\nscheme = \"gauss\"\n", "transcription.scheme", "'gauss'", "one of 'radau', 'legendre'"),
    ("[stiffness]\nmin = 5000.0\nmax = 100.0\nvalue = 200.0\n", "stiffness.min", "5000.0", "reversed bounds"),
    ("[solver]\nstarts = true\n", "solver.starts", "True", "an integer"),
    ("[wheels]\ncount = 4\n", "[wheels]", "'table'", "tables [robot]"),
])
def test_bad_problem_file_exits_2_with_a_clear_message(tmp_path, capsys, text, key, value_text, allowed_text):
    path = write(tmp_path, text)
    out = tmp_path / "out"
    code, err = run_solve(path, capsys, out)
    assert code == 2
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1, err
    msg = lines[0]
    assert str(path) in msg and key in msg and allowed_text in msg and value_text in msg, msg
    assert "Traceback" not in err
    assert not out.exists(), "nothing is written on bad input"


def test_missing_file_exits_2(tmp_path, capsys):
    code, err = run_solve(tmp_path / "nope.toml", capsys, tmp_path / "out")
    assert code == 2 and "nope.toml" in err and "an existing TOML problem file" in err


def test_bad_command_line_option_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["solve", "problems/biped_J1_kfree.toml", "--starts", "0"])
    assert exc.value.code == 2
    assert "--starts" in capsys.readouterr().err


def test_compare_rejects_unknown_costs(capsys):
    code = cli.main(["compare", "problems/biped_J1_kfree.toml", "--costs", "J1,J9"])
    assert code == 2
    assert "--costs" in capsys.readouterr().err


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_shipped_problem_files_are_valid(path):
    prob = load(path)
    assert prob.name == path.stem
    # Every key written in a shipped file is one of the schema's.
    assert prob["robot"]["hip_mass"] == 15.0


def test_defaults_and_changes_validate():
    prob = from_dict({})
    assert prob.cost == "J1" and prob["gait"]["speed_min"] == 0.80
    changed = prob.with_changes({"cost": "J2", "stiffness.mode": "fixed"})
    assert changed.cost == "J2" and changed["stiffness"]["mode"] == "fixed"
    with pytest.raises(Exception):
        prob.with_changes({"robot.gravity": -1.0})


def test_schema_table_documents_every_key():
    md = schema_markdown()
    for table, keys in SCHEMA.items():
        for key in keys:
            assert f"`{table + '.' if table else ''}{key}`" in md
