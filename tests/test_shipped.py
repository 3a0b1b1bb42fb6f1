"""Shipped problems and terrains as package data: found by name from any directory, copied by
``spacegaits init``, and in the wheel."""

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest

from spacegaits_ocp import cli, shipped
from spacegaits_ocp.commands import init as init_cmd
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.problem import from_dict, load
from spacegaits_ocp.terrain.files import load_terrain

ROOT = Path(__file__).resolve().parent.parent
#: What the package ships (the repository's own list, so a file that goes missing is noticed).
PROBLEMS = ["biped_J1_k0", "biped_J1_kfree", "biped_J1_kfree_robust", "biped_J2_k0", "biped_J2_kfree", "biped_J3_k0", "biped_J3_kfree",
            "biped_hzd_J1_k0", "biped_hzd_J1_kfree", "biped_hzd_J2_k0", "biped_hzd_J2_kfree", "biped_hzd_J3_k0",
            "biped_hzd_J3_kfree", "biped_hzd_seed_J1_k0", "biped_hzd_seed_J1_kfree", "biped_hzd_seed_J2_k0",
            "biped_hzd_seed_J2_kfree", "biped_hzd_seed_J3_k0", "biped_hzd_seed_J3_kfree",
            "quadruped3d_earth_bound", "quadruped3d_earth_pronk", "quadruped3d_moon_bound", "quadruped3d_moon_pronk",
            "quadruped_coronal_pace",
            "quadruped_earth_bound_fixed", "quadruped_earth_bound_robust", "quadruped_earth_design",
            "quadruped_earth_seed_design", "quadruped_gait_map",
            "quadruped_itokawa_hop", "quadruped_mars_bound_robust", "quadruped_mars_design", "quadruped_mars_seed_design", "quadruped_moon_bound",
            "quadruped_moon_pronk", "quadruped_passive_bound", "quadruped_slope10_bound", "study_pose_J1_kfree",
            "study_pose_J2_kfree"]
TERRAINS = ["earth_soil", "flat_rigid", "mars_regolith", "rock_spikes"]


