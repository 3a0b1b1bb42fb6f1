"""Celestial bodies of the seed's Table 2 (seed 001 section 3.1, spec ``quadruped.md``).

Gravity is fixed per run: pick a body with :func:`get_body` and use its
:attr:`CelestialBody.g`.  The escape velocity is an upper limit on any take-off
velocity: on an asteroid a gait that leaves the ground faster never comes back.
"""

from __future__ import annotations

from dataclasses import dataclass

from spacegaits_ocp.errors import InputError

#: Gravitational acceleration of the Earth [m/s^2] (the seed's reference value).
G_EARTH: float = 9.81


@dataclass(frozen=True)
class CelestialBody:
    """One celestial body.

    Attributes
    ----------
    name : str
        Name as printed (lookup ignores case).
    kind : str
        ``"planet"``, ``"natural satellite"`` or ``"asteroid"``.
    g_ratio : float
        Surface gravity relative to the Earth's, g / g_Earth [-].
    escape_velocity : float
        Escape velocity [m/s] (the seed's table gives km/s).
    weather : bool
        Whether the seed lists weather effects.
    reference_only : bool
        Listed for comparison only (Jupiter: no surface to walk on).
    """

    name: str
    kind: str
    g_ratio: float
    escape_velocity: float
    weather: bool
    reference_only: bool = False

    @property
    def g(self) -> float:
        """Surface gravitational acceleration [m/s^2] = ``g_ratio * G_EARTH``."""
        return self.g_ratio * G_EARTH


_KM_S = 1000.0  # m/s per km/s

#: The bodies of the seed's Table 2, in its order.
BODIES: tuple[CelestialBody, ...] = (
    CelestialBody("Earth", "planet", g_ratio=1.000, escape_velocity=11.2 * _KM_S, weather=True),
    CelestialBody("Moon", "natural satellite", g_ratio=0.163, escape_velocity=2.4 * _KM_S, weather=False),
    CelestialBody("Mars", "planet", g_ratio=0.378, escape_velocity=5.0 * _KM_S, weather=True),
    CelestialBody("Jupiter", "planet", g_ratio=2.357, escape_velocity=59.5 * _KM_S, weather=True,
                  reference_only=True),
    CelestialBody("Titan", "natural satellite", g_ratio=0.138, escape_velocity=2.6 * _KM_S, weather=True),
    CelestialBody("Europa", "natural satellite", g_ratio=0.134, escape_velocity=2.0 * _KM_S, weather=True),
    CelestialBody("Itokawa", "asteroid", g_ratio=0.00001, escape_velocity=0.0002 * _KM_S, weather=False),
    CelestialBody("Eros", "asteroid", g_ratio=0.0006, escape_velocity=0.0103 * _KM_S, weather=False),
)


def body_names() -> list[str]:
    """Names of the known bodies, in table order."""
    return [b.name for b in BODIES]


def get_body(name: str, source: str = "command line", key: str = "body") -> CelestialBody:
    """The body called ``name`` (case-insensitive, surrounding blanks ignored).

    Raises
    ------
    InputError
        For an unknown name; the message lists the allowed names.
    """
    wanted = str(name).strip().lower()
    for b in BODIES:
        if b.name.lower() == wanted:
            return b
    raise InputError(source, key, name, "one of " + ", ".join(body_names()) + " (any case)")


def format_table() -> str:
    """The table of bodies as aligned plain text (one header line, one line per body)."""
    header = ("body", "type", "g/g_Earth", "g [m/s^2]", "escape velocity [m/s]", "note")
    rows = [header]
    for b in BODIES:
        rows.append((b.name, b.kind, f"{b.g_ratio:g}", f"{b.g:.6g}", f"{b.escape_velocity:g}",
                     "reference only" if b.reference_only else ""))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return "\n".join(lines)
