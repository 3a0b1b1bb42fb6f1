"""Bad input: exit code 2 and one clear message naming file, key, value and what is allowed."""

from pathlib import Path

import numpy as np
import pytest

from spacegaits_ocp import cli
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.problem import SCHEMA, from_dict, load, schema_markdown

PROBLEMS = sorted((Path(__file__).parent.parent / "problems").glob("biped_*.toml"))
QUADRUPED_PROBLEMS = sorted((Path(__file__).parent.parent / "problems").glob("quadruped_*.toml"))
GOOD = (Path(__file__).parent.parent / "problems" / "biped_J1_kfree.toml").read_text()


def write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_solve(path, capsys, out):
    code = cli.main(["solve", str(path), "--out", str(out)])
    return code, capsys.readouterr().err

def assert_one_line_error(code, err, path, key, value_text, allowed_text, out):
    """Exit code 2, one line naming the file, key, value and what is allowed, nothing written."""
    assert code == 2, err
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1, err
    msg = lines[0]
    assert str(path) in msg and key in msg and allowed_text in msg and value_text in msg, msg
    assert "Traceback" not in err
    assert not out.exists(), "nothing is written on bad input"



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
    ("[design]\nk_min = 5000.0\nk_max = 100.0\nk = 200.0\n", "design.k_min", "5000.0", "reversed bounds"),
    ("[solver]\nstarts = true\n", "solver.starts", "True", "an integer"),
    ("[transcription]\nintervals = 10\npresolve = 10\n", "transcription.presolve", "10",
     "fewer than transcription.intervals = 10"),
    ("[wheels]\ncount = 4\n", "[wheels]", "'table'", "tables [robot]"),
    # keys of schema 1 name their new place
    ("[stiffness]\nmode = \"fixed\"\n", "[stiffness]", "'table'", "renamed: use the [design] table"),
    ("[robot]\ngravity = 1.62\n", "robot.gravity", "1.62", "renamed: use environment.gravity"),
    ("[environment]\nbody = \"Vulcan\"\n", "environment.body", "'Vulcan'", "one of Earth"),
    ("[environment]\nslope = 60.0\n", "environment.slope", "60.0", "<= 45 [deg]"),
    ("[design]\nk_mode = \"free\"\nk = 200.0\nk_min = 500.0\n", "design.k", "200.0", "within [design.k_min"),
    # margins
    ("[gait]\nmu_margin = 1.2\n", "gait.mu_margin", "1.2", "<= 1"),
    ("[gait]\nnormal_force_min = -0.1\n", "gait.normal_force_min", "-0.1", ">= 0"),
    ("[gait]\nclearance = false\nclearance_height = 0.02\n", "gait.clearance_height", "0.02",
     "0 when gait.clearance = false"),
    ("[actuators]\nuse_max = 0.0\n", "actuators.use_max", "0.0", "> 0"),
    ("[gait]\nclearance_height = 0.02\n[transcription]\nmethod = \"hzd\"\nintervals = 10\n",
     "gait.clearance_height", "0.02", "0 for method 'hzd'"),
])
def test_bad_problem_file_exits_2_with_a_clear_message(tmp_path, capsys, text, key, value_text, allowed_text):
    path = write(tmp_path, text)
    out = tmp_path / "out"
    assert_one_line_error(*run_solve(path, capsys, out), path, key, value_text, allowed_text, out)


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
    changed = prob.with_changes({"cost": "J2", "design.k_mode": "fixed"})
    assert changed.cost == "J2" and changed["design"]["k_mode"] == "fixed"
    with pytest.raises(InputError):
        prob.with_changes({"environment.gravity": -1.0})


def test_schema_table_documents_every_key():
    md = schema_markdown()
    for table, keys in SCHEMA.items():
        for key in keys:
            assert f"`{table + '.' if table else ''}{key}`" in md


# ----------------------------------------------------------------------------- quadruped files
QUAD = 'model = "quadruped_sagittal"\n'


