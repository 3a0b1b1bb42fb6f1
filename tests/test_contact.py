"""Contact laws, soil memory, equivalent stiffness, the impact experiment and ``spacegaits contact``.

Physics is checked against closed forms (contact.md), conservation of energy and
finite differences.
"""

from __future__ import annotations

import csv
import itertools
import json
import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from spacegaits_ocp import cli
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.models.contact import (
    LAW_INPUTS,
    Soil,
    contact_law,
    equivalent_contact,
    final_depth_undamped,
    friction_cone,
    hunt_crossley,
    kelvin_voigt,
    linearise_ground,
    series,
    shape_deformation,
    shape_deformation_compression,
    shape_deformation_restitution,
)
from spacegaits_ocp.simulate.impact import (
    SEED_DROP,
    DropExperiment,
    simulate_impact,
    simulate_repeated_drops,
)

NO_GRAVITY_IN_CONTACT = DropExperiment(gravity_in_contact=False)


def hc_exit_velocity(K: float, B: float, v_in: float) -> float:
    """Root of (m/B)[(v_out - v_in) - (K/B) ln((K + B v_out)/(K + B v_in))] = 0 in (-K/B, 0)."""

    def f(v):
        return (v - v_in) - (K / B) * math.log((K + B * v) / (K + B * v_in))

    return brentq(f, -K / B * (1 - 1e-14), -1e-12 * v_in, xtol=1e-15, rtol=1e-15)


# --------------------------------------------------------------------------- laws
def test_kelvin_voigt_reports_pulling_force_and_clips_only_when_asked():
    args = dict(x=0.01, xdot=-10.0, K=1000.0, B=10.0)
    assert float(kelvin_voigt()(**args)["F"]) == pytest.approx(1000 * 0.01 - 10 * 10.0)  # -90 N
    assert float(kelvin_voigt(clip=True)(**args)["F"]) == 0.0
    # out of contact: no force
    assert float(kelvin_voigt()(x=-0.01, xdot=1.0, K=1000.0, B=10.0)["F"]) == 0.0
    # at the surface the law jumps to B xdot (seed: discontinuous at start and end of contact)
    assert float(kelvin_voigt()(x=0.0, xdot=2.0, K=1000.0, B=10.0)["F"]) == 20.0


def test_hunt_crossley_and_shape_deformation_values():
    x, v, K, B, n = 0.02, -0.3, 3.0e4, 2.0e3, 1.5
    hc = float(hunt_crossley()(x=x, xdot=v, K=K, B=B, n=n)["F"])
    assert hc == pytest.approx(K * x ** n + B * v * x ** n, rel=1e-14)
    x_m, lc, lr = 0.03, 1.0, 2.5
    r = float(shape_deformation_restitution()(x=x, xdot=v, x_m=x_m, K=K, B=B, n=n,
                                              lambda_c=lc, lambda_r=lr)["F"])
    assert r == pytest.approx(lr * K * x ** n + B * v * x ** n - K * x_m ** n * (lr - lc), rel=1e-14)
    both = shape_deformation()
    common = dict(x_m=x_m, K=K, B=B, n=n, lambda_c=lc, lambda_r=lr)
    assert float(both(x=x, xdot=v, **common)["F"]) == pytest.approx(r, rel=1e-14)
    assert float(both(x=x, xdot=-v, **common)["F"]) == pytest.approx(
        lc * K * x ** n - B * v * x ** n, rel=1e-14)
    # continuous at maximum compression, and Hunt-Crossley when lambda_r = lambda_c
    at_xm = dict(x=x_m, xdot=0.0, **common)
    assert float(shape_deformation_compression()(**at_xm)["F"]) == pytest.approx(
        float(shape_deformation_restitution()(**at_xm)["F"]), rel=1e-14)
    same = dict(common, lambda_c=1.0, lambda_r=1.0)
    assert float(both(x=x, xdot=v, **same)["F"]) == pytest.approx(hc, rel=1e-13)
    # an input a law uses but that was not given is NaN, never a silent default
    assert math.isnan(float(hunt_crossley()(x=x, xdot=v, K=K, B=B)["F"]))


