"""The seed's two ways to make terrain files (seed 001, sections 3.5.2-3.5.3).

* Interactive choice (``mainenv.m``): a celestial body, a path type and a
  ground, then the path is built, shown and saved (:func:`terrain_spec`; the
  questions are asked by ``spacegaits terrain``).
* Batches (``mainenvlight.m``): every combination of ranges of gravity, slope
  and soil stiffness, one file per combination (:func:`batch_specs`).

A *spec* is the plain dict that :func:`~spacegaits_ocp.terrain.files.terrain_toml`
writes and :func:`~spacegaits_ocp.terrain.files.terrain_from_dict` validates.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from spacegaits_ocp.errors import InputError

#: Path types of the interactive program: name -> description.
PATH_TYPES: dict[str, str] = {
    "flat": "flat ground (no inclination)",
    "slope": "constant inclination (slope)",
    "ramp": "inclination varying linearly along the path (slope to slope_end)",
    "undulating": "sinusoidal inclination (mean slope, amplitude, wavelength)",
    "rocks": "constant slope with rock spikes at seeded random places",
}

#: Ground presets: name -> (description, [grounds.NAME] table).  Soil values are
#: chosen here (the seed gives no numbers): a 10 kg robot sinks a few mm.
GROUND_PRESETS: dict[str, tuple[str, dict]] = {
    "rigid": ("rigid ground (rock, concrete), mu 0.8", {"rigid": True, "friction": 0.8}),
    "regolith": ("Martian regolith: compacts (shape deformation, soil memory eq. 19)",
                 {"law": "shape-deformation", "K": 3.0e5, "B": 2.25e5, "n": 1.5, "lambda_c": 1.0,
                  "lambda_r": 1.5, "mu": 0.6, "memory": "eq19", "growth": 1.1, "lambda_max": 3.0}),
    "lunar_regolith": ("lunar regolith: loose, compacts strongly",
                       {"law": "shape-deformation", "K": 2.0e5, "B": 1.5e5, "n": 1.5, "lambda_c": 1.0,
                        "lambda_r": 2.0, "mu": 0.7, "memory": "eq19", "growth": 1.1, "lambda_max": 4.0}),
    "wet_sand": ("wet sand: soft, stays near maximum compression",
                 {"law": "shape-deformation", "K": 1.0e5, "B": 7.5e4, "n": 1.5, "lambda_c": 1.0,
                  "lambda_r": 4.0, "mu": 0.5}),
    "compacted_soil": ("compacted soil: stiff, nearly elastic (Hunt-Crossley)",
                       {"law": "hunt-crossley", "K": 2.0e6, "B": 1.5e6, "n": 1.5, "mu": 0.8}),
}


def parse_range(text: str, option: str, unit: str = "") -> list[float]:
    """``"a"``, ``"a,b,c"`` or ``"min:max:step"`` -> list of values (max included within round-off)."""
    try:
        if ":" in text:
            parts = [float(v) for v in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            lo, hi, step = parts
            if not (step > 0 and hi >= lo):
                raise ValueError
            n = math.floor((hi - lo) / step + 1e-9) + 1
            if n > 10000:
                raise ValueError
            return [lo + k * step for k in range(n)]
        vals = [float(v) for v in text.split(",")]
        if not all(math.isfinite(v) for v in vals):
            raise ValueError
        return vals
    except ValueError:
        raise InputError("command line", option, text,
                         f"a value, a comma list or min:max:step with step > 0 (at most 10000 values){unit}") from None


def terrain_spec(body: str | None = "Earth", path_type: str = "flat", ground: str = "rigid", *,
                 gravity: float | None = None, slope: float = 0.0, slope_end: float | None = None,
                 amplitude: float = 0.05, wavelength: float = 5.0, rocks: int = 20, seed: int = 0,
                 rock_amplitude: tuple[float, float] = (0.05, 0.2), length: float = 30.0,
                 segment_length: float = 0.04, start: float = -1.0, name: str | None = None,
                 stiffness: float | None = None, description: str | None = None) -> dict:
    """A terrain spec from the interactive choices.

    Parameters
    ----------
    body : str or None
        Celestial body (sets gravity); None with ``gravity`` given.
    path_type : str
        One of :data:`PATH_TYPES`.
    ground : str
        One of :data:`GROUND_PRESETS`.
    gravity : float, optional
        [m/s^2] instead of a body.
    slope, slope_end, amplitude : float
        [rad] (see :data:`PATH_TYPES`).
    wavelength : float
        [m].
    rocks, seed : int
        Number of random rocks and their seed (``path_type = "rocks"``).
    rock_amplitude : (float, float)
        [rad] range of the random rock amplitudes.
    length, segment_length, start : float
        [m].
    stiffness : float, optional
        Override of the soil stiffness K [N/m^n] (B scaled with it).
    """
    if path_type not in PATH_TYPES:
        raise InputError("command line", "--path-type", path_type, "one of " + ", ".join(PATH_TYPES))
    if ground not in GROUND_PRESETS:
        raise InputError("command line", "--ground", ground, "one of " + ", ".join(GROUND_PRESETS))
    g_table = dict(GROUND_PRESETS[ground][1])
    if stiffness is not None:
        if g_table.get("rigid"):
            raise InputError("command line", "--stiffness", stiffness, "a soil ground (not rigid)")
        g_table["B"] = g_table["B"] * stiffness / g_table["K"]
        g_table["K"] = float(stiffness)
    spec: dict = {"name": name, "description": description or
                  f"{body or f'g = {gravity:g} m/s^2'}, {PATH_TYPES[path_type]}, {GROUND_PRESETS[ground][0]}",
                  "kind": "path"}
    if gravity is not None:
        spec["gravity"] = float(gravity)
    else:
        spec["body"] = body
    spec.update(segment_length=float(segment_length), length=float(length), start=float(start), ground=ground)
    if path_type == "flat":
        spec["inclination"] = {"profile": "constant", "value": 0.0}
    elif path_type in ("slope", "rocks"):
        spec["inclination"] = {"profile": "constant", "value": float(slope)}
    elif path_type == "ramp":
        spec["inclination"] = {"profile": "linear", "value": float(slope),
                               "end": float(slope if slope_end is None else slope_end)}
    else:
        spec["inclination"] = {"profile": "sine", "value": float(slope), "amplitude": float(amplitude),
                               "wavelength": float(wavelength)}
    if path_type == "rocks":
        spec["rocks"] = {"random_count": int(rocks), "seed": int(seed),
                         "amplitude_min": float(rock_amplitude[0]), "amplitude_max": float(rock_amplitude[1])}
    if ground != "rigid":
        spec["grounds"] = {ground: g_table}
    return spec


def batch_specs(gravities, slopes, stiffnesses, ground: str = "regolith", **kw) -> list[tuple[str, dict]]:
    """(file stem, spec) for every combination of gravity [m/s^2], slope [rad] and soil
    stiffness [N/m^n] (``stiffnesses = [None]`` keeps the preset's; a rigid ground needs that)."""
    out = []
    for g, a, k in itertools.product(gravities, slopes, stiffnesses):
        if not (math.isfinite(g) and g > 0):
            raise InputError("command line", "--gravity", g, "accelerations > 0 [m/s^2]")
        if not abs(a) <= 1.4:
            raise InputError("command line", "--slope", a, "slopes within +-1.4 rad")
        if k is not None and not k > 0:
            raise InputError("command line", "--stiffness", k, "stiffnesses > 0 [N/m^n]")
        stem = f"g{g:.4g}_slope{a:.4g}" + ("" if k is None else f"_K{k:.4g}")
        spec = terrain_spec(None, "slope" if a else "flat", ground, gravity=g, slope=a, stiffness=k,
                            name=stem, **kw)
        out.append((stem, spec))
    return out


def describe(terrain) -> str:
    """A few lines about a terrain path (for the interactive program)."""
    angles = np.asarray(terrain.angles)
    grounds = sorted({terrain.grounds[i].name for i in np.unique(terrain.ground_index)})
    g = f"{terrain.gravity:.4g} m/s^2" if terrain.gravity else "the gait's"
    return (f"{terrain.name}: {terrain.n_segments} segments of {1e3 * terrain.segment_length:g} mm "
            f"({terrain.length:g} m), inclination {angles.min():.3g} .. {angles.max():.3g} rad, "
            f"{len(terrain.rocks)} rocks, ground {', '.join(grounds)}, gravity {g}")


__all__ = ["GROUND_PRESETS", "PATH_TYPES", "batch_specs", "describe", "parse_range", "terrain_spec"]