@pytest.mark.parametrize("text, key, value_text, allowed_text", [
    (QUAD + "[robot]\nhip_mass = 15.0\n", "robot.hip_mass", "15.0", "keys of [robot]: body_mass"),
    (QUAD + "[robot]\nbody_mass = -9.0\n", "robot.body_mass", "-9.0", "a number > 0 [kg]"),
    (QUAD + "cost = \"J4\"\n", "cost", "'J4'", "one of 'seed', 'J1', 'J2', 'J3'"),
    (QUAD + "[gait]\nsequence = \"gallop\"\n", "gait.sequence", "'gallop'",
     "one of 'bound', 'bound_double', 'pronk', or a list of phase names"),
    (QUAD + "[gait]\nsequence = [\"rear_stance\", \"front_stance\"]\n", "gait.sequence", "front_stance",
     "consecutive phases with a transition between them"),
    (QUAD + "[gait]\nsequence = [\"rear_stance\", \"trot\"]\n", "gait.sequence", "trot", "phases among flight"),
    (QUAD + "[gait]\nspeed = \"fast\"\n", "gait.speed", "'fast'", 'a number > 0 [m/s] or "free"'),
    (QUAD + "[gait]\nspeed = 7.0\n", "gait.speed", "7.0", "within [gait.speed_min, gait.speed_max]"),
    (QUAD + "[gait]\napex_height = 0.9\n", "gait.apex_height", "0.9", "within l0 +"),
    (QUAD + "[design]\nk_min = 5000.0\nk_max = 100.0\n", "design.k_min", "5000.0", "reversed bounds"),
    (QUAD + "[design]\nk = 50.0\n", "design.k", "50.0", "within [design.k_min, design.k_max]"),
    (QUAD + "[environment]\nbody = \"Pluto\"\n", "environment.body", "'Pluto'", "one of Earth, Moon"),
    (QUAD + "[environment]\nslope = 60.0\n", "environment.slope", "60.0", "a number >= -45 and <= 45 [deg]"),
    (QUAD + "[environment]\nsoil = \"mud\"\n", "environment.soil", "'mud'", "one of 'rigid', 'seed_demo'"),
    (QUAD + "[wheels]\ncount = 4\n", "[wheels]", "'table'", "tables of a quadruped_sagittal file"),
    ('model = "quadruped_coronal"\n[gait]\nsequence = "bound"\n', "gait.sequence", "'bound'",
     "one of 'pace', 'pace_double', 'pronk'"),
    ('model = "quadruped_coronal"\n[gait]\nspeed = "free"\n', "gait.speed", "'free'", "a number > 0 [m/s]"),
])
def test_bad_quadruped_file_exits_2_with_a_clear_message(tmp_path, capsys, text, key, value_text, allowed_text):
    path = write(tmp_path, text)
    out = tmp_path / "out"
    assert_one_line_error(*run_solve(path, capsys, out), path, key, value_text, allowed_text, out)


@pytest.mark.parametrize("path", QUADRUPED_PROBLEMS, ids=[p.stem for p in QUADRUPED_PROBLEMS])
def test_shipped_quadruped_files_are_valid(path):
    from spacegaits_ocp.solve.backends.quadruped import quadruped_setup

    prob = load(path)
    assert prob.name == path.stem and prob.model.startswith("quadruped_")
    setup = quadruped_setup(prob)
    assert setup.params.m == prob["robot"]["body_mass"]


def test_quadruped_defaults_are_the_seeds():
    """Table 3 robot, eq. (24) bounds, eq. (25) start, free speed / apex read as None."""
    prob = from_dict({"model": "quadruped_sagittal", "gait": {"speed": "free", "apex_height": "free"}})
    r, d = prob["robot"], prob["design"]
    assert (r["body_mass"], r["leg_mass"], r["damping"], r["body_inertia"]) == (9.0, 0.62, 10.0, 0.56)
    assert (d["k_min"], d["k_max"], d["l0_min"], d["l0_max"], d["d_min"], d["d_max"]) == (
        100.0, 20000.0, 0.20, 0.40, 0.20, 0.30)
    assert (d["k"], d["l0"], d["d"]) == (6000.0, 0.25, 0.20)
    assert prob["gait"]["speed"] is None and prob["gait"]["apex_height"] is None
    assert prob.cost == "seed"


def test_quadruped_schema_tables_document_every_key():
    from spacegaits_ocp.problem import QUADRUPED_SCHEMAS

    for model, schema in QUADRUPED_SCHEMAS.items():
        md = schema_markdown(model)
        for table, keys in schema.items():
            for key in keys:
                assert f"`{table + '.' if table else ''}{key}`" in md
    assert schema_markdown() == schema_markdown("biped")


def test_quadruped_with_changes_keeps_free_values():
    prob = load(Path(__file__).parent.parent / "problems" / "quadruped_earth_design.toml")
    changed = prob.with_changes({"environment.body": "Mars", "design.k_mode": "fixed"}, name="mars_k_fixed")
    assert changed["gait"]["speed"] is None and changed["gait"]["apex_height"] is None
    assert changed["environment"]["body"] == "Mars" and changed.name == "mars_k_fixed"


def test_biped_gravity_and_slope_come_from_the_environment():
    from spacegaits_ocp.bodies import get_body
    from spacegaits_ocp.transcription.biped_common import robot_parameters

    moon = from_dict({"environment": {"body": "moon", "slope": 10.0}})
    par = robot_parameters(moon)
    assert par.gravity == get_body("Moon").g and par.slope == pytest.approx(np.radians(10.0))
    assert robot_parameters(from_dict({"environment": {"body": "Moon", "gravity": 2.0}})).gravity == 2.0
    assert robot_parameters(from_dict({})).gravity == 9.81 and robot_parameters(from_dict({})).slope == 0.0