@pytest.mark.parametrize("make", [kelvin_voigt, hunt_crossley, shape_deformation_compression,
                                  shape_deformation_restitution, shape_deformation])
@pytest.mark.parametrize("xdot", [0.7, -0.4])
def test_casadi_derivatives_match_central_differences(make, xdot):
    f = make()
    point = dict(x=0.012, xdot=xdot, x_m=0.02, K=3.0e4, B=2.0e3, n=1.5, lambda_c=1.2, lambda_r=2.0)
    x0 = np.array([point[k] for k in LAW_INPUTS])
    xs = ca.SX.sym("z", len(LAW_INPUTS))
    F = f(*[xs[i] for i in range(len(LAW_INPUTS))])
    grad = np.array(ca.Function("g", [xs], [ca.jacobian(F, xs)])(x0)).ravel()
    for i, name in enumerate(LAW_INPUTS):
        h = 1e-6 * max(abs(x0[i]), 1e-3)
        up, dn = x0.copy(), x0.copy()
        up[i] += h
        dn[i] -= h
        fd = (float(f(*up)) - float(f(*dn))) / (2 * h)
        assert grad[i] == pytest.approx(fd, rel=1e-6, abs=1e-6 * abs(float(f(*x0))) / x0[0]), name


def test_friction_cone():
    fc = friction_cone()
    out = fc(F_t=3.0, F_n=10.0, mu=0.5)
    assert float(out["upper"]) == pytest.approx(2.0) and float(out["lower"]) == pytest.approx(8.0)
    assert float(out["ratio"]) == pytest.approx(0.3)
    slipping = fc(F_t=-6.0, F_n=10.0, mu=0.5)
    assert float(slipping["lower"]) < 0 < float(slipping["upper"])


def test_unknown_law_is_input_error():
    with pytest.raises(InputError) as err:
        contact_law("coulomb")
    assert "hunt-crossley" in err.value.allowed


# --------------------------------------------------------------------------- soil
@pytest.mark.parametrize("kwargs, key", [
    (dict(K=-1.0, B=1.0), "K"), (dict(K=0.0, B=1.0), "K"), (dict(K=1.0, B=-1.0), "B"),
    (dict(K=1.0, B=1.0, n=0.0), "n"), (dict(K=1.0, B=1.0, lambda_c=2.0, lambda_r=1.0), "lambda_r"),
    (dict(K=1.0, B=1.0, mu=-0.1), "mu"), (dict(K=1.0, B=1.0, memory="eq99"), "memory"),
    (dict(K=1.0, B=1.0, memory="eq19", lambda_c=1.5, lambda_r=2.0), "lambda_c"),
    (dict(K=1.0, B=1.0, growth=0.9), "growth"), (dict(K=1.0, B=1.0, lambda_r=2.0, lambda_max=1.5),
                                                 "lambda_max"),
    (dict(K=float("nan"), B=1.0), "K"), (dict(K="stiff", B=1.0), "K"),
])
def test_soil_validation(kwargs, key):
    with pytest.raises(InputError) as err:
        Soil(**kwargs)
    assert err.value.key == key


def test_soil_from_mapping_names_file_and_key():
    with pytest.raises(InputError) as err:
        Soil.from_mapping({"K": 1.0, "B": 1.0, "stiffness": 3.0}, "terrain.toml", "soil.")
    assert (err.value.source, err.value.key) == ("terrain.toml", "soil.stiffness")
    with pytest.raises(InputError) as err:
        Soil.from_mapping({"K": 1.0, "B": 1.0, "n": -1.0}, "terrain.toml", "soil.")
    assert err.value.key == "soil.n"
    assert Soil.from_mapping({"K": 2.0, "B": 1.0}, "terrain.toml").K == 2.0


