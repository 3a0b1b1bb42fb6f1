"""Ground-contact laws as CasADi Functions (spec ``contact.md``, seed 001 section 3.4).

Depth ``x`` [m] and its rate ``xdot`` [m/s] are positive into the ground; the
normal force ``F`` [N] is positive when the ground pushes the body out.

Every law is a :class:`casadi.Function` with the same named signature, so the
simulator and the optimiser can swap laws without knowing which one they hold::

    inputs : x, xdot, x_m, K, B, n, lambda_c, lambda_r      (all scalars)
    output : F

A law ignores the inputs it does not use (they are structurally absent from its
expression graph).  Every input defaults to NaN, so forgetting one that a law
*does* use gives NaN rather than a silently wrong force.

* Kelvin-Voigt (seed eq. 13): ``F = K x + B xdot`` (K [N/m], B [N s/m]).  It
  jumps at the start and end of contact and can turn negative (the ground
  pulls); the raw value is reported unless ``clip=True`` is asked for.
* Hunt-Crossley (eq. 14): ``F = K x^n + B xdot x^n`` (K [N/m^n],
  B [N s/m^(n+1)], n [-], usually 3/2).
* Shape deformation (eq. 15-18), for impact number i::

      compression (xdot >= 0): F = lambda_c K x^n + B xdot x^n
      restitution (xdot <  0): F = lambda_r K x^n + B xdot x^n - K x_m^n (lambda_r - lambda_c)

  with ``x_m`` the depth at maximum compression; the constant term makes F
  continuous at ``x_m``.  Contact ends where F = 0, at the final depth ``x_e``
  (without damping ``x_e = x_m (1 - lambda_c/lambda_r)^(1/n)``).

All laws give ``F = 0`` out of contact (``x < 0``).

The module also holds :class:`Soil` (parameters, validation, soil memory over
repeated impacts on one spot, seed eq. 19-21), the series equivalent stiffness
and damping of a leg on a soil (seed 3.4.5) and the Coulomb friction cone.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import casadi as ca

from spacegaits_ocp.errors import InputError

#: Law names accepted by :func:`contact_law` (and by ``spacegaits contact --law``).
LAW_NAMES: tuple[str, ...] = ("hunt-crossley", "kelvin-voigt", "shape-deformation")

#: Names of the inputs shared by every contact-law Function, in order.
LAW_INPUTS: tuple[str, ...] = ("x", "xdot", "x_m", "K", "B", "n", "lambda_c", "lambda_r")

#: Soil-memory laws of :class:`Soil` (seed eq. 19 and eq. 20-21).
MEMORY_LAWS: tuple[str, ...] = ("none", "eq19", "eq20")

_NAN = float("nan")


# --------------------------------------------------------------------------- laws
def _symbols() -> dict[str, ca.SX]:
    return {name: ca.SX.sym(name) for name in LAW_INPUTS}


def _function(name: str, s: Mapping[str, ca.SX], force: ca.SX, clip: bool) -> ca.Function:
    if clip:
        force = ca.fmax(force, 0)
        name = f"{name}_clipped"
    return ca.Function(
        name,
        [s[k] for k in LAW_INPUTS],
        [force],
        list(LAW_INPUTS),
        ["F"],
        {"default_in": [_NAN] * len(LAW_INPUTS)},
    )


def _in_contact(s: Mapping[str, ca.SX], expr: ca.SX) -> ca.SX:
    """``expr`` where x >= 0, else 0 (no contact, no force).

    At x = 0 exactly the law itself is returned, so Kelvin-Voigt shows its jump
    ``B xdot`` at touchdown and at the end of contact.
    """
    return ca.if_else(s["x"] >= 0, expr, 0)


def _hc_spring_damper(s: Mapping[str, ca.SX], stiffness_ratio: ca.SX) -> ca.SX:
    xn = ca.fmax(s["x"], 0) ** s["n"]
    return stiffness_ratio * s["K"] * xn + s["B"] * s["xdot"] * xn


def kelvin_voigt(clip: bool = False) -> ca.Function:
    """Kelvin-Voigt law ``F = K x + B xdot`` (seed eq. 13).

    Uses inputs ``x`` [m], ``xdot`` [m/s], ``K`` [N/m], ``B`` [N s/m].

    Parameters
    ----------
    clip : bool
        ``False`` (default): report the raw force, negative where the ground
        would pull.  ``True``: return ``max(F, 0)``.

    Returns
    -------
    casadi.Function
        ``F = f(x, xdot, x_m, K, B, n, lambda_c, lambda_r)`` [N]; 0 for x < 0.
    """
    s = _symbols()
    return _function("kelvin_voigt", s, _in_contact(s, s["K"] * s["x"] + s["B"] * s["xdot"]), clip)


def hunt_crossley(clip: bool = False) -> ca.Function:
    """Hunt-Crossley law ``F = K x^n + B xdot x^n`` (seed eq. 14).

    Uses inputs ``x`` [m], ``xdot`` [m/s], ``K`` [N/m^n], ``B`` [N s/m^(n+1)],
    ``n`` [-].  The force turns negative only where ``xdot < -K/B``.

    Parameters
    ----------
    clip : bool
        ``True`` returns ``max(F, 0)``.

    Returns
    -------
    casadi.Function
        Shared signature (see the module docstring), output ``F`` [N].
    """
    s = _symbols()
    return _function("hunt_crossley", s, _in_contact(s, _hc_spring_damper(s, 1)), clip)


def shape_deformation_compression(clip: bool = False) -> ca.Function:
    """Compression branch of the shape-deformation law (seed eq. 15, xdot >= 0).

    ``F = lambda_c K x^n + B xdot x^n``; uses ``x, xdot, K, B, n, lambda_c``.
    """
    s = _symbols()
    return _function("shape_deformation_compression", s,
                     _in_contact(s, _hc_spring_damper(s, s["lambda_c"])), clip)


def _restitution_expr(s: Mapping[str, ca.SX]) -> ca.SX:
    xmn = ca.fmax(s["x_m"], 0) ** s["n"]
    return _hc_spring_damper(s, s["lambda_r"]) - s["K"] * xmn * (s["lambda_r"] - s["lambda_c"])


def shape_deformation_restitution(clip: bool = False) -> ca.Function:
    """Restitution branch of the shape-deformation law (seed eq. 15-16, xdot < 0).

    ``F = lambda_r K x^n + B xdot x^n - K x_m^n (lambda_r - lambda_c)``; uses
    every input.  Negative for ``x < x_e`` (where the seed ends the contact).
    """
    s = _symbols()
    return _function("shape_deformation_restitution", s, _in_contact(s, _restitution_expr(s)), clip)


def shape_deformation(clip: bool = False) -> ca.Function:
    """Shape-deformation law of the seed, both branches (eq. 15-17).

    The branch follows the sign of ``xdot``: compression for ``xdot >= 0``,
    restitution (with the depth ``x_m`` at maximum compression) for
    ``xdot < 0``.  With ``lambda_c = lambda_r = 1`` it is Hunt-Crossley.  A
    simulator should rather integrate each branch separately
    (:class:`ContactLaw`) and switch at the maximum-compression event.
    """
    s = _symbols()
    compression = _hc_spring_damper(s, s["lambda_c"])
    force = ca.if_else(s["xdot"] >= 0, compression, _restitution_expr(s))
    return _function("shape_deformation", s, _in_contact(s, force), clip)


@dataclass(frozen=True)
class ContactLaw:
    """A normal-contact law, split into its compression and restitution branches.

    Attributes
    ----------
    name : str
        One of :data:`LAW_NAMES`.
    force : casadi.Function
        The whole law (branch by the sign of ``xdot`` where it has two).
    compression : casadi.Function
        Law while the depth grows (xdot >= 0), up to maximum compression.
    restitution : casadi.Function
        Law after maximum compression (uses ``x_m``).
    clip : bool
        Whether the Functions return ``max(F, 0)``.
    ends_at_zero_force : bool
        ``True`` where the law defines the end of contact as F = 0 (shape
        deformation, eq. 18, or any clipped law); otherwise contact lasts
        until the depth returns to 0 and pulling force is reported.
    """

    name: str
    force: ca.Function
    compression: ca.Function
    restitution: ca.Function
    clip: bool
    ends_at_zero_force: bool


def contact_law(name: str, clip: bool = False, source: str = "command line",
                key: str = "--law") -> ContactLaw:
    """The :class:`ContactLaw` called ``name`` (one of :data:`LAW_NAMES`).

    Raises
    ------
    InputError
        For an unknown name (``source`` and ``key`` name where it came from).
    """
    if name == "kelvin-voigt":
        f = kelvin_voigt(clip)
        return ContactLaw(name, f, f, f, clip, clip)
    if name == "hunt-crossley":
        f = hunt_crossley(clip)
        return ContactLaw(name, f, f, f, clip, clip)
    if name == "shape-deformation":
        return ContactLaw(name, shape_deformation(clip), shape_deformation_compression(clip),
                          shape_deformation_restitution(clip), clip, True)
    raise InputError(source, key, name, "one of " + ", ".join(LAW_NAMES))


def final_depth_undamped(x_m: float, n: float, lambda_c: float, lambda_r: float) -> float:
    """Final depth ``x_e = x_m (1 - lambda_c/lambda_r)^(1/n)`` [m] of an undamped impact (eq. 18)."""
    return x_m * (1.0 - lambda_c / lambda_r) ** (1.0 / n)


# --------------------------------------------------------------------------- friction
def friction_cone() -> ca.Function:
    """Coulomb friction cone ``|F_t| <= mu F_n`` as two smooth constraints.

    Returns
    -------
    casadi.Function
        ``(F_t [N], F_n [N], mu [-]) -> (upper, lower, ratio)`` with
        ``upper = mu F_n - F_t`` and ``lower = mu F_n + F_t`` (both >= 0 inside
        the cone; an optimiser constrains them) and ``ratio = |F_t| / F_n``
        (the value a simulator reports when the foot slips; inf for F_n <= 0).
    """
    ft, fn, mu = ca.SX.sym("F_t"), ca.SX.sym("F_n"), ca.SX.sym("mu")
    ratio = ca.if_else(fn > 0, ca.fabs(ft) / ca.fmax(fn, 1e-300), ca.inf)
    return ca.Function("friction_cone", [ft, fn, mu], [mu * fn - ft, mu * fn + ft, ratio],
                       ["F_t", "F_n", "mu"], ["upper", "lower", "ratio"])


# --------------------------------------------------------------------------- soil
@dataclass(frozen=True)
class SpotState:
    """State of one spot of ground between impacts (soil memory, seed eq. 19-21).

    Attributes
    ----------
    impact : int
        Number (1-based) of the next impact on this spot.
    lambda_c, lambda_r : float
        Shape-deformation ratios [-] that impact will use.
    surface : float
        Depth [m] of the ground surface below its original level (positive
        into the ground); the next impact starts there.
    """

    impact: int
    lambda_c: float
    lambda_r: float
    surface: float = 0.0

    @property
    def elastic(self) -> bool:
        """``True`` when lambda_c = lambda_r: plain Hunt-Crossley, no permanent set (eq. 21)."""
        return self.lambda_c == self.lambda_r


@dataclass(frozen=True)
class Soil:
    """Normal and tangential contact parameters of a soil.

    Attributes
    ----------
    K : float
        Stiffness, > 0 [N/m^n] (N/m for Kelvin-Voigt).
    B : float
        Damping, >= 0 [N s/m^(n+1)] (N s/m for Kelvin-Voigt).
    n : float
        Exponent of the depth, > 0 [-] (3/2 Hertzian); unused by Kelvin-Voigt.
    lambda_c : float
        Shape-deformation ratio in compression, > 0 [-].
    lambda_r : float
        Shape-deformation ratio in restitution, >= lambda_c [-] (eq. 17).
    mu : float
        Coulomb friction coefficient, >= 0 [-].
    memory : str
        How the ratios change over repeated impacts on one spot:
        ``"none"`` (unchanged), ``"eq19"`` (lambda_c = 1, lambda_r
        non-decreasing) or ``"eq20"`` (lambda_c(i+1) = lambda_r(i)).
        ``"eq19"`` and ``"eq20"`` need lambda_c = 1 (the first impact).
    growth : float
        Factor >= 1 [-] on lambda_r from one impact to the next
        (``lambda_r(i+1) = min(growth lambda_r(i), lambda_max)``).
    lambda_max : float
        Cap on lambda_r [-], >= lambda_r; once reached under ``"eq20"`` the
        soil stops compacting: lambda_c = lambda_r from then on (eq. 21).
    """

    K: float
    B: float
    n: float = 1.5
    lambda_c: float = 1.0
    lambda_r: float = 1.0
    mu: float = 0.6
    memory: str = "none"
    growth: float = 1.0
    lambda_max: float = math.inf

    def __post_init__(self):
        self.validate()

    # ---------------------------------------------------------------- validation
    def validate(self, source: str = "soil", prefix: str = "") -> None:
        """Check every field; raise :class:`InputError` naming ``prefix + field``."""

        def bad(key: str, allowed: str):
            raise InputError(source, prefix + key, getattr(self, key), allowed)

        for f in fields(self):
            if f.name == "memory":
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                bad(f.name, "a number")
            if math.isnan(v) or (math.isinf(v) and f.name != "lambda_max"):
                bad(f.name, "a finite number")
        if not self.K > 0:
            bad("K", "a stiffness > 0 [N/m^n]")
        if not self.B >= 0:
            bad("B", "a damping >= 0 [N s/m^(n+1)]")
        if not self.n > 0:
            bad("n", "an exponent > 0 (3/2 for Hertzian contact)")
        if not self.lambda_c > 0:
            bad("lambda_c", "a ratio > 0")
        if not self.lambda_r >= self.lambda_c:
            bad("lambda_r", f"a ratio >= lambda_c = {self.lambda_c!r} (seed eq. 17)")
        if not self.mu >= 0:
            bad("mu", "a friction coefficient >= 0")
        if self.memory not in MEMORY_LAWS:
            bad("memory", "one of " + ", ".join(repr(m) for m in MEMORY_LAWS))
        if self.memory != "none" and self.lambda_c != 1:
            bad("lambda_c", f"1 with memory = {self.memory!r} (the first impact has lambda_c = 1)")
        if not self.growth >= 1:
            bad("growth", "a factor >= 1 (lambda_r never decreases)")
        if not self.lambda_max >= self.lambda_r:
            bad("lambda_max", f"a cap >= lambda_r = {self.lambda_r!r}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, object], source: str, prefix: str = "") -> Soil:
        """Build a soil from a table (e.g. a TOML section), rejecting unknown keys.

        Parameters
        ----------
        data : mapping
            Keys among the field names; ``K`` and ``B`` are required.
        source : str
            File name (or ``"command line"``) for error messages.
        prefix : str
            Prefix of the keys in messages, e.g. ``"soil."``.
        """
        names = [f.name for f in fields(cls)]
        for key in data:
            if key not in names:
                raise InputError(source, prefix + str(key), data[key], "one of " + ", ".join(names))
        for key in ("K", "B"):
            if key not in data:
                raise InputError(source, prefix + key, None, "a value (required)")
        try:
            return cls(**data)  # type: ignore[arg-type]
        except InputError as err:
            raise InputError(source, prefix + err.key, err.value, err.allowed) from None

    # ---------------------------------------------------------------- memory
    def spot(self) -> SpotState:
        """State of a fresh spot, before its first impact."""
        return SpotState(1, float(self.lambda_c), float(self.lambda_r), 0.0)

    def after_impact(self, spot: SpotState, final_depth: float) -> SpotState:
        """State of ``spot`` after an impact that ended at ``final_depth``.

        Parameters
        ----------
        spot : SpotState
            State before the impact.
        final_depth : float
            Depth x_e [m] where the impact ended, measured from the surface
            the impact started on; the surface moves down by it.

        Returns
        -------
        SpotState
            Ratios of the next impact by the memory law, and the new surface.
        """
        lc, lr = spot.lambda_c, spot.lambda_r
        if self.memory == "none":
            new_c, new_r = lc, lr
        elif self.memory == "eq19":
            new_c, new_r = 1.0, min(self.growth * lr, self.lambda_max)
        else:  # eq20: the compacted soil keeps its restitution stiffness
            new_c = lr
            new_r = lr if spot.elastic else min(self.growth * lr, self.lambda_max)
        return SpotState(spot.impact + 1, new_c, new_r, spot.surface + max(final_depth, 0.0))

    def memory_sequence(self, count: int) -> list[SpotState]:
        """The ratios of impacts 1..count on one spot (surfaces left at 0)."""
        out = [self.spot()]
        while len(out) < count:
            out.append(self.after_impact(out[-1], 0.0))
        return out[:count]

    def with_lambdas(self, spot: SpotState) -> Soil:
        """This soil with the ratios of ``spot`` (and no memory) for one impact."""
        return replace(self, lambda_c=spot.lambda_c, lambda_r=spot.lambda_r, memory="none",
                       growth=1.0, lambda_max=math.inf)

    def law_inputs(self) -> dict[str, float]:
        """Soil inputs of the contact-law Functions: ``K, B, n, lambda_c, lambda_r``."""
        return {"K": float(self.K), "B": float(self.B), "n": float(self.n),
                "lambda_c": float(self.lambda_c), "lambda_r": float(self.lambda_r)}


# --------------------------------------------------------------------------- equivalent
def series(a, b):
    """Two springs (or two dampers) in series: ``a b / (a + b)``.

    Works on floats, numpy arrays and CasADi expressions.  For floats an
    infinite member drops out (``series(a, inf) = a``) and ``series(0, 0) = 0``.
    """
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isinf(a):
            return float(b)
        if math.isinf(b):
            return float(a)
        if a + b == 0:
            return 0.0
        return a * b / (a + b)
    return a * b / (a + b)


@dataclass(frozen=True)
class EquivalentContact:
    """Leg and ground compliance lumped into one spring-damper (seed 3.4.5).

    Attributes
    ----------
    k : float
        Equivalent stiffness [N/m].
    c : float
        Equivalent damping [N s/m].
    regime : str
        ``"leg"`` (ground much stiffer), ``"ground"`` (ground much softer) or
        ``"series"`` (similar), by the stiffness ratio against ``ratio``.
    """

    k: float
    c: float
    regime: str


def equivalent_contact(k_leg: float, c_leg: float, k_ground: float, c_ground: float,
                       rule: str = "series", ratio: float = 10.0) -> EquivalentContact:
    """Equivalent stiffness and damping of a leg standing on a compliant ground.

    Parameters
    ----------
    k_leg, k_ground : float
        Leg and (linearised) ground stiffness [N/m]; ``inf`` for rigid.
    c_leg, c_ground : float
        Leg and ground damping [N s/m]; ``inf`` for a rigid damper.
    rule : str
        ``"series"``: always ``k = k_leg k_g / (k_leg + k_g)`` (likewise c),
        which has the seed's limits built in.  ``"regimes"``: the seed's three
        cases literally, the leg's values if ``k_ground >= ratio k_leg``, the
        ground's if ``k_leg >= ratio k_ground``, else series.
    ratio : float
        Stiffness ratio [-] that counts as "much stiffer", > 1.
    """
    if rule not in ("series", "regimes"):
        raise InputError("equivalent_contact", "rule", rule, "'series' or 'regimes'")
    if not ratio > 1:
        raise InputError("equivalent_contact", "ratio", ratio, "a ratio > 1")
    for key, v in (("k_leg", k_leg), ("c_leg", c_leg), ("k_ground", k_ground), ("c_ground", c_ground)):
        if not v >= 0:
            raise InputError("equivalent_contact", key, v, "a value >= 0 (inf for rigid)")
    if k_ground >= ratio * k_leg:
        regime = "leg"
    elif k_leg >= ratio * k_ground:
        regime = "ground"
    else:
        regime = "series"
    if rule == "regimes" and regime == "leg":
        return EquivalentContact(float(k_leg), float(c_leg), regime)
    if rule == "regimes" and regime == "ground":
        return EquivalentContact(float(k_ground), float(c_ground), regime)
    return EquivalentContact(float(series(k_leg, k_ground)), float(series(c_leg, c_ground)), regime)


@dataclass(frozen=True)
class LinearisedGround:
    """A Hunt-Crossley soil linearised at its static depth under a load.

    Attributes
    ----------
    depth : float
        Static depth ``x_s = (F/K)^(1/n)`` [m].
    k : float
        Tangent stiffness ``dF/dx = n K x_s^(n-1)`` [N/m].
    c : float
        Damping ``B x_s^n`` [N s/m].
    """

    depth: float
    k: float
    c: float


def linearise_ground(soil: Soil, load: float) -> LinearisedGround:
    """Linear spring and damper equivalent to ``soil`` under a static ``load`` [N] (> 0).

    This is how a Hunt-Crossley soil enters :func:`equivalent_contact` (whose
    stiffnesses are linear, N/m).
    """
    if not load > 0:
        raise InputError("linearise_ground", "load", load, "a force > 0 [N]")
    x = (load / (soil.lambda_c * soil.K)) ** (1.0 / soil.n)
    return LinearisedGround(x, soil.n * soil.lambda_c * soil.K * x ** (soil.n - 1.0), soil.B * x ** soil.n)
