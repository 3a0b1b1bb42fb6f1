"""The seed's quadruped trends (spec ``quadruped.md``, "Seed results to compare against") measured
on the studies of :mod:`.seed_sweeps`: ``RESULTS/trends.md``.

Each trend is a swept value x and a Hildebrand value y (mean duty factor or phase relationship)
over the converged cases of one study panel.  Its measure is Spearman's rank correlation rho(x, y)
(:func:`spearman`); it *holds* when rho has the seed's sign and |rho| >= :data:`STRONG`, *holds
weakly* with the seed's sign below that, and *does not hold* otherwise (no change of y: rho
undefined).  The hip-distance trend ("barely changes the gait") holds when y moves by less than
:data:`FLAT_LIMIT` (percentage points) between the first and last d and over the whole range, on
both axes.  With simulated values (``--simulate``) the same measure on them is shown beside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: |rho| from which a trend of the seed's sign "holds" (not only "weakly").
STRONG = 0.7
#: The seed's bound on the hip-distance change of both Hildebrand values [fraction of a stride].
FLAT_LIMIT = 0.04
DF, PR = "duty_factor", "phase_relationship"
NAMES = {DF: "mean duty factor", PR: "phase relationship"}


@dataclass(frozen=True)
class Trend:
    """One seed trend: the statement, where it is measured (study, panel, x column), the
    Hildebrand value y and the expected sign (+1, -1; 0: no change)."""

    statement: str
    study: str
    panel: str
    x: str
    y: str
    sign: int
    figure: str
    within: str | None = None


TRENDS = (
    Trend("As gravity increases, the mean duty factor increases (bodies)", "gravity", "bodies", "g", DF, +1,
          "Fig. 12", within="k"),
    Trend("As leg stiffness increases, the mean duty factor decreases (bodies)", "gravity", "bodies", "k", DF, -1,
          "Fig. 12", within="environment.body"),
    Trend("As ground inclination increases, the phase relationship increases", "slope_stiffness", "slopes",
          "slope", PR, +1, "Fig. 13", within="k"),
    Trend("As leg stiffness increases, the mean duty factor decreases (slopes)", "slope_stiffness", "slopes",
          "k", DF, -1, "Fig. 13", within="environment.slope"),
    Trend("As r increases, the legs stay on the ground for less time", "relative_stiffness", "bodies", "r", DF,
          -1, "Figs. 14-16"),
    Trend("Hip-joint distance barely changes the duty factor (< 4 %)", "design_parameters", "hip_distance", "d",
          DF, 0, "Fig. 17a"),
    Trend("Hip-joint distance barely changes the phase relationship (< 4 %)", "design_parameters",
          "hip_distance", "d", PR, 0, "Fig. 17a"),
    Trend("Longer legs raise the mean duty factor", "design_parameters", "leg_length", "l0", DF, +1, "Fig. 17b"),
    Trend("More gravity raises the mean duty factor", "design_parameters", "gravity", "g", DF, +1, "Fig. 18a"),
    Trend("More body mass raises the mean duty factor", "design_parameters", "body_mass", "m", DF, +1,
          "Fig. 18b"),
    Trend("Higher desired speed lowers the mean duty factor", "design_parameters", "speed", "speed", DF, -1,
          "Fig. 19a"),
    Trend("Higher desired speed raises the phase relationship", "design_parameters", "speed", "speed", PR, +1,
          "Fig. 19a"),
    Trend("Higher desired apex lowers the mean duty factor", "design_parameters", "apex_height", "apex", DF, -1,
          "Fig. 19b"),
)


def ranks(x) -> np.ndarray:
    """Ranks 1..n of ``x``, ties given their mean rank."""
    x = np.asarray(x, dtype=float)
    order = np.argsort(x, kind="mergesort")
    r = np.empty(len(x))
    r[order] = np.arange(1, len(x) + 1)
    for v in np.unique(x):
        tie = x == v
        r[tie] = r[tie].mean()
    return r


def spearman(x, y) -> float:
    """Spearman's rho: the Pearson correlation of the ranks (nan for fewer than 3 points or a
    constant x or y)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3:
        return math.nan
    rx, ry = ranks(x), ranks(y)
    if np.ptp(rx) == 0 or np.ptp(ry) == 0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