def test_memory_none_keeps_ratios_and_surface_sinks_by_final_depth():
    soil = Soil(K=1.0, B=0.0, lambda_c=1.0, lambda_r=2.0)
    s = soil.after_impact(soil.after_impact(soil.spot(), 0.01), 0.004)
    assert (s.impact, s.lambda_c, s.lambda_r) == (3, 1.0, 2.0)
    assert s.surface == pytest.approx(0.014)


def test_memory_eq19_lambda_c_one_lambda_r_non_decreasing_to_cap():
    soil = Soil(K=1.0, B=0.0, lambda_r=1.5, memory="eq19", growth=1.4, lambda_max=3.0)
    seq = soil.memory_sequence(6)
    assert [s.lambda_c for s in seq] == [1.0] * 6
    lr = [s.lambda_r for s in seq]
    assert lr == pytest.approx([1.5, 2.1, 2.94, 3.0, 3.0, 3.0])
    assert all(b >= a for a, b in itertools.pairwise(lr))


def test_memory_eq20_compacts_until_elastic_eq21():
    soil = Soil(K=1.0, B=0.0, lambda_r=1.5, memory="eq20", growth=1.5, lambda_max=3.0)
    seq = soil.memory_sequence(6)
    assert seq[0].lambda_c == 1.0
    for a, b in itertools.pairwise(seq):
        assert b.lambda_c == a.lambda_r                      # eq. 20
    assert [s.lambda_r for s in seq] == pytest.approx([1.5, 2.25, 3.0, 3.0, 3.0, 3.0])
    assert [s.elastic for s in seq] == [False, False, False, True, True, True]  # eq. 21 from impact 4
    # growth 1: the soil keeps the stiffness of the first restitution from impact 2 on
    keep = Soil(K=1.0, B=0.0, lambda_r=2.0, memory="eq20").memory_sequence(3)
    assert [(s.lambda_c, s.lambda_r) for s in keep] == [(1.0, 2.0), (2.0, 2.0), (2.0, 2.0)]


# --------------------------------------------------------------------------- equivalent
def test_series_stiffness_and_damping_limits():
    k_leg = 4200.0
    assert series(k_leg, k_leg) == pytest.approx(k_leg / 2)
    assert series(k_leg, math.inf) == k_leg                    # rigid ground: the leg's
    assert series(k_leg, 1e12) == pytest.approx(k_leg, rel=1e-8)
    assert series(k_leg, 1e-3) == pytest.approx(1e-3, rel=1e-6)  # very soft ground: the ground's
    assert series(0.0, 0.0) == 0.0
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    assert float(ca.Function("s", [a, b], [series(a, b)])(3.0, 6.0)) == pytest.approx(2.0)
    eq = equivalent_contact(k_leg, 10.0, 1e7, 50.0)
    assert eq.regime == "leg" and eq.k == pytest.approx(k_leg, rel=1e-3)
    assert eq.c == pytest.approx(10 * 50 / 60)
    lit = equivalent_contact(k_leg, 10.0, 1e7, 50.0, rule="regimes")
    assert (lit.k, lit.c) == (k_leg, 10.0)
    soft = equivalent_contact(k_leg, 10.0, 100.0, 5.0, rule="regimes")
    assert (soft.regime, soft.k, soft.c) == ("ground", 100.0, 5.0)
    assert equivalent_contact(k_leg, 10.0, 5000.0, 5.0).regime == "series"


def test_linearised_ground_is_tangent_of_hunt_crossley():
    soil = Soil(K=3.0e4, B=2.0e3, n=1.5)
    lin = linearise_ground(soil, 90.0)
    hc = hunt_crossley()
    assert float(hc(x=lin.depth, xdot=0.0, **soil.law_inputs())["F"]) == pytest.approx(90.0, rel=1e-12)
    h = 1e-7
    fd = (float(hc(x=lin.depth + h, xdot=0.0, K=soil.K, B=soil.B, n=soil.n)["F"])
          - float(hc(x=lin.depth - h, xdot=0.0, K=soil.K, B=soil.B, n=soil.n)["F"])) / (2 * h)
    assert lin.k == pytest.approx(fd, rel=1e-6)
    assert lin.c == pytest.approx(soil.B * lin.depth ** 1.5)