def _cli(*args, cwd):
    """``python -m spacegaits_ocp ARGS`` in ``cwd``, running this checkout's code."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "spacegaits_ocp", *args], capture_output=True, text=True,
                          check=False, cwd=cwd, env=env)


def _one_line_error(r) -> str:
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


# ----------------------------------------------------------------------------- the shipped files
def test_the_package_ships_every_problem_and_terrain():
    assert shipped.problem_names() == PROBLEMS
    assert shipped.terrain_names() == TERRAINS
    assert shipped.PROBLEM_DIR.parent == shipped.TERRAIN_DIR.parent == ROOT / "spacegaits_ocp" / "data"


def test_the_checkout_directories_are_the_package_data():
    # problems/ and terrains/ at the root are symlinks to the package data: one set of files
    assert (ROOT / "problems").resolve() == shipped.PROBLEM_DIR
    assert (ROOT / "terrains").resolve() == shipped.TERRAIN_DIR
    assert sorted(p.stem for p in (ROOT / "problems").glob("*.toml")) == PROBLEMS


@pytest.mark.parametrize("name", PROBLEMS)
def test_every_shipped_problem_loads_by_name_from_anywhere(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for arg in (name, f"{name}.toml", f"problems/{name}.toml", Path("problems") / f"{name}.toml"):
        assert shipped.resolve_problem(arg) == shipped.PROBLEM_DIR / f"{name}.toml"
    prob = load(shipped.resolve_problem(name))
    assert prob.name == name
    # init's copy of it is valid and renamed
    text = init_cmd.with_name(shipped.problem_path(name).read_text(), "my_gait")
    assert from_dict(tomllib.loads(text), default_name="my_gait").name == "my_gait"


def test_an_existing_file_is_used_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "biped_J1_kfree.toml").write_text('name = "mine"\n')
    assert shipped.resolve_problem("biped_J1_kfree.toml") == Path("biped_J1_kfree.toml")
    # a bare name is always the shipped one; a directory of that name does not shadow it
    (tmp_path / "biped_J1_k0").mkdir()
    assert shipped.resolve_problem("biped_J1_kfree") == shipped.PROBLEM_DIR / "biped_J1_kfree.toml"
    assert shipped.resolve_problem("biped_J1_k0") == shipped.PROBLEM_DIR / "biped_J1_k0.toml"
    # problem_path is the shipped file even when one of that name is here
    assert shipped.problem_path("biped_J1_kfree.toml") == shipped.PROBLEM_DIR / "biped_J1_kfree.toml"


@pytest.mark.parametrize("arg", ["nope", "nope.toml", "elsewhere/biped_J1_kfree.toml", "terrains/biped_J1_kfree.toml",
                                 "problems/rock_spikes.toml", ""])
def test_an_unknown_problem_lists_the_shipped_ones(arg, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as err:
        shipped.resolve_problem(arg)
    msg = err.value.message()
    assert repr(arg) in msg and "PROBLEM" in msg and "spacegaits list" in msg
    assert all(name in msg for name in PROBLEMS)


def test_terrains_resolve_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for arg in ("rock_spikes", "rock_spikes.toml", "terrains/rock_spikes.toml"):
        assert shipped.resolve_terrain(arg) == shipped.TERRAIN_DIR / "rock_spikes.toml"
    assert load_terrain(shipped.resolve_terrain("rock_spikes")).name == "rock_spikes"
    with pytest.raises(InputError) as err:
        shipped.resolve_terrain("biped_J1_kfree")
    assert "--terrain" in err.value.message() and all(t in err.value.message() for t in TERRAINS)


def test_with_name_keeps_comments_and_tables():
    text = '# head\nname = "old"   # the name\ncost = "J1"\n[robot]\nname = "not this"\n'
    assert init_cmd.with_name(text, "new") == '# head\nname = "new"   # the name\ncost = "J1"\n[robot]\nname = "not this"\n'
    assert init_cmd.with_name('cost = "J1"\n[t]\nname = "x"\n', "new") == 'cost = "J1"\n[t]\nname = "x"\n'


# ----------------------------------------------------------------------------- the commands, elsewhere
def test_list_prints_the_shipped_problems_from_any_directory(tmp_path):
    r = _cli("list", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert [ln.split()[0] for ln in r.stdout.splitlines()] == PROBLEMS


def test_list_terrains_and_a_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["list", "--terrains"]) == 0
    assert [ln.split()[0] for ln in capsys.readouterr().out.splitlines()] == TERRAINS
    (tmp_path / "mine").mkdir()
    shutil.copy(shipped.problem_path("quadruped_moon_bound"), tmp_path / "mine" / "a.toml")
    assert cli.main(["list", "--dir", "mine"]) == 0
    assert capsys.readouterr().out.startswith(str(Path("mine") / "a.toml"))
    assert cli.main(["list", "--dir", "missing"]) == 2
    assert "--dir" in capsys.readouterr().err


def test_init_copies_a_shipped_problem_and_refuses_to_overwrite(tmp_path, monkeypatch, capsys):
    r = _cli("init", "my_gait", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    copy = tmp_path / "my_gait.toml"
    assert "my_gait.toml" in r.stdout
    expected = init_cmd.with_name(shipped.problem_path(init_cmd.DEFAULT_FROM).read_text(), "my_gait")
    assert copy.read_text() == expected and tomllib.loads(expected)["name"] == "my_gait"
    copy.write_text(copy.read_text() + "# edited\n")
    monkeypatch.chdir(tmp_path)  # the second run in this process: one subprocess is enough
    assert cli.main(["init", "my_gait", "--from", "quadruped_moon_bound"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "my_gait.toml" in err and "--force" in err, err
    assert copy.read_text().endswith("# edited\n"), "not overwritten"


def test_init_from_and_force(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["init", "quadruped_moon_pronk"]) == 0  # NAME is shipped: a copy of it
    assert (tmp_path / "quadruped_moon_pronk.toml").read_text() == shipped.problem_path("quadruped_moon_pronk").read_text()
    (tmp_path / "hop.toml").write_text("old")
    assert cli.main(["init", "hop", "--from", "problems/quadruped_itokawa_hop.toml", "--force"]) == 0
    assert load(tmp_path / "hop.toml").name == "hop"
    assert load(tmp_path / "hop.toml")["robot"] == load(shipped.problem_path("quadruped_itokawa_hop"))["robot"]
    capsys.readouterr()
    for argv, key in ((["init", "x", "--from", "nope"], "--from"), (["init", "../x"], "NAME"),
                      (["init", "sub/x"], "NAME")):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert key in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hop.toml", "quadruped_moon_pronk.toml"]


def test_an_unknown_name_exits_2_naming_the_shipped_ones(tmp_path):
    msg = _one_line_error(_cli("solve", "biped_J9_kfree", cwd=tmp_path))
    assert "biped_J9_kfree" in msg and "biped_J1_kfree" in msg and "quadruped_moon_bound" in msg
    assert not (tmp_path / "results").exists()


def test_solve_sweep_and_compare_take_a_shipped_name(tmp_path, monkeypatch, capsys):
    """The commands resolve the name from another directory (the solve itself is replaced)."""
    monkeypatch.chdir(tmp_path)
    seen = []

    def fake_solve(prob, **kw):
        seen.append((prob.name, prob.path))
        return SimpleNamespace(success=True)

    import spacegaits_ocp.records
    import spacegaits_ocp.records.results
    import spacegaits_ocp.solve

    # both names: records.results binds solve when it is first imported (which must not be now,
    # or the fake would stay bound there for the tests that follow)
    monkeypatch.setattr(spacegaits_ocp.solve, "solve", fake_solve)
    monkeypatch.setattr(spacegaits_ocp.records.results, "solve", fake_solve)
    monkeypatch.setattr(spacegaits_ocp.records, "write_result", lambda result, out, plots: seen.append(out) or {})
    monkeypatch.setattr(spacegaits_ocp.records, "outcome_line", lambda result, summary, out: "solved (fake)")
    assert cli.main(["solve", "biped_J1_kfree"]) == 0
    assert seen == [("biped_J1_kfree", shipped.PROBLEM_DIR / "biped_J1_kfree.toml"), Path("results/biped_J1_kfree")]
    # sweep and compare load the shipped file, then refuse what follows (no solve)
    assert cli.main(["sweep", "biped_J3_kfree"]) == 2
    assert "--set" in capsys.readouterr().err
    assert cli.main(["compare", "quadruped_moon_bound.toml"]) == 2
    assert "'quadruped_sagittal'" in capsys.readouterr().err


def test_simulate_takes_a_shipped_terrain(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "summary.json").write_text(json.dumps({"model": "quadruped_sagittal"}))
    # rock_spikes resolves and loads; the run then stops at the result's missing solution.json
    assert cli.main(["simulate", "res", "--terrain", "rock_spikes"]) == 2
    assert "solution.json" in capsys.readouterr().err
    assert cli.main(["simulate", "res", "--terrain", "rock_spike"]) == 2
    err = capsys.readouterr().err
    assert "--terrain" in err and "rock_spikes" in err and "solution.json" not in err


# ----------------------------------------------------------------------------- the wheel
def test_the_wheel_contains_every_shipped_file(tmp_path):
    """``pip wheel`` of a copy of the package (the checkout is not written to); the wheel holds
    every shipped TOML file, and the package unpacked from it finds them."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "spacegaits_ocp", src / "spacegaits_ocp",
                    ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.egg-info"))
    dist = tmp_path / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(dist)],
                       capture_output=True, text=True, check=False, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("spacegaits_ocp-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        z.extractall(tmp_path / "site")
    for p in shipped.problem_files() + shipped.terrain_files():
        assert p.relative_to(ROOT).as_posix() in names
    assert len(shipped.problem_files()) == len(PROBLEMS) and len(shipped.terrain_files()) == len(TERRAINS)
    code = ("from spacegaits_ocp import shipped; print(shipped.resolve_problem('biped_J1_kfree')); "
            "print(len(shipped.problem_names()), len(shipped.terrain_names()))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False, cwd=tmp_path,
                       env={**os.environ, "PYTHONPATH": str(tmp_path / "site")})
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(tmp_path / "site" / "spacegaits_ocp" / "data" / "problems" / "biped_J1_kfree.toml"),
                                str(len(PROBLEMS)), str(len(TERRAINS))]
