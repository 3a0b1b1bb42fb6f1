"""Parameter studies: parsing of --set, the case grid, bad input, resuming, chains, signals."""

import csv
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
from conftest import PROBLEM_DIR, ROOT

from spacegaits_ocp import cli
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.sweep import Setting, case_problem, cases, chains, parse_setting, run_sweep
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


#: Two chains of three cases along the stiffness (the cheap QUICK biped).
CHAINED = [Setting("robot.hip_mass", (15.0, 16.0)), Setting("design.k", (0.0, 400.0, 800.0))]


def _outcome(rows):
    return [(r["case"], r["start"], r["status"], r["iterations"], r["J1"]) for r in rows]


def test_cases_form_chains_along_the_chain_key():
    grid = [Setting("a.x", (1, 2)), Setting("b.y", ("p", "q", "r"))]
    assert [[c.index for c in g] for g in chains(grid)] == [[0, 1, 2], [3, 4, 5]]
    assert [[c.index for c in g] for g in chains(grid, "a.x")] == [[0, 3], [1, 4], [2, 5]]
    assert [[c.index for c in g] for g in chains(grid, cold=True)] == [[i] for i in range(6)]
    with pytest.raises(InputError) as err:
        chains(grid, "c.z")
    assert err.value.key == "--chain" and "a.x, b.y" in err.value.message()


def test_a_chained_sweep_does_not_depend_on_workers_or_on_a_resume(tmp_path):
    base = load(BASE).with_changes(QUICK)
    one = run_sweep(base, CHAINED, tmp_path / "one")
    # each chain's first case from its own start, the others from their predecessor alone
    assert [r["start"] for r in one.rows] == ["cold 0", "continuation", "continuation"] * 2
    two = run_sweep(base, CHAINED, tmp_path / "two", workers=2)
    assert _outcome(two.rows) == _outcome(one.rows)
    # interrupted after cases 0, 3 and 4: the resumed chains start from the stored predecessors
    names = [c.name for c in cases(CHAINED)]
    for i in (1, 2, 5):
        (tmp_path / "one" / "cases" / names[i] / "case.json").unlink()
    resumed = run_sweep(base, CHAINED, tmp_path / "one", workers=2)
    assert resumed.reused == 3
    assert _outcome(resumed.rows) == _outcome(one.rows)
    # a cold case is never read back from a chained one (nor the other way round), though the
    # first case of a chain is solved as the cold one is
    cold = run_sweep(base, [Setting("robot.hip_mass", (15.0,)), Setting("design.k", (0.0,))], tmp_path / "one",
                     cold=True)
    assert cold.reused == 0 and cold.rows[0]["start"] == "cold 0"
    assert cold.rows[0]["J1"] == one.rows[0]["J1"]