# --------------------------------------------------------------------------- impact
def test_free_fall_closed_form():
    e = DropExperiment(mass=2.0, height=0.8, gravity=3.71)
    assert e.impact_velocity == pytest.approx(math.sqrt(2 * 3.71 * 0.8))
    assert e.fall_time == pytest.approx(math.sqrt(2 * 0.8 / 3.71))
    with pytest.raises(InputError):
        DropExperiment(gravity=0.0)          # never lands
    with pytest.raises(InputError):
        DropExperiment(mass=0.0)


@pytest.mark.parametrize("K, B, n", [(3.0e4, 2.25e4, 1.5), (3.0e4, 2.0e3, 1.5), (1.0e5, 1.0e3, 1.0),
                                     (5.0e4, 5.0e4, 2.0), (1.0e4, 3.0e2, 1.2)])
def test_hunt_crossley_exit_velocity_matches_closed_form(K, B, n):
    r = simulate_impact(Soil(K=K, B=B, n=n), "hunt-crossley", NO_GRAVITY_IN_CONTACT)
    v_out = hc_exit_velocity(K, B, r.impact_velocity)
    assert r.exited and r.final_depth == 0.0
    assert r.exit_velocity == pytest.approx(v_out, rel=1e-6)
    assert r.restitution == pytest.approx(-v_out / r.impact_velocity, rel=1e-6)
    assert [e.name for e in r.events] == ["touchdown", "max_compression", "exit"]


@pytest.mark.parametrize("n, lc, lr, m", [(1.5, 1.0, 1.5, 1.0), (1.5, 1.0, 3.0, 1.0), (1.0, 1.0, 2.0, 2.5),
                                        (2.0, 1.2, 5.0, 0.3)])
def test_shape_deformation_undamped_final_depth(n, lc, lr, m):
    K = SEED_DROP.K
    r = simulate_impact(Soil(K=K, B=0.0, n=n, lambda_c=lc, lambda_r=lr), "shape-deformation",
                        DropExperiment(mass=m, gravity_in_contact=False))
    v = r.impact_velocity
    x_m = ((n + 1) * 0.5 * m * v ** 2 / (K * lc)) ** (1 / (n + 1))   # K lc x_m^(n+1)/(n+1) = m v^2/2
    x_e = x_m * (1 - lc / lr) ** (1 / n)
    assert final_depth_undamped(x_m, n, lc, lr) == pytest.approx(x_e, rel=1e-15)
    assert r.max_depth == pytest.approx(x_m, rel=1e-6)
    assert r.final_depth == pytest.approx(x_e, rel=1e-6)
    # exit energy = work of the restitution branch from x_m back to x_e
    e_out = lr * K * (x_m ** (n + 1) - x_e ** (n + 1)) / (n + 1) - K * x_m ** n * (lr - lc) * (x_m - x_e)
    assert r.exit_velocity == pytest.approx(-math.sqrt(2 * e_out / m), rel=1e-6)
    assert r.force[-1] == 0.0 and r.min_force >= 0.0


@pytest.mark.parametrize("law", ["hunt-crossley", "kelvin-voigt", "shape-deformation"])
@pytest.mark.parametrize("gravity_in_contact", [False, True])
def test_undamped_elastic_impact_conserves_energy(law, gravity_in_contact):
    soil = Soil(K=SEED_DROP.K, B=0.0, n=1.0 if law == "kelvin-voigt" else 1.5)
    r = simulate_impact(soil, law, DropExperiment(gravity_in_contact=gravity_in_contact))
    assert r.restitution == pytest.approx(1.0, rel=1e-7)
    assert abs(r.energy_dissipated) < 1e-7 * 0.5 * r.impact_velocity ** 2
    assert r.final_depth == 0.0