@dataclass(frozen=True)
class Measure:
    """A trend on one set of points (optimised or simulated); ``groups``: for a trend measured
    within the levels of a second swept value, ``{level: rho}`` (``rho`` is then their mean)."""

    n: int
    x: tuple
    y: tuple
    rho: float
    verdict: str
    groups: dict | None = None
    ends: dict | None = None

    @property
    def first_last(self) -> float | None:
        return self.y[-1] - self.y[0] if self.n >= 2 else None

    @property
    def spread(self) -> float | None:
        return max(self.y) - min(self.y) if self.n else None


def verdict(rho: float, sign: int, y) -> str:
    """holds / holds weakly / does not hold (see the module docstring)."""
    if sign == 0:
        if len(y) < 2:
            return "not measured"
        return "holds" if max(y) - min(y) < FLAT_LIMIT and abs(y[-1] - y[0]) < FLAT_LIMIT else "does not hold"
    if len(y) < 3:
        return "not measured"
    if not math.isfinite(rho):
        return "does not hold"
    if rho * sign >= STRONG:
        return "holds"
    return "holds weakly" if rho * sign > 0 else "does not hold"


def measure(trend: Trend, rows: list[dict], simulated: bool = False) -> Measure:
    """The trend over the panel's converged rows (``simulated``: its completed simulations),
    ordered by x."""
    ykey = ("sim_" + trend.y) if simulated else trend.y
    pts = sorted((float(r[trend.x]), float(r[ykey])) for r in rows
                 if r.get("panel") == trend.panel and r.get("success") in (True, "True")
                 and isinstance(r.get(ykey), (int, float)) and math.isfinite(r[ykey])
                 and (not simulated or r.get("sim_stopped_because") == "completed"))
    xs, ys = tuple(p[0] for p in pts), tuple(p[1] for p in pts)
    if trend.within is None:
        rho = spearman(xs, ys)
        return Measure(len(pts), xs, ys, rho, verdict(rho, trend.sign, ys))
    levels: dict = {}
    for r in rows:
        if r.get("panel") == trend.panel and r.get("success") in (True, "True") \
                and isinstance(r.get(ykey), (int, float)) and math.isfinite(r[ykey]) \
                and (not simulated or r.get("sim_stopped_because") == "completed"):
            levels.setdefault(r[trend.within], []).append((float(r[trend.x]), float(r[ykey])))
    groups = {lv: spearman([p[0] for p in v], [p[1] for p in v]) for lv, v in levels.items()}
    ends = {lv: (min(v)[1], max(v)[1]) for lv, v in levels.items()}
    finite = [v for v in groups.values() if math.isfinite(v)]
    rho = float(np.mean(finite)) if finite else math.nan
    return Measure(len(pts), xs, ys, rho, verdict(rho, trend.sign, ys if finite else ys[:2]), groups, ends)


def _p(v) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.1f}"


def _rho(v) -> str:
    return "undefined" if not math.isfinite(v) else f"{v:+.2f}"


def _rho_cell(m: Measure, within: str | None) -> str:
    if not m.groups:
        return _rho(m.rho)
    name = within.rpartition(".")[2]
    return (f"{_rho(m.rho)} (mean over {name}: "
            + ", ".join(f"{lv if isinstance(lv, str) else format(lv, 'g')} {_rho(v)}" for lv, v in m.groups.items())
            + ")")


