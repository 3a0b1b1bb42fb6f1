"""Problem files: TOML, validated key by key against :data:`SCHEMA` (biped) or
:data:`QUADRUPED_SCHEMAS` (``model = "quadruped_sagittal"`` / ``"quadruped_coronal"`` /
``"quadruped_3d"``).

Every key has a type, a default, a unit and an allowed range; unknown keys,
wrong types and out-of-range values raise :class:`~spacegaits_ocp.errors.InputError`
naming the file, the key, the value and what is allowed (exit code 2).
The table of keys in docs/problem_files.md is generated from the schema (``schema_markdown``).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp.bodies import get_body
from spacegaits_ocp.errors import InputError

MODELS = ("biped", "quadruped_sagittal", "quadruped_coronal", "quadruped_3d")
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
        Allowed values for strings (for ``type = list``: the named values allowed
        besides a list of strings).
    optional : bool
        The key may stay unset (default None).
    free : bool
        The string ``"free"`` is accepted and read as None (a quantity left to the
        optimiser, e.g. the quadruped's ``gait.speed``).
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
    free: bool = False

    def allowed(self) -> str:
        if self.type is list:
            named = ", ".join(repr(c) for c in self.choices)
            return f"one of {named}, or a list of phase names"
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.type is bool:
            return "true or false"
        kind = {float: "a number", int: "an integer", str: "a string"}[self.type]
        lo = "" if self.lo == -INF else (f" > {self.lo:g}" if self.lo_open else f" >= {self.lo:g}")
        hi = "" if self.hi == INF else f" <= {self.hi:g}"
        rng = " and".join(s for s in (lo, hi) if s)
        return f"{kind}{rng}" + (f" [{self.unit}]" if self.unit != "-" else "") + (' or "free"' if self.free else "")


#: The ``[search]`` table: the design search over the stiffness k (spacegaits_ocp.solve.search).
SEARCH_TABLE: dict[str, Key] = {
    "method": Key(str, "profile", doc="with a free k: 'profile' (a continuation profile of the cost over a grid of "
                  "k, then joint solves from its best points, with a certificate) or 'local' (the multistart "
                  "alone)", choices=("profile", "local")),
    "points": Key(int, 12, doc="profile: grid points, k = 0 included when design.k_min = 0", lo=2, hi=200),
    "spacing": Key(str, "log", doc="profile: grid spacing (a log grid starts at a positive k; k = 0 is its own "
                   "point where design.k_min = 0)", choices=("log", "linear")),
    "k_low": Key(float, None, "N/m", "profile: lowest k (default design.k_min)", lo=0.0, optional=True),
    "k_high": Key(float, None, "N/m", "profile: highest k (default design.k_max)", lo=0.0, lo_open=True,
                  optional=True),
    "joint_starts": Key(int, 2, doc="profile: joint solves (k free) from the lowest local minima of the profile",
                        lo=1, hi=20),
    "intervals": Key(int, 0, doc="profile: mesh intervals (per phase) of the profile and the joint solves that "
                     "follow it (0: transcription.intervals; HZD has one quadrature)", lo=0, hi=2000),
    "local_points": Key(bool, False, doc="profile: also solve every grid k by the file's own local multistart "
                        "with k held (its cold starts, warm-start cost and presolve ladder, on the file's mesh, "
                        "as `solve` with design.k_mode = 'fixed' does), start a joint solve (k free) from each, "
                        "and hold the reported optimum at or below them"),
    "final_candidates": Key(int, 1, doc="profile: the lowest candidates on the file's mesh (k more than 25 % apart) that are "
                            "each refined and checked; the lowest that passes is reported (when none passes, up to 2 more "
                            "until one does)", lo=1, hi=20),
    "local_rounds": Key(int, 2, doc="local points: rounds of midpoints, each beside the search.joint_starts best "
                        "points so far (held or joint from them)", lo=0, hi=10),
}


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
        "friction": Key(float, 0.6, "-", "Coulomb friction coefficient mu", lo=0.0, lo_open=True),
    },
    "design": {
        "k_mode": Key(str, "free", doc="leg spring stiffness k fixed or a decision variable",
                      choices=("fixed", "free")),
        "k": Key(float, 0.0, "N/m", "k when fixed; initial guess when free", lo=0.0),
        "k_min": Key(float, 0.0, "N/m", "lower bound of k when free", lo=0.0),
        "k_max": Key(float, 1.0e5, "N/m", "upper bound of k when free", lo=0.0),
    },
    "environment": {
        "body": Key(str, "Earth", doc="celestial body whose surface gravity acts (spacegaits bodies; any case)"),
        "gravity": Key(float, None, "m/s^2", "g overriding the body's", lo=0.0, lo_open=True, optional=True),
        "slope": Key(float, 0.0, "deg", "ground inclination in the walking direction (uphill positive); "
                     "the model's coordinates are measured from the ground normal", lo=-45.0, hi=45.0),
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
        "mu_margin": Key(float, 1.0, "-", "friction margin: the stance foot's force and the impact impulse "
                         "use at most mu_margin * mu of the friction cone", lo=0.0, lo_open=True, hi=1.0),
        "normal_force_min": Key(float, 0.0, "-", "least normal force on the stance foot throughout the step, "
                                "as a fraction of the weight m g", lo=0.0, hi=1.0),
        "clearance_height": Key(float, 0.0, "m", "with gait.clearance: the swing foot stays at or above "
                                "clearance_height * 4 s (1 - s), s = t / T (zero at lift-off and touchdown, this "
                                "height at mid-step)", lo=0.0),
        "fixed_pose": Key(bool, False, doc="impose the seed's fixed double-support pose at impact: "
                          "q = (a, -a, 0, 0, a), a = gait.pose_angle (torso upright, legs at rest length)"),
        "pose_angle": Key(float, math.pi / 8, "rad", "leg angle a from the vertical in the fixed "
                          "double-support pose (step length 2 l0 sin a)", lo=0.0, lo_open=True,
                          hi=math.pi / 2),
    },
    "actuators": {
        "torque_max": Key(float, 300.0, "N m", "bound on |u1|, |u2| (hip torques)", lo=0.0, lo_open=True),
        "force_max": Key(float, 1500.0, "N", "bound on |u3|, |u4| (leg motor forces)", lo=0.0,
                         lo_open=True),
        "use_max": Key(float, 1.0, "-", "fraction of the limits the gait may use: |u| <= use_max * limit",
                       lo=0.0, lo_open=True, hi=1.0),
    },
    "transcription": {
        "method": Key(str, "collocation", doc="transcription: free direct collocation, or hybrid zero "
                      "dynamics (Bezier virtual constraints in theta)", choices=TRANSCRIPTIONS),
        "scheme": Key(str, "radau", doc="collocation points", choices=("radau", "legendre")),
        "degree": Key(int, 3, doc="collocation degree", lo=1, hi=5),
        "intervals": Key(int, 30, doc="initial number of mesh intervals N", lo=2, hi=2000),
        "presolve": Key(int, 0, doc="collocation: run the multistart on this many intervals first, then "
                        "on meshes about 2.5 times finer, each warm-started from the last, up to "
                        "`intervals` (0: start on `intervals`)", lo=0, hi=2000),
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
        "warm_start": Key(str, "auto", doc="solve this cost first and start from its optimum; 'auto': "
                          "J2 from J3 at fixed k, J2 and J3 from J1 with k free", choices=("auto", "none", "J1", "J3")),
        "expand": Key(bool, False, doc="expand the NLP to SX: faster IPOPT iterations, but a "
                      "build time that grows with the mesh (5 s at N = 30, Radau 3)"),
        "compile": Key(str, "auto", doc="compile the interval Functions to C, cached on disk "
                       "($SPACEGAITS_CACHE, default ~/.cache/spacegaits_ocp): 'auto' when gcc is found "
                       "(the first use of a model structure compiles, about 20 s), 'never'",
                       choices=("auto", "never")),
    },
    "search": SEARCH_TABLE,
}


#: Keys of earlier problem files and their names now (a file that uses an old name is refused
#: with exit code 2, the message naming the new key).  Schema 2 gave the biped the
#: quadruped's ``[design]`` and ``[environment]`` tables.
RENAMED = {
    "stiffness": "the [design] table (k_mode, k, k_min, k_max)",
    "stiffness.mode": "design.k_mode",
    "stiffness.value": "design.k",
    "stiffness.min": "design.k_min",
    "stiffness.max": "design.k_max",
    "robot.gravity": "environment.gravity (or environment.body)",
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

    @property
    def gravity(self) -> float:
        """g [m/s^2]: ``environment.gravity``, or the surface gravity of ``environment.body``."""
        env = self.values["environment"]
        return env["gravity"] if env["gravity"] is not None else get_body(env["body"]).g

    def digest(self) -> str:
        """SHA-1 of the values that differ from their keys' defaults: what a stored result was
        solved for (a key added to the schema later, at its default, leaves it unchanged)."""
        schema = schema_for(self.model)
        changed = {t: {k: v for k, v in keys.items() if t not in schema or k not in schema[t]
                       or v != schema[t][k].default}
                   for t, keys in self.values.items()}
        blob = json.dumps(changed, sort_keys=True, default=str)
        return hashlib.sha1(blob.encode()).hexdigest()

    def with_changes(self, changes: dict[str, object], name: str | None = None) -> Problem:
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


def check_value(source: str, dotted: str, spec: Key, value):
    """``value`` of the key ``dotted`` converted to its type and checked against ``spec`` (type,
    choices, range); anything else raises :class:`InputError` naming ``source``, the key, the
    value and what is allowed (problem and terrain files share it)."""
    if spec.type is list:  # a named choice or a list of strings (checked further by its user)
        if isinstance(value, str) and value in spec.choices:
            return value
        if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
            return list(value)
        raise InputError(source, dotted, value, spec.allowed())
    if spec.free and isinstance(value, str) and value.lower() == "free":
        return None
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


def _read_tables(raw: dict, schema: dict[str, dict[str, Key]], source: str, default_name: str,
                 tables_label: str) -> dict[str, dict]:
    """Values of every key of ``schema`` (defaults filled in), each checked by :func:`_check_value`;
    an unknown table or key raises InputError naming what ``schema`` allows."""
    values: dict[str, dict] = {t: {} for t in schema}
    tables = ", ".join(f"[{t}]" for t in schema if t)
    for key, val in raw.items():
        if isinstance(val, dict):
            if key in RENAMED and key not in schema:
                raise InputError(source, f"[{key}]", "table", f"renamed: use {RENAMED[key]}")
            if key not in schema or key == "":
                raise InputError(source, f"[{key}]", "table", f"{tables_label}{tables}")
            for sub, v in val.items():
                if f"{key}.{sub}" in RENAMED and sub not in schema[key]:
                    raise InputError(source, f"{key}.{sub}", v, f"renamed: use {RENAMED[f'{key}.{sub}']}")
                if sub not in schema[key]:
                    raise InputError(source, f"{key}.{sub}", v, "keys of [" + key + "]: " + ", ".join(schema[key]))
                if v is None and schema[key][sub].optional:  # an unset / "free" value (with_changes)
                    values[key][sub] = None
                    continue
                values[key][sub] = check_value(source, f"{key}.{sub}", schema[key][sub], v)
        else:
            if key not in schema[""]:
                raise InputError(source, key, val, "top-level keys " + ", ".join(schema[""]) + " and tables " + tables)
            values[""][key] = check_value(source, key, schema[""][key], val)
    for table, keys in schema.items():
        for key, spec in keys.items():
            values[table].setdefault(key, spec.default)
    values[""]["name"] = values[""]["name"] or default_name
    return values


def from_dict(raw: dict, source: str = "<problem>", default_name: str = "problem") -> Problem:
    """Validate a parsed problem (tables as nested dicts) against :data:`SCHEMA` (the
    biped's) or, for ``model = "quadruped_*"``, against :func:`schema_for` of that model."""
    model = raw.get("model", "biped")
    if model in QUADRUPED_MODELS:
        values = _read_tables(raw, QUADRUPED_SCHEMAS[model], source, default_name, f"tables of a {model} file: ")
        _check_quadruped(source, values, model)
    else:
        values = _read_tables(raw, SCHEMA, source, default_name, "tables ")
        _check_consistency(source, values)
    name = values[""]["name"]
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
    get_body(values["environment"]["body"], source=source, key="environment.body")
    _pair(source, values, "design", "k_min", "k_max")
    ds = values["design"]
    if ds["k_mode"] == "free" and not ds["k_min"] <= ds["k"] <= ds["k_max"]:
        raise InputError(source, "design.k", ds["k"],
                         f"within [design.k_min, design.k_max] = [{ds['k_min']:g}, {ds['k_max']:g}] "
                         "when design.k_mode = 'free'")
    if values["gait"]["leg_deflection_max"] >= values["robot"]["leg_length"]:
        raise InputError(source, "gait.leg_deflection_max", values["gait"]["leg_deflection_max"],
                         f"< robot.leg_length = {values['robot']['leg_length']:g} m")
    if values["gait"]["clearance_height"] > 0.0 and not values["gait"]["clearance"]:
        raise InputError(source, "gait.clearance_height", values["gait"]["clearance_height"],
                         "0 when gait.clearance = false (a clearance height needs the clearance constraint)")
    tr = values["transcription"]
    if tr["presolve"] >= tr["intervals"]:
        raise InputError(source, "transcription.presolve", tr["presolve"],
                         f"0 (off) or fewer than transcription.intervals = {tr['intervals']}")


def read_toml(path: str | Path, kind: str) -> dict:
    """The parsed TOML of a ``kind`` file ("problem", "terrain"); a missing file, bad syntax or
    encoding raises InputError naming the file."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise InputError(source, "file", str(path), f"an existing TOML {kind} file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise InputError(source, "TOML syntax", str(err), "valid TOML (https://toml.io)") from None
    except UnicodeDecodeError:
        raise InputError(source, "encoding", "not UTF-8", "a UTF-8 text file") from None


def load(path: str | Path) -> Problem:
    """Read and validate a problem file."""
    path = Path(path)
    return from_dict(read_toml(path, "problem"), source=str(path), default_name=path.stem)


def key_table(schema: dict[str, dict[str, Key]], dotted=None, unset=None, allowed=None) -> str:
    """A markdown table of a file's keys (problem and terrain files).

    ``dotted(table, key)``, ``unset(key, spec)`` and ``allowed(spec)`` give the key's name, the
    default column of a key without a default and the allowed column (defaults:
    ``table.key``, ``"-"``, :meth:`Key.allowed`).
    """
    dotted = dotted or (lambda table, key: f"{table}.{key}" if table else key)
    unset = unset or (lambda key, spec: "-")
    allowed = allowed or (lambda spec: spec.allowed())
    lines = ["| key | type | default | unit | allowed | meaning |", "|---|---|---|---|---|---|"]
    for table, keys in schema.items():
        for key, spec in keys.items():
            default = unset(key, spec) if spec.default is None else repr(spec.default)
            lines.append(f"| `{dotted(table, key)}` | {spec.type.__name__} | {default} | {spec.unit} | "
                         f"{allowed(spec)} | {spec.doc} |")
    return "\n".join(lines)


def schema_markdown(model: str = "biped") -> str:
    """The table of problem-file keys of ``model`` (default: the biped's) in docs/problem_files.md."""
    return key_table(schema_for(model), unset=lambda key, spec: "file name" if key == "name" else "free / none")


# --------------------------------------------------------------------------- quadruped files
QUADRUPED_MODELS = ("quadruped_sagittal", "quadruped_coronal", "quadruped_3d")
QUADRUPED_COSTS = ("seed", "J1", "J2", "J3")
#: Named phase sequences per quadruped model (the transcription's SEQUENCES / CORONAL_SEQUENCES).
QUADRUPED_SEQUENCES = {
    "quadruped_sagittal": ("bound", "bound_double", "pronk"),
    "quadruped_coronal": ("pace", "pace_double", "pronk"),
    "quadruped_3d": ("walk", "trot", "pace", "bound", "half_bound", "pronk", "transverse_gallop", "rotary_gallop"),
}
#: Named soils of ``environment.soil`` (``custom``: the ``[soil]`` table).
SOIL_NAMES = ("rigid", "seed_demo", "custom")


def _quadruped_schema(model: str) -> dict[str, dict[str, Key]]:
    """Problem-file keys of a quadruped model (seed 001 Table 3 and eq. 22-25 defaults)."""
    if model == "quadruped_3d":
        return _quadruped_3d_schema()
    coronal = model == "quadruped_coronal"
    return {
        "": {
            "name": Key(str, None, doc="problem name (default: the file name)", optional=True),
            "description": Key(str, "", doc="free text"),
            "model": Key(str, model, doc="robot model", choices=MODELS),
            "cost": Key(str, "seed", doc="seed: (time-mean of the summed abs(tau))^2 (seed eq. 23); J1 motor heat, "
                        "J2 mechanical cost of transport, J3 = gamma J1 + J2 (per weight and distance)",
                        choices=QUADRUPED_COSTS),
            "gamma": Key(float, 0.0032, doc="weight of J1 in J3", lo=0.0),
        },
        "robot": {
            "body_mass": Key(float, 9.0, "kg", "body mass m (Table 3)", lo=0.0, lo_open=True),
            "body_inertia": Key(float, 9.0 * (0.25**2 + 0.10**2) / 12.0 if coronal else 0.56, "kg m^2",
                                "body roll inertia I_x (chosen: 9 kg box 0.25 m x 0.10 m)" if coronal
                                else "body pitch inertia I (Table 3)", lo=0.0, lo_open=True),
            "leg_mass": Key(float, 0.62, "kg", "VLeg mass m_l (Table 3; 0 = massless legs)", lo=0.0),
            "leg_inertia": Key(float, 0.62 * 0.15**2 / 12.0, "kg m^2", "VLeg inertia about its CoM "
                               "(chosen: 0.15 m rod)", lo=0.0),
            "leg_com": Key(float, 0.075, "m", "hip to VLeg CoM l_l (chosen)", lo=0.0),
            "damping": Key(float, 10.0, "N s/m", "prismatic-joint viscous damping c (Table 3)", lo=0.0),
            "friction": Key(float, 0.8, "-", "Coulomb friction coefficient mu (chosen)", lo=0.0,
                            lo_open=True),
        },
        "design": {
            "k_mode": Key(str, "free", doc="leg stiffness k fixed or a decision variable",
                          choices=("fixed", "free")),
            "k": Key(float, 6000.0, "N/m", "k when fixed; initial guess when free (seed eq. 25)", lo=0.0,
                     lo_open=True),
            "k_min": Key(float, 100.0, "N/m", "lower bound of k (seed eq. 24)", lo=0.0, lo_open=True),
            "k_max": Key(float, 20000.0, "N/m", "upper bound of k (seed eq. 24)", lo=0.0, lo_open=True),
            "l0_mode": Key(str, "free", doc="rest leg length l0 fixed or free", choices=("fixed", "free")),
            "l0": Key(float, 0.25, "m", "l0 when fixed; initial guess when free (seed eq. 25)", lo=0.0,
                      lo_open=True),
            "l0_min": Key(float, 0.20, "m", "lower bound of l0 (seed eq. 24)", lo=0.0, lo_open=True),
            "l0_max": Key(float, 0.40, "m", "upper bound of l0 (seed eq. 24)", lo=0.0, lo_open=True),
            "d_mode": Key(str, "fixed" if coronal else "free",
                          doc=("CoM-to-hip distance v (coronal plane)" if coronal else
                               "CoM-to-hip distance d (half the hip-to-hip distance)") + " fixed or free",
                          choices=("fixed", "free")),
            "d": Key(float, 0.125 if coronal else 0.20, "m",
                     "v when fixed (chosen: half a 0.25 m body width)" if coronal
                     else "d when fixed; initial guess when free (seed eq. 25; Table 3: 0.25)",
                     lo=0.0, lo_open=True),
            "d_min": Key(float, 0.05 if coronal else 0.20, "m", "lower bound of d (seed eq. 24)", lo=0.0,
                         lo_open=True),
            "d_max": Key(float, 0.30, "m", "upper bound of d (seed eq. 24)", lo=0.0, lo_open=True),
        },
        "gait": {
            "sequence": Key(list, "pace" if coronal else "bound",
                            doc="contact phases of one stride: a named sequence or a list of phases "
                            + ("(flight, left_stance, double_stance, right_stance)" if coronal else
                               "(flight, rear_stance, double_stance, front_stance)"),
                            choices=QUADRUPED_SEQUENCES[model]),
            "speed": Key(float, 1.0, "m/s", ("forward speed (out of the plane; normalises the costs)" if coronal
                         else "mean speed L / T; \"free\": within [speed_min, speed_max]"),
                         lo=0.0, lo_open=True, optional=not coronal, free=not coronal),
            "speed_min": Key(float, 0.1, "m/s", "lower bound of a free speed (seed eq. 24)", lo=0.0,
                             lo_open=True),
            "speed_max": Key(float, 5.0, "m/s", "upper bound of a free speed (seed eq. 24)", lo=0.0,
                             lo_open=True),
            "apex_height": Key(float, 0.32, "m", "CoM apex height in the first flight (Table 3); "
                               "\"free\": within l0 + [apex_above_l0_min, apex_above_l0_max]",
                               lo=0.0, lo_open=True, optional=True, free=True),
            "apex_above_l0_min": Key(float, 0.01, "m", "apex >= l0 + this (seed eq. 24)"),
            "apex_above_l0_max": Key(float, 0.10, "m", "apex <= l0 + this (seed eq. 24)"),
            "apex_phase": Key(int, None, doc="index in the sequence of the flight whose apex is "
                              "constrained (default: the first flight)", lo=0, optional=True),
            "duration_min": Key(float, 0.005, "s", "lower bound of every phase duration", lo=0.0,
                                lo_open=True),
            "duration_max": Key(float, 2.0, "s", "upper bound of every phase duration", lo=0.0, lo_open=True),
            "clearance": Key(bool, True, doc="airborne feet stay above the terrain"),
            "symmetric": Key(bool, False, doc="equal durations of phase j and j + n/2 (mirrored half "
                             "strides, e.g. a symmetrical pace)"),
            "escape_limit": Key(bool, False, doc="take-off speed |v_CoM| <= the body's escape velocity"),
            "mu_margin": Key(float, 1.0, "-", "friction margin: every stance foot's ground force uses at most "
                             "mu_margin * mu of the friction cone", lo=0.0, lo_open=True, hi=1.0),
            "normal_force_min": Key(float, 0.0, "-", "least normal ground force on each stance foot inside its "
                                    "stance (see normal_force_edge), as a fraction of the weight m_t g",
                                    lo=0.0, hi=5.0),
            "normal_force_edge": Key(float, 0.2, "-", "fraction of a contact phase next to the leg's "
                                     "touchdown and next to its lift-off (where the leg force must go to zero) "
                                     "left out of normal_force_min",
                                     lo=0.0, hi=0.45),
            "clearance_height": Key(float, 0.0, "m", "with gait.clearance: an airborne foot stays at or above "
                                    "clearance_height * 4 s (1 - s) above the terrain, s the fraction of its "
                                    "swing (lift-off to touchdown) elapsed", lo=0.0),
        },
        "environment": {
            "body": Key(str, "Earth", doc="celestial body (spacegaits bodies; any case)"),
            "gravity": Key(float, None, "m/s^2", "g overriding the body's", lo=0.0, lo_open=True,
                           optional=True),
            "slope": Key(float, 0.0, "deg", ("lateral ground inclination omega" if coronal else
                                             "ground inclination phi (uphill positive)"), lo=-45.0, hi=45.0),
            "soil": Key(str, "rigid", doc="ground: rigid, the seed's demonstration soil (Fig. 9: K = 30000, "
                        "B = 22500, n = 1.5) or the [soil] table; linearised under half the weight and put "
                        "in series with the leg (spec contact.md)", choices=SOIL_NAMES),
        },
        "soil": {
            "K": Key(float, 30000.0, "N/m^n", "custom soil stiffness (Hunt-Crossley)", lo=0.0, lo_open=True),
            "B": Key(float, 22500.0, "N s/m^(n+1)", "custom soil damping", lo=0.0),
            "n": Key(float, 1.5, "-", "custom soil exponent", lo=0.0, lo_open=True),
        },
        "actuators": {
            "torque_max": Key(float, 30.0, "N m", "bound on |tau| of each hip", lo=0.0, lo_open=True),
            "use_max": Key(float, 1.0, "-", "fraction of the limit the gait may use: |tau| <= use_max * "
                           "torque_max", lo=0.0, lo_open=True, hi=1.0),
            "passive": Key(bool, False, doc="tau = 0 (a passive gait; the cost is then 0)"),
        },
        "transcription": {
            "method": Key(str, "collocation", doc="transcription", choices=("collocation",)),
            "scheme": Key(str, "radau", doc="collocation points", choices=("radau", "legendre")),
            "degree": Key(int, 4, doc="collocation degree", lo=1, hi=5),
            "intervals": Key(int, 8, doc="mesh intervals per phase", lo=1, hi=500),
            "flight_intervals": Key(int, None, doc="mesh intervals of the flight phases (default: "
                                    "transcription.intervals)", lo=1, hi=500, optional=True),
        },
        "checks": {
            "state_tolerance": Key(float, 1e-4, "m, rad, m/s, rad/s", "max state error of the "
                                   "re-integration of every phase", lo=0.0, lo_open=True),
            "energy_tolerance": Key(float, 1e-7, "-", "relative drift of T + V in a passive phase "
                                    "(c = 0, tau = 0) integrated from the gait's state", lo=0.0, lo_open=True),
            "force_tolerance": Key(float, 1e-3, "-", "most negative stance leg force on the dense "
                                   "re-integrated grid, relative to the weight", lo=0.0, lo_open=True),
            "max_refinements": Key(int, 3, doc="mesh refinements (the failing phases' worst intervals split) while the "
                                   "re-integration error is too large", lo=0, hi=10),
            "max_intervals": Key(int, 40, doc="largest mesh per phase", lo=1, hi=1000),
        },
        "solver": {
            "max_iter": Key(int, 1000, doc="IPOPT iterations per solve", lo=1),
            "tol": Key(float, 1e-8, doc="IPOPT tolerance", lo=0.0, lo_open=True),
            "starts": Key(int, 1, doc="multistart: number of initial guesses", lo=1, hi=1000),
            "seed": Key(int, 0, doc="seed of the multistart's random initial guesses", lo=0),
            "compile": SCHEMA["solver"]["compile"],
        },
        "search": SEARCH_TABLE,
    }


#: The seed's body box (9 kg, 0.25 m wide, 0.10 m high): its roll inertia [kg m^2].
_ROLL_INERTIA = 9.0 * (0.25**2 + 0.10**2) / 12.0
#: One 3D leg: half a planar VLeg (mass [kg], inertia of a 0.15 m rod [kg m^2]).
_LEG_MASS_3D = 0.31


def _quadruped_3d_schema() -> dict[str, dict[str, Key]]:
    """Problem-file keys of the 3D quadruped: the sagittal file's tables with one body of three
    inertias, four legs (each half a planar VLeg: mass, inertia, stiffness, damping, torque), a
    half body width and the 3D contact sequences."""
    schema = {table: dict(keys) for table, keys in _quadruped_schema("quadruped_sagittal").items()}
    schema[""]["model"] = Key(str, "quadruped_3d", doc="robot model", choices=MODELS)
    schema[""]["cost"] = Key(str, "J1", doc=schema[""]["cost"].doc + "; in 3D J2 is degenerate (hip torques at "
                             "zero joint speed cost nothing): use J1 or J3", choices=QUADRUPED_COSTS)
    schema["robot"] = {
        "body_mass": Key(float, 9.0, "kg", "body mass m (Table 3)", lo=0.0, lo_open=True),
        "roll_inertia": Key(float, _ROLL_INERTIA, "kg m^2", "body roll inertia I_roll (chosen: 9 kg box "
                            "0.25 m x 0.10 m, the coronal model's)", lo=0.0, lo_open=True),
        "pitch_inertia": Key(float, 0.56, "kg m^2", "body pitch inertia I_pitch (Table 3)", lo=0.0, lo_open=True),
        "yaw_inertia": Key(float, 0.56 + _ROLL_INERTIA, "kg m^2", "body yaw inertia I_yaw (chosen: I_roll + "
                           "I_pitch)", lo=0.0, lo_open=True),
        "leg_mass": Key(float, _LEG_MASS_3D, "kg", "mass of one leg m_l (half the VLeg's 0.62; 0 = massless legs)",
                        lo=0.0),
        "leg_inertia": Key(float, _LEG_MASS_3D * 0.15**2 / 12.0, "kg m^2", "one leg's inertia about its CoM, "
                           "normal to it (chosen: 0.15 m rod)", lo=0.0),
        "leg_com": Key(float, 0.075, "m", "hip to leg CoM l_l (chosen)", lo=0.0),
        "damping": Key(float, 5.0, "N s/m", "one leg's viscous damping c (half the VLeg's 10)", lo=0.0),
        "friction": Key(float, 0.8, "-", "Coulomb friction coefficient mu (friction pyramid |F_x|, |F_y| <= "
                        "mu F_n)", lo=0.0, lo_open=True),
        "half_width": Key(float, 0.125, "m", "CoM-to-hip distance across the body w (chosen: half a 0.25 m "
                          "body width, the coronal model's v)", lo=0.0, lo_open=True),
    }
    design = schema["design"]
    design["k"] = Key(float, 2100.0, "N/m", "one leg's k when fixed; initial guess when free (half the VLeg's "
                      "4200 of seed 5.4.3)", lo=0.0, lo_open=True)
    design["k_min"] = Key(float, 50.0, "N/m", "lower bound of one leg's k (half seed eq. 24)", lo=0.0, lo_open=True)
    design["k_max"] = Key(float, 10000.0, "N/m", "upper bound of one leg's k (half seed eq. 24)", lo=0.0,
                          lo_open=True)
    for var in ("k", "l0", "d"):
        design[f"{var}_mode"] = Key(str, "fixed", doc=design[f"{var}_mode"].doc, choices=("fixed", "free"))
    design["l0"] = Key(float, 0.30, "m", "l0 when fixed; initial guess when free (seed 5.4.3)", lo=0.0, lo_open=True)
    design["d"] = Key(float, 0.25, "m", "d when fixed; initial guess when free (Table 3)", lo=0.0, lo_open=True)
    schema["environment"]["soil"] = Key(str, "rigid", doc=schema["environment"]["soil"].doc.replace(
        "half the weight", "a quarter of the weight"), choices=SOIL_NAMES)
    gait = schema["gait"]
    gait["sequence"] = Key(list, "bound", doc="contact phases of one stride: a named sequence or a list of phases "
                           "named by the feet in contact (flight, LH, LH_RF, ..., LH_LF_RH_RF: feet LH, LF, RH, RF "
                           "in that order, joined by _)", choices=QUADRUPED_SEQUENCES["quadruped_3d"])
    gait["symmetric"] = Key(bool, False, doc="equal durations of phase j and j + n/2: the second half stride is "
                            "the first mirrored (left-right: trot, pace; fore-aft: bound)")
    gait["guess"] = Key(str, "default", doc="first guess of the multistart: 'default' the SLIP-like guess; "
                        "'sagittal' the optimum of the sagittal equivalent (each VLeg a pair of these legs: twice "
                        "their mass, inertia, stiffness, damping and torque bound; pitch inertia I_pitch) on the "
                        "same mesh, solved first and mapped onto the 3D robot (left-right symmetric), with IPOPT's warm-start "
                        "options; needs a sequence of pair phases flight, LH_RH, LF_RF, LH_LF_RH_RF (bound, pronk)",
                        choices=("default", "sagittal"))
    schema["actuators"]["torque_max"] = Key(float, 15.0, "N m", "bound on |tau| of each hip motor (two per "
                                            "leg: fore-aft and sideways; half the VLeg's 30)", lo=0.0,
                                            lo_open=True)
    return schema


QUADRUPED_SCHEMAS: dict[str, dict[str, dict[str, Key]]] = {m: _quadruped_schema(m) for m in QUADRUPED_MODELS}


def schema_for(model: str) -> dict[str, dict[str, Key]]:
    """The problem-file keys of ``model`` (:data:`SCHEMA` for the biped)."""
    if model == "biped":
        return SCHEMA
    if model in QUADRUPED_SCHEMAS:
        return QUADRUPED_SCHEMAS[model]
    raise InputError("schema", "model", model, SCHEMA[""]["model"].allowed())


def _check_quadruped(source: str, values: dict, model: str) -> None:
    get_body(values["environment"]["body"], source=source, key="environment.body")
    for var in ("k", "l0", "d"):
        _pair(source, values, "design", f"{var}_min", f"{var}_max")
        ds = values["design"]
        if ds[f"{var}_mode"] == "free" and not ds[f"{var}_min"] <= ds[var] <= ds[f"{var}_max"]:
            raise InputError(source, f"design.{var}", ds[var], f"within [design.{var}_min, design.{var}_max] = "
                             f"[{ds[f'{var}_min']:g}, {ds[f'{var}_max']:g}] when design.{var}_mode = 'free'")
    _pair(source, values, "gait", "speed_min", "speed_max", strict=True)
    _pair(source, values, "gait", "duration_min", "duration_max", strict=True)
    _pair(source, values, "gait", "apex_above_l0_min", "apex_above_l0_max")
    g = values["gait"]
    if model != "quadruped_coronal" and g["speed"] is not None and not g["speed_min"] <= g["speed"] <= g["speed_max"]:
        raise InputError(source, "gait.speed", g["speed"],
                         f"within [gait.speed_min, gait.speed_max] = [{g['speed_min']:g}, {g['speed_max']:g}]"
                         " m/s, or \"free\"")
    ds = values["design"]
    lo = (ds["l0_min"] if ds["l0_mode"] == "free" else ds["l0"]) + g["apex_above_l0_min"]
    hi = (ds["l0_max"] if ds["l0_mode"] == "free" else ds["l0"]) + g["apex_above_l0_max"]
    if g["apex_height"] is not None and not lo - 1e-12 <= g["apex_height"] <= hi + 1e-12:
        raise InputError(source, "gait.apex_height", g["apex_height"],
                         f"within l0 + [gait.apex_above_l0_min, gait.apex_above_l0_max] = [{lo:g}, {hi:g}] m, "
                         "or \"free\"")
    if g["clearance_height"] > 0.0 and not g["clearance"]:
        raise InputError(source, "gait.clearance_height", g["clearance_height"],
                         "0 when gait.clearance = false (a clearance height needs the clearance constraint)")
    tr = values["transcription"]
    largest = max(tr["intervals"], tr["flight_intervals"] or 0)
    if values["checks"]["max_intervals"] < largest:
        raise InputError(source, "checks.max_intervals", values["checks"]["max_intervals"],
                         f">= the initial intervals per phase = {largest}")