def test_a_case_that_raises_is_recorded_and_its_chain_goes_on(tmp_path, monkeypatch):
    from spacegaits_ocp.solve import continuation

    real = continuation.local_solve

    def crashing(prob, **options):
        if prob["design"]["k"] == 400.0:
            raise RuntimeError("solver crashed\nsecond line")
        return real(prob, **options)

    monkeypatch.setattr(continuation, "local_solve", crashing)
    base = load(BASE).with_changes(QUICK)
    settings = [Setting("design.k", (0.0, 400.0, 800.0))]
    first = run_sweep(base, settings, tmp_path / "s")
    with open(tmp_path / "s" / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == ["0", "1", "2"]
    assert rows[1]["status"] == "error" and rows[1]["reason"] == "RuntimeError: solver crashed"
    assert rows[1]["success"] == "False" and rows[0]["status"] == rows[2]["status"] == "Solve_Succeeded"
    assert rows[2]["start"] == "cold 0"  # no predecessor: solved as a chain's first case
    assert first.failed >= 1
    monkeypatch.undo()
    # the failed case is solved again, and the case after it, now from its predecessor
    second = run_sweep(base, settings, tmp_path / "s")
    assert second.reused == 1
    assert [r["start"] for r in second.rows] == ["cold 0", "continuation", "continuation"]


def _process_group(pgid: int) -> list[int]:
    """Live processes (not zombies) of process group ``pgid``, from /proc."""
    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        state, _, pgrp = stat.rpartition(")")[2].split()[:3]
        if int(pgrp) == pgid and state != "Z":
            pids.append(int(entry))
    return pids


#: SIGTERM studies: (base file, --set options, rows in sweep.csv before the signal, executor).
#: The slow one is issue 8's "done when": 4 bodies x 12 stiffnesses of a shipped bound, 48 cases.
SMALL = ["transcription.intervals=10", "transcription.degree=3", "checks.max_refinements=0", "solver.starts=1",
         "robot.hip_mass=15,16", "design.k=0,400,800"]
NEEDS_DASK = pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="needs the dask extra")
SIGTERM_STUDIES = {
    "biped": (BASE, SMALL, 1, "local"),
    # four chains on two dask workers: two are still pending when the signal comes (dask lets a
    # running chain end while its cluster closes; the pending ones are cancelled)
    "biped_dask": (BASE, SMALL[:4] + ["robot.hip_mass=15,16,17,18", SMALL[5]], 1, "dask"),
    "bound_48": (PROBLEM_DIR / "quadruped_earth_bound_fixed.toml",
                 ["environment.body=Earth,Moon,Mars,Titan", "design.k=2000:20000:12"], 12, "local"),
}


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="lists processes from /proc")
@pytest.mark.parametrize("study", [pytest.param("biped"), pytest.param("biped_dask", marks=NEEDS_DASK),
                                   pytest.param("bound_48", marks=pytest.mark.slow)])
def test_sigterm_stops_every_process_of_the_sweep_and_the_resume_loses_no_case(tmp_path, study):
    """SIGTERM mid-way: no process of the sweep's group (local workers; dask's cluster, nannies
    and workers, whose futures are cancelled) survives 5 s (local) or 15 s (dask: the cluster
    closes), exit 143, and a resumed run lists every case once."""
    base_file, options, rows_before, executor = SIGTERM_STUDIES[study]
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "spacegaits_ocp", "sweep", str(base_file), "--out", str(out), "--workers", "2",
           "--executor", executor]
    cmd += [a for o in options for a in ("--set", o)]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"}
    base = load(base_file)
    settings = [parse_setting(o, base) for o in options]
    n = len(cases(settings))

    def rows() -> int:
        try:
            with open(out / "sweep.csv") as fh:
                return len(list(csv.DictReader(fh)))
        except OSError:
            return 0

    def finished() -> int:
        """Case markers on disk: written by the workers themselves as each case ends, so the
        signal comes mid-way whatever the parent's polling (dask's parent can lag seconds)."""
        return len(list((out / "cases").glob("*/case.json")))

    sweep = subprocess.Popen(cmd, start_new_session=True, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        deadline = time.monotonic() + 60 * rows_before
        while finished() < rows_before and sweep.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        if executor == "local":
            assert len(_process_group(sweep.pid)) == 3  # the sweep and its two workers, solving
        else:
            assert len(_process_group(sweep.pid)) >= 3  # the sweep, the nannies and their workers
        sweep.send_signal(signal.SIGTERM)
        stopped = time.monotonic() + (5 if executor == "local" else 15)
        while _process_group(sweep.pid) and time.monotonic() < stopped:
            time.sleep(0.05)
        assert _process_group(sweep.pid) == []
    finally:
        if _process_group(sweep.pid):
            os.killpg(sweep.pid, signal.SIGKILL)
    _, err = sweep.communicate(timeout=10)
    assert sweep.returncode == 128 + signal.SIGTERM
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    at_stop = rows()
    lines = []
    resumed = run_sweep(base, settings, out, workers=2, progress=lines.append)
    assert at_stop <= resumed.reused and rows_before <= resumed.reused < n
    assert [r["case"] for r in resumed.rows] == list(range(n))
    # each case reported once: read back or solved
    assert sum("(earlier result)" in line for line in lines) == resumed.reused
    assert sorted(line.split()[1].rstrip(":") for line in lines) == sorted(c.name for c in cases(settings))