def why(trend: Trend, m: Measure) -> str:
    """A reason for the verdict, from the numbers."""
    if m.n == 0:
        return "no converged case"
    lo, hi = min(m.y), max(m.y)
    what = NAMES[trend.y]
    if trend.sign == 0:
        return (f"{what} spans {_p(lo)}-{_p(hi)} % over d {_x(min(m.x))}-{_x(max(m.x))} m "
                f"(first to last {100 * m.first_last:+.1f} points)")
    if hi - lo < 0.005:
        return (f"{what} stays at {_p(lo)}-{_p(hi)} %: the optimised stride keeps the same footfall "
                "timing whatever the value")
    if m.ends:
        per = "; ".join(f"{lv if isinstance(lv, str) else _x(lv)}: {_p(a)} -> {_p(b)}"
                        for lv, (a, b) in m.ends.items())
        return (f"{what} from the lowest to the highest {trend.x} ({_x(min(m.x))} -> {_x(max(m.x))}) at each "
                f"{trend.within.rpartition('.')[2]}: {per} %")
    if m.verdict == "holds":
        return f"{what} goes {_p(m.y[0])} -> {_p(m.y[-1])} % over {trend.x} {_x(m.x[0])} -> {_x(m.x[-1])}"
    if math.isfinite(m.rho) and m.rho * trend.sign < 0:
        return (f"{what} goes {_p(m.y[0])} -> {_p(m.y[-1])} % over {trend.x} {_x(m.x[0])} -> {_x(m.x[-1])}: "
                "the other way")
    turn = int(np.argmax(m.y) if trend.sign > 0 else np.argmin(m.y))
    return (f"{what} goes {_p(m.y[0])} -> {_p(m.y[-1])} % over {trend.x} {_x(m.x[0])} -> {_x(m.x[-1])}, "
            f"not monotone (extreme {_p(m.y[turn])} % at {trend.x} = {_x(m.x[turn])})")


def context(trend: Trend, rows: list[dict]) -> str:
    """What else the panel shows when a trend does not hold: for the phase relationship its
    coupling to the duty factor, and how the cost moves over the swept value."""
    ok = sorted(((float(r[trend.x]), r) for r in rows if r.get("panel") == trend.panel
                 and r.get("success") in (True, "True") and isinstance(r.get(DF), (int, float))
                 and isinstance(r.get(PR), (int, float))), key=lambda p: p[0])
    if len(ok) < 3:
        return ""
    out = []
    if trend.y == PR:
        near = [r[PR] - r[DF] for _, r in ok if abs(r[PR] - r[DF]) < 0.05]
        if len(near) >= len(ok) / 2:
            out.append(f"in {len(near)} of {len(ok)} strides the fore pair touches down as the hind pair lifts "
                       f"off (PR - duty = {100 * min(near):+.1f} to {100 * max(near):+.1f} points), so the phase "
                       f"relationship follows the duty factor (rho(duty, PR) = "
                       f"{_rho(spearman([r[DF] for _, r in ok], [r[PR] for _, r in ok]))})")
    costs = [(x, r.get("cost")) for x, r in ok if isinstance(r.get("cost"), (int, float))]
    if costs:
        lo, hi = costs[0], costs[-1]
        at = [c for x, c in costs if x == lo[0]], [c for x, c in costs if x == hi[0]]
        out.append(f"the cost moves instead: {min(at[0]):.3g}-{max(at[0]):.3g} at {trend.x} = {_x(lo[0])}, "
                   f"{min(at[1]):.3g}-{max(at[1]):.3g} at {_x(hi[0])}")
    return "; ".join(out)


#: Why the optimised strides can differ from the seed's simulated motions (trends.md's notes).
NOTES = (
    ("The seed's dots are simulated motions of a fixed controller from fixed initial conditions; "
    "here each dot is the energy-optimal periodic stride at that setting (the controller, initial "
    "state and footfall timing re-optimised per point), so a trend that comes from the seed's "
    "controller rather than from the mechanics need not reappear."),
    ("The phase relationship is the fore pair's touchdown after the hind pair's, in % of the stride: a "
     "bound whose fore pair lands as the hind pair lifts off has a phase relationship close to its duty "
     "factor, one with a flight between the two stances up to 50 %; where a phase-relationship trend fails, "
     "the why column says which of the two the strides are."),
    ("environment.slope tilts gravity in the model's ground-normal coordinates (docs/problem_files.md): on "
     "rigid ground the level stride's footfall timing stays feasible uphill, and the hip torques pay for the "
     "climb (the cost column of slope_stiffness.md)."),
)


