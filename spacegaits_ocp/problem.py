"""Problem files: TOML, validated key by key against :data:`SCHEMA`.

Every key has a type, a default, a unit and an allowed range; unknown keys,
wrong types and out-of-range values raise :class:`~spacegaits_ocp.errors.InputError`
naming the file, the key, the value and what is allowed (exit code 2).
The README's table of keys is generated from :data:`SCHEMA` (``schema_markdown``).
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp.errors import InputError

MODELS = ("biped",)
TRANSCRIPTIONS = ("collocation", "hzd")
COSTS = ("J1", "J2", "J3")
INF = math.inf


@dataclass(frozen=True)
class Key:
    """One problem-file key.

    Attributes
    ----------
    type : type
        ``float``, ``int``, ``bool`` or ``str``.
    default : object
        Value when the key is absent (``None``: no limit / not set).
    unit : str
    doc : str
    lo, hi : float
        Allowed closed range for numbers (``lo_open``: lower bound excluded).
    choices : tuple
        Allowed values for strings.
    """

    type: type
    default: object
    unit: str = "-"
    doc: str = ""
    lo: float = -INF
    hi: float = INF
    lo_open: bool = False
    choices: tuple = ()
    optional: bool = False

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.type is bool:
            return "true or false"
        kind = {float: "a number", int: "an integer", str: "a string"}[self.type]
        lo = "" if self.lo == -INF else (f" > {self.lo:g}" if self.lo_open else f" >= {self.lo:g}")
        hi = "" if self.hi == INF else f" <= {self.hi:g}"
        rng = " and".join(s for s in (lo, hi) if s)
        return f"{kind}{rng}" + (f" [{self.unit}]" if self.unit != "-" else "")


SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key(str, None, doc="problem name (default: the file name)", optional=True),
        "description": Key(str, "", doc="free text"),
        "model": Key(str, "biped", doc="robot model", choices=MODELS),
        "cost": Key(str, "J1", doc="J1 motor heat, J2 mechanical cost of transport, J3 = gamma J1 + J2",
                    choices=COSTS),
        "gamma": Key(float, 0.0032, doc="weight of J1 in J3", lo=0.0),
    },
    "robot": {
        "foot_mass": Key(float, 1.0, "kg", "each point foot (m1 = m5)", lo=0.0, lo_open=True),
        "leg_mass": Key(float, 4.0, "kg", "each leg, at its midpoint (m2 = m4)", lo=0.0),
        "hip_mass": Key(float, 15.0, "kg", "hip (m3)", lo=0.0, lo_open=True),
        "torso_mass": Key(float, 10.0, "kg", "torso (m6)", lo=0.0),
        "leg_length": Key(float, 1.0, "m", "rest leg length l0", lo=0.0, lo_open=True),
        "torso_length": Key(float, 0.5, "m", "hip to torso mass L_T", lo=0.0),
        "gravity": Key(float, 9.81, "m/s^2", "gravitational acceleration g", lo=0.0, lo_open=True),
        "friction": Key(float, 0.6, "-", "Coulomb friction coefficient mu", lo=0.0, lo_open=True),
    },
    "stiffness": {
        "mode": Key(str, "free", doc="leg spring stiffness k fixed or a decision variable",
                    choices=("fixed", "free")),
        "value": Key(float, 0.0, "N/m", "k when fixed; initial guess when free", lo=0.0),
        "min": Key(float, 0.0, "N/m", "lower bound of k when free", lo=0.0),
        "max": Key(float, 1.0e5, "N/m", "upper bound of k when free", lo=0.0),
    },
    "gait": {
        "speed_min": Key(float, 0.80, "m/s", "lower end of the speed window L_s / T", lo=0.0,
                         lo_open=True),
        "speed_max": Key(float, 0.85, "m/s", "upper end of the speed window", lo=0.0, lo_open=True),
        "step_time_min": Key(float, 0.2, "s", "lower bound of the step time T", lo=0.0, lo_open=True),
        "step_time_max": Key(float, 2.0, "s", "upper bound of the step time T", lo=0.0, lo_open=True),
        "clearance": Key(bool, True, doc="swing foot stays at or above the ground inside the step "
                         "(false: scuffing allowed, as in the seed)"),
        "leg_deflection_max": Key(float, 0.3, "m", "bound on |q3|, |q4|", lo=0.0, lo_open=True),
        "torso_angle_max": Key(float, 1.5, "rad", "bound on |phi_T|, the torso angle from vertical",
                               lo=0.0, lo_open=True, hi=math.pi),
        "theta_increasing": Key(bool, True, doc="require dq5 >= 0 (theta monotonic over the step)"),
        "liftoff_velocity_min": Key(float, 1e-3, "m/s", "former stance foot's upward velocity just "
                                    "after impact", lo=0.0),
        "touchdown_velocity_min": Key(float, 1e-3, "m/s", "swing foot's downward velocity at impact",
                                      lo=0.0),
    },
    "actuators": {
        "torque_max": Key(float, 300.0, "N m", "bound on |u1|, |u2| (hip torques)", lo=0.0, lo_open=True),
        "force_max": Key(float, 1500.0, "N", "bound on |u3|, |u4| (leg motor forces)", lo=0.0,
                         lo_open=True),
    },
    "transcription": {
        "method": Key(str, "collocation", doc="transcription: free direct collocation, or hybrid zero "
                      "dynamics (Bezier virtual constraints in theta)", choices=TRANSCRIPTIONS),
        "scheme": Key(str, "radau", doc="collocation points", choices=("radau", "legendre")),
        "degree": Key(int, 3, doc="collocation degree", lo=1, hi=5),
        "intervals": Key(int, 30, doc="initial number of mesh intervals N", lo=2, hi=2000),
        "bezier_degree": Key(int, 4, doc="hzd: degree M of the Bezier virtual constraints", lo=2, hi=10),
        "stability_margin": Key(float, 0.05, doc="hzd: delta_zero^2 is kept within "
                                "[margin, 1 - margin]", lo=0.0, hi=0.5),
    },
    "checks": {
        "state_tolerance": Key(float, 1e-4, "rad, m, rad/s, m/s", "max state error of the "
                               "re-integration", lo=0.0, lo_open=True),
        "force_tolerance": Key(float, 1e-3, "-", "path-constraint violation on the dense grid, "
                               "relative to the weight m g (forces) and l0 (clearance)", lo=0.0,
                               lo_open=True),
        "momentum_tolerance": Key(float, 1e-9, "-", "relative error of angular momentum about the "
                                  "new stance foot through the impact", lo=0.0, lo_open=True),
        "energy_tolerance": Key(float, 1e-7, "-", "relative drift of T + V in a passive (u = 0) "
                                "stance from the gait's initial state", lo=0.0, lo_open=True),
        "max_refinements": Key(int, 4, doc="mesh refinements after the first solve", lo=0, hi=20),
        "max_intervals": Key(int, 240, doc="largest mesh", lo=2, hi=5000),
        "dense_points": Key(int, 12, doc="check points per interval", lo=2, hi=1000),
    },
    "solver": {
        "max_iter": Key(int, 3000, doc="IPOPT iterations per solve", lo=1),
        "tol": Key(float, 1e-8, doc="IPOPT tolerance", lo=0.0, lo_open=True),
        "starts": Key(int, 1, doc="multistart: number of initial guesses", lo=1, hi=1000),
        "seed": Key(int, 0, doc="seed of the multistart's random initial guesses", lo=0),
        "warm_start": Key(str, "auto", doc="J2: first solve J3 and start J2 from its optimum "
                          "('auto' does so for J2 only)", choices=("auto", "none", "J1", "J3")),
        "expand": Key(bool, False, doc="expand the NLP to SX: faster IPOPT iterations, but a "
                      "build time that grows with the mesh (5 s at N = 30, Radau 3)"),
        "compile": Key(str, "auto", doc="compile the interval Functions to C, cached on disk "
                       "($SPACEGAITS_CACHE, default ~/.cache/spacegaits_ocp): 'auto' when gcc is found "
                       "(the first use of a model structure compiles, about 20 s), 'never'",
                       choices=("auto", "never")),
    },
}


@dataclass(frozen=True)
class Problem:
    """A validated problem file.

    Attributes
    ----------
    path : pathlib.Path | None
        The file it came from.
    name : str
    values : dict
        ``values[table][key]`` for every key of :data:`SCHEMA` (top-level keys in
        table ``""``), defaults filled in.
    """

    path: Path | None
    name: str
    values: dict

    def __getitem__(self, table: str) -> dict:
        return self.values[table]

    @property
    def model(self) -> str:
        return self.values[""]["model"]

    @property
    def cost(self) -> str:
        return self.values[""]["cost"]

    def with_changes(self, changes: dict[str, object], name: str | None = None) -> "Problem":
        """Copy with ``{"table.key": value}`` changes (``"cost"`` for top-level keys), validated."""
        raw = copy.deepcopy(self.values)
        for dotted, value in changes.items():
            table, _, key = dotted.rpartition(".")
            raw.setdefault(table, {})[key] = value
        flat = dict(raw.pop(""))
        flat.update({t: v for t, v in raw.items()})
        new_name = name or self.name
        flat["name"] = new_name
        return from_dict(flat, source=str(self.path or "<problem>"))


def _check_value(source: str, dotted: str, spec: Key, value):
    if spec.type is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if spec.type is float and isinstance(value, str) and value.lower() in ("inf", "+inf"):
        value = INF
    ok_type = isinstance(value, spec.type) and not (spec.type is not bool and isinstance(value, bool))
    if not ok_type:
        raise InputError(source, dotted, value, spec.allowed())
    if spec.choices and value not in spec.choices:
        raise InputError(source, dotted, value, spec.allowed())
    if spec.type in (int, float):
        if isinstance(value, float) and math.isnan(value):
            raise InputError(source, dotted, value, spec.allowed())
        below = value <= spec.lo if spec.lo_open else value < spec.lo
        if below or value > spec.hi:
            raise InputError(source, dotted, value, spec.allowed())
    return value


def from_dict(raw: dict, source: str = "<problem>", default_name: str = "problem") -> Problem:
    """Validate a parsed problem (tables as nested dicts) against :data:`SCHEMA`."""
    values: dict[str, dict] = {t: {} for t in SCHEMA}
    for key, val in raw.items():
        if isinstance(val, dict):
            if key not in SCHEMA or key == "":
                raise InputError(source, f"[{key}]", "table", "tables " + ", ".join(
                    f"[{t}]" for t in SCHEMA if t))
            for sub, v in val.items():
                if sub not in SCHEMA[key]:
                    raise InputError(source, f"{key}.{sub}", v, "keys of [" + key + "]: "
                                     + ", ".join(SCHEMA[key]))
                values[key][sub] = _check_value(source, f"{key}.{sub}", SCHEMA[key][sub], v)
        else:
            if key not in SCHEMA[""]:
                raise InputError(source, key, val, "top-level keys " + ", ".join(SCHEMA[""])
                                 + " and tables " + ", ".join(f"[{t}]" for t in SCHEMA if t))
            values[""][key] = _check_value(source, key, SCHEMA[""][key], val)
    for table, keys in SCHEMA.items():
        for key, spec in keys.items():
            values[table].setdefault(key, spec.default)
    name = values[""]["name"] or default_name
    values[""]["name"] = name
    _check_consistency(source, values)
    return Problem(path=Path(source) if source != "<problem>" else None, name=name, values=values)


def _pair(source, values, table, lo_key, hi_key, strict=False):
    lo, hi = values[table][lo_key], values[table][hi_key]
    if lo > hi or (strict and lo == hi):
        rel = "<" if strict else "<="
        raise InputError(source, f"{table}.{lo_key}", lo,
                         f"{table}.{lo_key} {rel} {table}.{hi_key} = {hi:g} (reversed bounds"
                         + (" or an empty window" if strict else "") + ")")


def _check_consistency(source: str, values: dict) -> None:
    _pair(source, values, "gait", "speed_min", "speed_max", strict=True)
    _pair(source, values, "gait", "step_time_min", "step_time_max", strict=True)
    _pair(source, values, "stiffness", "min", "max")
    st = values["stiffness"]
    if st["mode"] == "free" and not st["min"] <= st["value"] <= st["max"]:
        raise InputError(source, "stiffness.value", st["value"],
                         f"within [stiffness.min, stiffness.max] = [{st['min']:g}, {st['max']:g}]")
    if values["gait"]["leg_deflection_max"] >= values["robot"]["leg_length"]:
        raise InputError(source, "gait.leg_deflection_max", values["gait"]["leg_deflection_max"],
                         f"< robot.leg_length = {values['robot']['leg_length']:g} m")


def load(path: str | Path) -> Problem:
    """Read and validate a problem file."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError(source, "file", str(path), "an existing TOML problem file")
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise InputError(source, "TOML syntax", str(err), "valid TOML (https://toml.io)") from None
    except UnicodeDecodeError:
        raise InputError(source, "encoding", "not UTF-8", "a UTF-8 text file") from None
    return from_dict(raw, source=source, default_name=path.stem)


def schema_markdown() -> str:
    """The README's table of problem-file keys."""
    lines = ["| key | type | default | unit | allowed | meaning |", "|---|---|---|---|---|---|"]
    for table, keys in SCHEMA.items():
        for key, spec in keys.items():
            dotted = f"{table}.{key}" if table else key
            default = "file name" if spec.default is None else repr(spec.default)
            lines.append(f"| `{dotted}` | {spec.type.__name__} | {default} | {spec.unit} | "
                         f"{spec.allowed()} | {spec.doc} |")
    return "\n".join(lines)