@pytest.mark.parametrize("law, lr", [("hunt-crossley", 1.0), ("kelvin-voigt", 1.0),
                                     ("shape-deformation", 2.0)])
def test_energy_dissipated_equals_energy_lost_and_contact_work(law, lr):
    soil = (Soil(K=SEED_DROP.K, B=150.0, n=1.0) if law == "kelvin-voigt"
            else SEED_DROP.soil(1.0, lr))
    e = DropExperiment(mass=2.5, height=0.3, gravity=3.71)
    r = simulate_impact(soil, law, e)
    assert r.exited
    lost = 0.5 * e.mass * (r.impact_velocity ** 2 - r.exit_velocity ** 2) + e.mass * e.gravity * r.final_depth
    assert r.energy_dissipated == pytest.approx(lost, rel=1e-12)
    assert r.contact_work == pytest.approx(lost, rel=1e-7)
    # independent quadrature of F dx along the sampled path
    assert np.trapezoid(r.force, r.depth) == pytest.approx(lost, rel=1e-4)
    assert 0 < r.energy_dissipated < 0.5 * e.mass * r.impact_velocity ** 2 + e.mass * e.gravity * r.max_depth


def test_more_shape_deformation_lowers_exit_velocity_after_the_same_compression():
    """Seed Fig. 9 and 11: same compression, exit further right and slower with larger lambda_r."""
    rs = [simulate_impact(SEED_DROP.soil(1.0, lr), "shape-deformation") for lr in (1.0, 1.5, 3.0)]
    assert rs[0].max_depth == pytest.approx(rs[2].max_depth, rel=1e-9)
    assert rs[0].t_max_compression == pytest.approx(rs[2].t_max_compression, rel=1e-9)
    assert rs[0].final_depth == 0.0 < rs[1].final_depth < rs[2].final_depth
    assert rs[0].restitution > rs[1].restitution > rs[2].restitution > 0


def test_kelvin_voigt_pulls_unless_clipped():
    soil = Soil(K=SEED_DROP.K, B=100.0, n=1.0)
    r = simulate_impact(soil, "kelvin-voigt", NO_GRAVITY_IN_CONTACT)
    assert r.pulling and r.final_depth == 0.0
    assert r.force[-1] == pytest.approx(soil.B * r.exit_velocity, rel=1e-9)  # F = B v at x = 0
    assert "pull_start" in [e.name for e in r.events]
    c = simulate_impact(soil, contact_law("kelvin-voigt", clip=True), NO_GRAVITY_IN_CONTACT)
    assert not c.pulling and c.final_depth > 0
    assert c.final_depth == pytest.approx(-soil.B * c.exit_velocity / soil.K, rel=1e-8)  # K x + B v = 0
    assert c.restitution > r.restitution  # a pulling ground brakes the mass on its way out


def test_overdamped_kelvin_voigt_holds_the_mass_at_static_depth():
    soil = Soil(K=SEED_DROP.K, B=2000.0, n=1.0)
    e = DropExperiment()
    r = simulate_impact(soil, "kelvin-voigt", e, t_max=2.0)  # slow mode decays as exp(-K t / B)
    assert not r.exited and math.isnan(r.exit_velocity) and r.restitution == 0.0
    assert r.depth[-1] == pytest.approx(e.mass * e.gravity / soil.K, rel=1e-6)


def test_repeated_drops_follow_the_soil_memory():
    soil = Soil(K=SEED_DROP.K, B=SEED_DROP.damping_per_stiffness * SEED_DROP.K, lambda_r=1.5,
                memory="eq20", growth=1.5, lambda_max=3.0)
    rd = simulate_repeated_drops(soil, 4)
    assert [r.soil.lambda_c for r in rd.results] == [s.lambda_c for s in rd.spots[:4]]
    assert rd.spots[-1].surface == pytest.approx(sum(r.final_depth for r in rd.results), rel=1e-12)
    # the surface sank, so each fall is longer
    v = [r.impact_velocity for r in rd.results]
    assert all(b > a for a, b in itertools.pairwise(v))
    # compacted soil: impact 4 is elastic (eq. 21) and leaves no further set
    assert rd.spots[3].elastic and rd.results[3].final_depth == 0.0
    assert rd.results[0].final_depth > 0