def write_trends(results: Path) -> Path:
    """``RESULTS/trends.md`` from the study CSVs on disk (a study not run yet: "not run")."""
    from spacegaits_ocp.experiments.studies.seed_sweeps import read_study_rows

    results = Path(results)
    data = {name: read_study_rows(results, name) for name in {t.study for t in TRENDS}}
    sim = any(any(isinstance(r.get("sim_duty_factor"), (int, float)) for r in rows or []) for rows in data.values())
    lines = ["# The seed's quadruped trends, measured", "",
             "Generated by `spacegaits study` (gravity, slope_stiffness, relative_stiffness, design_parameters); "
             "do not edit by hand. Seed 001 section 5.4.3 (spec quadruped.md, \"Seed results to compare "
             "against\"), each on the optimised strides of one study panel (converged cases only). rho: "
             "Spearman's rank correlation of the swept value and the Hildebrand value (where a second value is "
             "swept too, within each of its levels, and their mean); holds: rho of the "
             f"seed's sign with |rho| >= {STRONG}; holds weakly: the seed's sign, smaller |rho|; hip distance: "
             f"both values move by less than {100 * FLAT_LIMIT:g} percentage points (first to last d and over the "
             "range). Values in % of the stride."
             + (" sim: the same on the `spacegaits simulate` runs that completed their strides." if sim else
                " Not simulated (`--simulate N` adds the simulated values)."), "",
             "| seed trend | figure | study / panel | n | measured (x: y %) | rho | verdict |"
             + (" sim n | sim rho | sim verdict |" if sim else "") + " why |",
             "|---|---|---|---|---|---|---|" + ("---|---|---|" if sim else "") + "---|"]
    for t in TRENDS:
        rows = data.get(t.study)
        if rows is None:
            lines.append(f"| {t.statement} | {t.figure} | {t.study} / {t.panel} | - | not run | - | not run |"
                         + (" - | - | - |" if sim else "") + " - |")
            continue
        m = measure(t, rows)
        pts = _points(t, m)
        cells = [t.statement, t.figure, f"{t.study} / {t.panel}", str(m.n), pts, _rho_cell(m, t.within),
                 f"**{m.verdict}**"]
        if sim:
            s = measure(t, rows, simulated=True)
            cells += [str(s.n), _rho_cell(s, t.within), s.verdict]
        reason = why(t, m)
        if m.verdict in ("does not hold", "holds weakly"):
            more = context(t, rows)
            reason += f"; {more}" if more else ""
        cells.append(reason)
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", _r_range(data.get("relative_stiffness")), "", "## Notes", ""] + [f"- {n}" for n in NOTES] + [""]
    path = results / "trends.md"
    path.write_text("\n".join(lines))
    return path


def _x(v) -> str:
    return v if isinstance(v, str) else f"{v:.4g}"


def _points(t: Trend, m: Measure) -> str:
    """The measured values: each x (pooled over a second swept value: the range of y at each x;
    more than 8 distinct x: five of them, evenly through the sorted list)."""
    if m.n == 0:
        return "-"
    by: dict[float, list[float]] = {}
    for x, y in zip(m.x, m.y):
        by.setdefault(x, []).append(y)
    items = sorted(by.items())
    if len(items) > 8:
        items = [items[i] for i in np.linspace(0, len(items) - 1, 5).round().astype(int)]
    return "; ".join(f"{_x(x)}: {_p(min(v))}" + (f"-{_p(max(v))}" if len(v) > 1 else "") for x, v in items)


def _r_range(rows: list[dict] | None) -> str:
    if not rows:
        return "Relative stiffness: the relative_stiffness study has not been run."
    rs = [float(r["r"]) for r in rows if isinstance(r.get("r"), (int, float))]
    return (f"Relative stiffness r = k l0 / (M g) over the study's grid: {min(rs):.3g} to {max(rs):.3g} "
            "(seed: 4.59 to 84.58, with m = 9.22 kg; here M is the total mass, 10.46 kg at the seed setting). "
            "r rises with k at fixed g and falls with g at fixed k by its definition.")
