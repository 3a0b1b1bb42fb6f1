"""The 3D quadruped as a problem file: its schema, bad input (exit 2, one line naming file, key,
value and what is allowed) and the transcription's settings and parameters made from a file."""

from pathlib import Path

import pytest
from test_problem_file import assert_one_line_error, run_solve, write

from spacegaits_ocp.models.quadruped_3d import Quadruped3DParameters
from spacegaits_ocp.problem import QUADRUPED_SCHEMAS, QUADRUPED_SEQUENCES, from_dict, load, schema_markdown
from spacegaits_ocp.solve.backends.quadruped import quadruped_setup
from spacegaits_ocp.transcription.quadruped.settings import SEQUENCES_3D

ROOT = Path(__file__).parent.parent
SHIPPED_3D = sorted((ROOT / "problems").glob("quadruped3d_*.toml"))
MODEL = 'model = "quadruped_3d"\n'


def test_the_schema_names_every_3d_sequence_and_documents_every_key():
    assert set(QUADRUPED_SEQUENCES["quadruped_3d"]) == set(SEQUENCES_3D)
    schema = QUADRUPED_SCHEMAS["quadruped_3d"]
    md = schema_markdown("quadruped_3d")
    for table, keys in schema.items():
        for key in keys:
            assert f"`{table + '.' if table else ''}{key}`" in md


def test_defaults_are_the_3d_model_defaults():
    """Each default of [robot] and [design] is the field of Quadruped3DParameters it sets (a leg is
    half a planar VLeg), so a file that says nothing solves the model the transcription's tests do."""
    setup = quadruped_setup(from_dict({"model": "quadruped_3d"}))
    ref = Quadruped3DParameters()
    for name in ("m", "I_roll", "I_pitch", "I_yaw", "m_l", "I_l", "l_l", "k", "c", "l0", "d", "w", "mu", "g"):
        assert getattr(setup.params, name) == pytest.approx(getattr(ref, name)), name
    assert setup.settings.model == "3d" and setup.settings.design == "fixed" and setup.settings.cost == "J1"
    assert setup.settings.phases == "bound" and setup.settings.torque_max == 15.0


def test_file_values_reach_the_parameters_and_settings():
    prob = from_dict({"model": "quadruped_3d", "robot": {"roll_inertia": 0.07, "half_width": 0.1, "leg_mass": 0.2},
                      "design": {"k_mode": "free", "k": 3000.0}, "environment": {"body": "Moon", "slope": 5.0},
                      "gait": {"sequence": ["LH_RF", "flight", "LF_RH", "flight"], "symmetric": True},
                      "transcription": {"intervals": 3, "flight_intervals": 2}})
    setup = quadruped_setup(prob)
    p, s = setup.params, setup.settings
    assert (p.I_roll, p.w, p.m_l) == (0.07, 0.1, 0.2)
    assert p.phi == pytest.approx(0.0872664626) and p.g == pytest.approx(1.59903)
    assert s.phases == ("LH_RF", "flight", "LF_RH", "flight") and s.symmetric
    assert s.design == "free" and s.fixed_design == ("l0", "d") and s.design_start[0] == 3000.0
    assert s.intervals["flight"] == 2 and s.intervals["LH_RF"] == 3


@pytest.mark.parametrize("text, key, value_text, allowed_text", [
    (MODEL + "[gait]\nsequence = \"canter\"\n", "gait.sequence", "'canter'",
     "one of 'walk', 'trot', 'pace', 'bound', 'half_bound', 'pronk', 'transverse_gallop', 'rotary_gallop'"),
    (MODEL + "[gait]\nsequence = [\"LH_RF\", \"flight\", \"XX\", \"flight\"]\n", "gait.sequence", "XX",
     "flight"),
    (MODEL + "[gait]\nsequence = [\"LH_RF\", \"LF_RH\"]\n", "gait.sequence", "LF_RH",
     "consecutive phases with a transition between them"),
    (MODEL + "[gait]\nsequence = \"rotary_gallop\"\nsymmetric = true\n", "gait.symmetric", "LH",
     "a sequence whose second half is its first with the legs swapped (left-right, fore-aft, diagonal)"),
    (MODEL + "[robot]\nbody_inertia = 0.5\n", "robot.body_inertia", "0.5", "keys of [robot]: body_mass, roll_inertia"),
    (MODEL + "[robot]\nhalf_width = 0.0\n", "robot.half_width", "0.0", "a number > 0 [m]"),
    (MODEL + "[robot]\nyaw_inertia = \"big\"\n", "robot.yaw_inertia", "'big'", "a number > 0 [kg m^2]"),
    (MODEL + "cost = \"J5\"\n", "cost", "'J5'", "one of 'seed', 'J1', 'J2', 'J3'"),
    (MODEL + "[design]\nk_mode = \"free\"\nk = 20000.0\n", "design.k", "20000.0", "within [design.k_min"),
    (MODEL + "[gait]\nspeed = 9.0\n", "gait.speed", "9.0", "within [gait.speed_min, gait.speed_max]"),
    (MODEL + "[actuators]\ntorque_max = -1.0\n", "actuators.torque_max", "-1.0", "a number > 0 [N m]"),
    (MODEL + "[wheels]\ncount = 4\n", "[wheels]", "'table'", "tables of a quadruped_3d file"),
])
def test_bad_3d_file_exits_2_with_a_clear_message(tmp_path, capsys, text, key, value_text, allowed_text):
    path = write(tmp_path, text)
    out = tmp_path / "out"
    assert_one_line_error(*run_solve(path, capsys, out), path, key, value_text, allowed_text, out)


@pytest.mark.parametrize("path", SHIPPED_3D, ids=[p.stem for p in SHIPPED_3D])
def test_shipped_3d_files_are_valid(path):
    prob = load(path)
    setup = quadruped_setup(prob)
    assert prob.name == path.stem and prob.model == "quadruped_3d" and setup.settings.model == "3d"
    assert prob.cost == "J1"
    assert setup.params.k == prob["design"]["k"] and setup.params.w == prob["robot"]["half_width"]


def test_every_body_and_gait_is_shipped():
    assert {p.stem for p in SHIPPED_3D} >= {f"quadruped3d_{b}_{g}" for b in ("earth", "moon") for g in ("bound", "pronk")}
