"""Celestial bodies of the seed's Table 2 and ``spacegaits bodies``."""

from __future__ import annotations

import dataclasses
import json

import pytest

from spacegaits_ocp import cli
from spacegaits_ocp.bodies import BODIES, G_EARTH, body_names, get_body
from spacegaits_ocp.errors import InputError

#: The spec's table (quadruped.md): g / g_Earth and escape velocity in km/s.
SPEC_TABLE = {
    "Earth": (1.000, 11.2), "Moon": (0.163, 2.4), "Mars": (0.378, 5.0), "Jupiter": (2.357, 59.5),
    "Titan": (0.138, 2.6), "Europa": (0.134, 2.0), "Itokawa": (0.00001, 0.0002),
    "Eros": (0.0006, 0.0103),
}


def test_table_matches_spec_with_si_units():
    assert G_EARTH == 9.81
    assert body_names() == list(SPEC_TABLE)
    for b in BODIES:
        ratio, v_km_s = SPEC_TABLE[b.name]
        assert b.g_ratio == ratio
        assert b.escape_velocity == pytest.approx(1000.0 * v_km_s, rel=1e-12)  # m/s
        assert b.g == pytest.approx(ratio * 9.81, rel=1e-12)
    assert [b.name for b in BODIES if b.reference_only] == ["Jupiter"]
    assert get_body("Mars").g == pytest.approx(3.70818)


def test_lookup_ignores_case_and_blanks():
    assert get_body("mArS").name == "Mars"
    assert get_body(" moon ").name == "Moon"
    assert get_body("EROS") is get_body("eros")


def test_unknown_body_lists_allowed_names():
    with pytest.raises(InputError) as err:
        get_body("Pluto", source="run.toml", key="environment.body")
    e = err.value
    assert (e.source, e.key, e.value) == ("run.toml", "environment.body", "Pluto")
    for name in SPEC_TABLE:
        assert name in e.allowed


def test_bodies_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        get_body("Earth").g_ratio = 2.0


def test_cli_bodies_prints_table(monkeypatch, capsys):
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["contact", "bodies"])
    assert cli.main(["bodies"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "escape velocity [m/s]" in out[0]
    assert [line.split()[0] for line in out[1:]] == list(SPEC_TABLE)
    assert cli.main(["bodies", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["g_earth"] == 9.81
    moon = next(b for b in data["bodies"] if b["name"] == "Moon")
    assert moon["escape_velocity"] == 2400.0 and moon["g"] == pytest.approx(0.163 * 9.81)
