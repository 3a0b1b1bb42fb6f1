"""Parameter studies: parsing of --set, the case grid, bad input, and resuming."""

import csv
import json
import tomllib

import pytest
from conftest import PROBLEM_DIR

from spacegaits_ocp import cli
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.sweep import Setting, case_problem, cases, parse_setting, run_sweep
from spacegaits_ocp.problem import SCHEMA, from_dict, load

BASE = PROBLEM_DIR / "biped_J1_k0.toml"
#: A coarse, quick variant of the shipped problem (the sweep machinery is under test here,
#: not the gait: its checks may fail, which the rows must then say).
QUICK = {"transcription.intervals": 10, "transcription.degree": 3, "checks.max_refinements": 0,
         "solver.starts": 1}


def test_values_take_the_type_of_the_key():
    base = load(BASE)
    assert parse_setting("design.k=0,1500", base) == Setting("design.k", (0.0, 1500.0))
    assert parse_setting("transcription.intervals=10,20", base).values == (10, 20)
    assert parse_setting("gait.clearance=true,false", base).values == (True, False)
    assert parse_setting("cost=J1,J3", base).values == ("J1", "J3")
    rng = parse_setting("design.k=0:3000:4", base)
    assert rng.values == pytest.approx((0.0, 1000.0, 2000.0, 3000.0))
    assert parse_setting("transcription.intervals=10:40:4", base).values == (10, 20, 30, 40)


def test_the_digest_of_stored_cases_ignores_keys_at_their_default():
    """A key added to the schema later (at its default) must not invalidate stored cases; any
    changed value must."""
    raw = tomllib.loads(BASE.read_text())
    raw["transcription"].pop("presolve", None)
    bare = from_dict(raw, source="test")
    spelled = bare.with_changes({"transcription.presolve": SCHEMA["transcription"]["presolve"].default,
                                 "checks.dense_points": SCHEMA["checks"]["dense_points"].default},
                                name=bare.name)
    assert spelled.digest() == bare.digest()
    assert bare.with_changes({"transcription.presolve": 4}, name=bare.name).digest() != bare.digest()
    assert bare.with_changes({"design.k": 1.0}, name=bare.name).digest() != bare.digest()


def test_cases_are_the_product_with_the_last_setting_fastest():
    grid = cases([Setting("a.x", (1, 2)), Setting("b.y", ("p", "q", "r"))])
    assert [c.changes for c in grid] == [{"a.x": 1, "b.y": "p"}, {"a.x": 1, "b.y": "q"},
                                         {"a.x": 1, "b.y": "r"}, {"a.x": 2, "b.y": "p"},
                                         {"a.x": 2, "b.y": "q"}, {"a.x": 2, "b.y": "r"}]
    assert [c.index for c in grid] == list(range(6))
    assert len({c.name for c in grid}) == 6


@pytest.mark.parametrize("option, key, allowed", [
    ("stiffness.velue=1,2", "--set", "a key of the problem file"),
    ("design.k=soft", "--set design.k", "values of type float"),
    ("transcription.intervals=1.5", "--set transcription.intervals", "values of type int"),
    ("design.k=0:10", "--set design.k", "START:STOP:COUNT"),
    ("design.k", "--set", "KEY=V1,V2"),
    ("stiffness.value=1,2", "--set", "renamed: use design.k"),
])
def test_bad_settings_name_the_key(option, key, allowed):
    with pytest.raises(InputError) as err:
        parse_setting(option, load(BASE))
    assert err.value.key == key and allowed in err.value.message()


def test_out_of_range_values_are_rejected_before_any_solve(tmp_path, capsys):
    code = cli.main(["sweep", str(BASE), "--set", "robot.hip_mass=15,-1", "--out", str(tmp_path / "s")])
    assert code == 2
    err = capsys.readouterr().err
    assert "robot.hip_mass" in err and "-1" in err and "> 0" in err
    assert not (tmp_path / "s" / "sweep.csv").exists()


def test_unknown_executor_exits_2(tmp_path, capsys):
    code = cli.main(["sweep", str(BASE), "--set", "design.k=0", "--executor", "mpi",
                     "--out", str(tmp_path / "s")])
    assert code == 2 and "local, dask" in capsys.readouterr().err


def test_a_study_writes_every_case_and_resumes_without_solving_again(tmp_path):
    base = load(BASE).with_changes(QUICK)
    settings = [Setting("design.k", (0.0, 800.0))]
    out = tmp_path / "study"
    first = run_sweep(base, settings, out)
    assert len(first.rows) == 2 and first.reused == 0
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["design.k"]) for r in rows] == [0.0, 800.0]
    for r, case in zip(rows, cases(settings)):
        summary = json.loads((out / "cases" / case.name / "summary.json").read_text())
        # the row is the case's own solve: its k, its costs, its verdict
        assert float(r["design.k"]) == summary["design"]["k"] == case.changes["design.k"]
        assert float(r["J1"]) == pytest.approx(summary["costs"]["J1"], rel=1e-9)
        assert (r["success"] == "True") == summary["success"]
        assert r["status"] == summary["status"]
    second = run_sweep(base, settings, out)
    assert second.reused == 2
    assert [row["J1"] for row in second.rows] == [row["J1"] for row in first.rows]
    # a changed base problem is not mistaken for the finished one
    third = run_sweep(base.with_changes({"gait.speed_max": 0.84}), [Setting("design.k", (0.0,))], out)
    assert third.reused == 0


def test_case_problem_is_validated_and_named():
    base = load(BASE)
    (case,) = cases([Setting("design.k", (250.0,))])
    prob = case_problem(base, case)
    assert prob["design"]["k"] == 250.0 and prob.name.startswith("biped_J1_k0__case_000")


def test_the_dask_executor_gives_the_local_results(tmp_path):
    pytest.importorskip("distributed")
    base = load(BASE).with_changes(QUICK)
    settings = [Setting("design.k", (0.0, 800.0))]
    local = run_sweep(base, settings, tmp_path / "local")
    dask = run_sweep(base, settings, tmp_path / "dask", workers=2, executor="dask")
    assert [r["case"] for r in dask.rows] == [0, 1]
    for a, b in zip(local.rows, dask.rows):
        assert b["J1"] == pytest.approx(a["J1"], rel=1e-9) and b["status"] == a["status"]