# --------------------------------------------------------------------------- command line
@pytest.fixture
def only_my_commands(monkeypatch):
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["contact", "bodies"])


def test_cli_contact_writes_files(tmp_path, only_my_commands):
    out = tmp_path / "c"
    rc = cli.main(["contact", "--law", "shape-deformation", "--lambda-r", "2", "--out", str(out)])
    assert rc == 0
    with open(out / "impact.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "depth", "velocity", "force"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape[0] > 100 and data[0, 0] == 0.0 and data[0, 2] > 0
    assert np.all(np.diff(data[:, 0]) > 0)                 # one row per instant
    assert data[:, 1].max() > 0 and data[:, 3].max() > 0   # into the ground, pushing out
    summary = json.loads((out / "contact.json").read_text())
    for key in ("impact_velocity", "exit_velocity", "restitution", "max_depth", "final_depth",
                "energy_dissipated"):
        assert isinstance(summary[key], float), key
    assert summary["inputs"]["lambda_r"] == 2.0 and summary["inputs"]["B"] == 0.75 * 30000.0
    assert summary["success"] is True
    assert summary["final_depth"] == pytest.approx(data[-1, 1], rel=1e-9)
    assert (out / "force_depth.png").stat().st_size > 1000
    assert (out / "velocity_time.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, option", [
    (["--K", "-5"], "--K"), (["--law", "shape-deformation", "--lambda-c", "2", "--lambda-r", "1.5"],
                             "--lambda-r"),
    (["--n", "0"], "--n"), (["--n", "-1"], "--n"), (["--mass", "0"], "--mass"),
    (["--mass", "-1"], "--mass"), (["--B", "-1"], "--B"), (["--height", "-0.1"], "--height"),
    (["--gravity", "0"], "--gravity"), (["--body", "pluto"], "--body"),
    (["--lambda-r", "2"], "--lambda-r"), (["--law", "kelvin-voigt", "--n", "2"], "--n"),
    (["--K", "nan"], "--K"),
])
def test_cli_contact_bad_options_exit_2_and_write_nothing(tmp_path, capsys, only_my_commands, argv, option):
    out = tmp_path / "bad"
    assert cli.main(["contact", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert option in err and "command line" in err
    assert not out.exists()


def test_cli_unknown_law_exit_2(only_my_commands, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["contact", "--law", "coulomb", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--law" in err and "coulomb" in err and "shape-deformation" in err
    assert not (tmp_path / "x").exists()


def test_heavily_damped_mass_settles_on_the_restitution_branch():
    """Stopped while moving out, the mass sinks back along the restitution curve and rests
    where lambda_r K x^n - K x_m^n (lambda_r - lambda_c) = m g."""
    soil = Soil(K=SEED_DROP.K, B=3.0e5, n=1.5, lambda_c=1.0, lambda_r=2.0)
    e = DropExperiment(height=0.002)
    r = simulate_impact(soil, "shape-deformation", e, t_max=2.0)
    assert not r.exited
    assert "reversal" in [ev.name for ev in r.events]
    n, lc, lr = soil.n, soil.lambda_c, soil.lambda_r
    x_s = ((e.mass * e.gravity / soil.K + r.max_depth ** n * (lr - lc)) / lr) ** (1 / n)
    assert r.depth[-1] == pytest.approx(x_s, rel=1e-6)
    assert r.depth[-1] < r.max_depth
    assert r.contact_work == pytest.approx(r.energy_dissipated, rel=1e-7)
