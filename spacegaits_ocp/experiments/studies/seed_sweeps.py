"""The seed's quadruped studies (seed 001 section 5.4.3, Figs. 12-19) as optimised strides.

Four parts of ``spacegaits study``, each a set of sweeps (:func:`~spacegaits_ocp.experiments.sweep.run_sweep`,
a continuation along the swept value) around the seed's setting (:data:`SWEEP_PROBLEM` with
m = 9.22 kg: k 4200 N/m, l0 0.30 m, d 0.25 m, bound at 1 m/s, apex 0.32 m, Earth, 0 deg):

- ``gravity`` (Fig. 12): the bodies a bound can walk on (:data:`GRAVITY_BODIES`) x stiffness;
- ``slope_stiffness`` (Fig. 13): Earth, stiffness at three slopes;
- ``relative_stiffness`` (Figs. 14-16): the gravity study's cases against r = k l0 / (M g)
  (M the total mass, as summary.json's ``design.relative_stiffness_r``), with the contour view;
- ``design_parameters`` (Figs. 17-19): d, l0, body mass, gravity, speed and apex height, one at a
  time.

Each point is the optimised stride; with ``simulate = N`` also the Hildebrand values of its
``spacegaits simulate`` run (N strides, no return map), beside them with the difference.  Writes
``RESULTS/<study>.csv``, ``.md``, ``.png`` (``relative_stiffness`` also ``_contour.png``) and
``RESULTS/trends.md`` (:mod:`.seed_trends`) from every study found on disk.  Cases in
``RESULTS/<study>_cases/<panel>/`` (read back on a rerun).
"""

from __future__ import annotations

import json
import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.bodies import get_body
from spacegaits_ocp.experiments.studies.common import fmt, read_rows, say
from spacegaits_ocp.experiments.sweep import Setting, cases, chains, run_sweep, write_csv
from spacegaits_ocp.shipped import resolve_problem

#: The seed 5.4.3 design, fixed (a few seconds per solve) ...
SWEEP_PROBLEM = "problems/quadruped_earth_bound_fixed.toml"
#: ... with the body mass of the seed's sweeps (Fig. 12 settings: m = 9.22 kg).
SWEEP_CHANGES = {"robot.body_mass": 9.22}
#: Stiffnesses [N/m] of the gravity and slope studies, in chain order: from the stiff end down
#: (a cold start at low gravity and low k takes minutes; at high k seconds).
K_GRID = (8500.0, 7000.0, 5600.0, 4200.0, 3300.0, 2500.0, 1800.0)
#: The bodies of ``spacegaits bodies`` a bound can walk on.  Left out: Jupiter (reference only, no
#: surface), Itokawa (escape velocity 0.2 m/s, below the 1 m/s of the gait), Eros (g = 0.006
#: m/s^2: a 0.32 m apex bound at 1 m/s would fly for metres between touchdowns), and Europa
#: (g within 3 % of Titan's: a duplicate column of the grid).
GRAVITY_BODIES = ("Earth", "Mars", "Moon", "Titan")
#: Slopes of Fig. 13 [deg] (the seed does not give its three values).
SLOPES = (0.0, 5.0, 10.0)

#: The labels of the keys in tables and plots.
LABELS = {"design.k": "k [N/m]", "environment.body": "body", "environment.slope": "slope [deg]",
          "design.d": "d [m]", "design.l0": "l0 [m]", "robot.body_mass": "m [kg]",
          "environment.gravity": "g [m/s^2]", "gait.speed": "speed [m/s]", "gait.apex_height": "apex [m]",
          "r": "r = k l0 / (M g)"}


@dataclass(frozen=True)
class Panel:
    """One sweep of a study: its settings (the last is the chain key), the key that colours its
    dots, the key (or None) whose values get one marker shape each, and further problem changes
    of its cases (or None)."""

    name: str
    settings: tuple
    colour: str
    marker: str | None = None
    changes: dict | None = None

    @property
    def keys(self) -> list[str]:
        return [s.key for s in self.settings]


@dataclass(frozen=True)
class Study:
    """One part: its figure(s) of the seed, title and panels; ``cases_of``: the study whose case
    directories it reads (relative_stiffness: gravity's)."""

    name: str
    figure: str
    title: str
    panels: tuple
    cases_of: str | None = None

    @property
    def cases_name(self) -> str:
        return self.cases_of or self.name


_BODIES_PANEL = Panel("bodies", (Setting("environment.body", GRAVITY_BODIES), Setting("design.k", K_GRID)),
                      colour="design.k", marker="environment.body")

STUDIES = {
    "gravity": Study("gravity", "Fig. 12", "gravity and leg stiffness", (_BODIES_PANEL,)),
    "slope_stiffness": Study("slope_stiffness", "Fig. 13", "ground inclination and leg stiffness (Earth)", (
        Panel("slopes", (Setting("environment.slope", SLOPES), Setting("design.k", K_GRID)),
              colour="design.k", marker="environment.slope"),)),
    "relative_stiffness": Study("relative_stiffness", "Figs. 14-16", "relative stiffness r = k l0 / (M g)",
                                (Panel("bodies", _BODIES_PANEL.settings, colour="r", marker="environment.body"),),
                                cases_of="gravity"),
    "design_parameters": Study("design_parameters", "Figs. 17-19", "design, environment and desired values", (
        Panel("hip_distance", (Setting("design.d", (0.20, 0.22, 0.24, 0.25, 0.26, 0.28, 0.30)),), "design.d"),
        Panel("leg_length", (Setting("design.l0", (0.30, 0.29, 0.28, 0.27, 0.26, 0.25, 0.24)),), "design.l0"),
        Panel("gravity", (Setting("environment.gravity", (12.0, 9.81, 8.0, 6.0, 3.71, 2.5, 1.62)),),
              "environment.gravity"),
        # the body mass is compiled into the interval kernels: a new C compile per mass, minutes on a
        # shared machine, against seconds of interpreted evaluation for this panel's six solves
        Panel("body_mass", (Setting("robot.body_mass", (7.0, 8.0, 9.22, 10.5, 12.0, 13.5)),), "robot.body_mass",
              changes={"solver.compile": "never"}),
        Panel("speed", (Setting("gait.speed", (0.6, 0.8, 1.0, 1.2, 1.4, 1.7, 2.0)),), "gait.speed"),
        Panel("apex_height", (Setting("gait.apex_height", (0.32, 0.33, 0.34, 0.35, 0.36, 0.38, 0.40)),),
              "gait.apex_height"),
    )),
}
#: The parts, in the order of ``spacegaits study --help``.
SWEEP_PARTS = tuple(STUDIES)


def sweep_base(changes: dict | None = None):
    """:data:`SWEEP_PROBLEM` with :data:`SWEEP_CHANGES` (and ``changes``, e.g. a coarse mesh)."""
    return problem_file.load(resolve_problem(SWEEP_PROBLEM)).with_changes({**SWEEP_CHANGES, **(changes or {})})


def with_grid(study: Study, grid: dict) -> Study:
    """``study`` with some keys' values replaced (``{key: values}``; a reduced grid for tests)."""
    panels = tuple(Panel(p.name, tuple(Setting(s.key, tuple(grid.get(s.key, s.values))) for s in p.settings),
                         p.colour, p.marker, p.changes) for p in study.panels)
    return Study(study.name, study.figure, study.title, panels, study.cases_of)


# --------------------------------------------------------------------------- simulation
def simulate_case(case_dir: str, strides: int) -> dict:
    """The Hildebrand values of ``spacegaits simulate CASE --strides N --no-return-map --no-plots``
    (``CASE/simulation/simulation.json``, read back when it holds the same number of strides and
    is newer than the case's summary.json)."""
    case = Path(case_dir)
    out = case / "simulation"
    file = out / "simulation.json"
    if file.is_file() and file.stat().st_mtime >= (case / "summary.json").stat().st_mtime:
        old = json.loads(file.read_text())
        if old.get("strides_requested") == strides:
            return _sim_values(old)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from spacegaits_ocp.models.quadruped_reference import reference_from_record
    from spacegaits_ocp.records.quadruped import load_result
    from spacegaits_ocp.simulate.quadruped.files import write_simulation
    from spacegaits_ocp.simulate.quadruped.run import simulate_reference
    from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings

    try:
        record = load_result(case)
        reference = reference_from_record(record)
        res = simulate_reference(reference, None, SimulationSettings(strides=strides, return_map=False))
        summary = write_simulation(res, reference, out, extra={"result_dir": str(case)}, plots=False)
    except Exception as err:  # noqa: BLE001 -- a simulation that raises is a failed point, not a failed study
        return {"sim_strides": 0, "sim_stopped_because": f"error: {type(err).__name__}: {err}".splitlines()[0]}
    return _sim_values(summary)


def _sim_values(s: dict) -> dict:
    df = s.get("duty_factor")
    vals = [v for v in (df.values() if isinstance(df, dict) else [df]) if isinstance(v, (int, float))]
    pr = s.get("phase_relationship")
    return {"sim_strides": s.get("strides_completed"), "sim_stopped_because": s.get("stopped_because"),
            "sim_gait": s.get("gait"), "sim_duty_factor": sum(vals) / len(vals) if vals else None,
            "sim_phase_relationship": pr if isinstance(pr, (int, float)) else None}


# --------------------------------------------------------------------------- the rows of a study
def gravity_of(values: dict) -> float:
    """g [m/s^2] of a case: environment.gravity, else its body's."""
    g = values.get("environment.gravity")
    return float(g) if isinstance(g, (int, float)) else get_body(values.get("environment.body") or "Earth").g


def point_row(study: Study, panel: Panel, base, row: dict) -> dict:
    """One row of ``<study>.csv`` from a row of the panel's sweep.csv (failed cases too)."""
    values = {f"{t}.{k}": v for t, keys in base.values.items() for k, v in keys.items() if t}
    values.update({k: row[k] for k in panel.keys if k in row})
    g = gravity_of(values)
    k, l0 = float(values["design.k"]), float(values["design.l0"])
    total = float(values["robot.body_mass"]) + 2 * float(values["robot.leg_mass"])
    out = {"study": study.name, "panel": panel.name, "case": row.get("case"),
           **{key: values[key] for key in panel.keys},
           "g": g, "k": k, "l0": l0, "d": values["design.d"], "m": values["robot.body_mass"],
           "speed": values["gait.speed"], "apex": values["gait.apex_height"], "slope": values["environment.slope"],
           "r": k * l0 / (total * g),
           "success": bool(row.get("success")), "reason": row.get("reason") or row.get("status") or "",
           "cost": row.get("seed"), "iterations": row.get("iterations_total"),
           "gait_class": row.get("gait_class"), "duty_factor": row.get("mean_duty_factor"),
           "phase_relationship": row.get("phase_relationship")}
    return out


def _diff(a, b):
    return b - a if isinstance(a, (int, float)) and isinstance(b, (int, float)) else None


def run_study(name: str, results: Path = Path("results/sweeps"), workers: int = 1, solve: bool = True,
              simulate: int = 0, progress=print, changes: dict | None = None, grid: dict | None = None) -> list[dict]:
    """Solve (or read back) one study's sweeps, simulate its solved cases (``simulate`` strides,
    0: none), write ``<study>.csv``, ``.md``, ``.png`` and ``trends.md``; returns the rows.

    ``changes`` (problem changes for every case, e.g. a coarse mesh) and ``grid`` (``{key:
    values}``) are for reduced runs; they go into the case directories like any value.
    """
    from spacegaits_ocp.experiments.studies.seed_trends import write_trends
    from spacegaits_ocp.plots.sweep import plot_relative_stiffness_contour, plot_study_hildebrand

    study = with_grid(STUDIES[name], grid or {})
    results = Path(results)
    base = sweep_base(changes)
    rows: list[dict] = []
    outs = [results / f"{study.cases_name}_cases" / p.name for p in study.panels]
    if solve and workers > 1 and len(study.panels) > 1:  # one chain per panel: the panels side by side
        with ProcessPoolExecutor(max_workers=min(workers, len(outs))) as pool:
            futs = [pool.submit(_solve_panel, _panel_base(base, p), p, out, 1, progress)
                    for p, out in zip(study.panels, outs)]
            for f in futs:
                f.result()
    elif solve:
        for p, out in zip(study.panels, outs):
            _solve_panel(_panel_base(base, p), p, out, workers, progress)
    for panel, out in zip(study.panels, outs):
        sweep_rows = _panel_rows(panel, out)
        panel_rows = [point_row(study, panel, base, r) for r in sweep_rows]
        if simulate:
            dirs = {r["case"]: str(out / "cases" / c.name) for r in panel_rows for c in cases(list(panel.settings))
                    if c.index == r["case"]}
            todo = [r for r in panel_rows if r["success"] and r["case"] in dirs]
            say(progress, f"{study.name}/{panel.name}: simulating {len(todo)} case(s), {simulate} strides each")
            if workers > 1 and len(todo) > 1:
                with ProcessPoolExecutor(max_workers=workers) as pool:
                    sims = list(pool.map(simulate_case, [dirs[r["case"]] for r in todo], [simulate] * len(todo)))
            else:
                sims = [simulate_case(dirs[r["case"]], simulate) for r in todo]
            for r, s in zip(todo, sims):
                r.update(s)
                r["d_duty_factor"] = _diff(r["duty_factor"], s.get("sim_duty_factor"))
                r["d_phase_relationship"] = _diff(r["phase_relationship"], s.get("sim_phase_relationship"))
        rows += panel_rows
    write_csv(rows, results / f"{study.name}.csv")
    (results / f"{study.name}.md").write_text(study_markdown(study, rows, simulate))
    plot_study_hildebrand(rows, [], results / f"{study.name}.png", panels=_plot_panels(study, rows),
                          title=f"{study.figure} of seed 001: {study.title}")
    if study.name == "relative_stiffness":
        plot_relative_stiffness_contour(rows, results / "relative_stiffness_contour.png")
    write_trends(results)
    return rows


def _panel_base(base, panel: Panel):
    return base.with_changes(panel.changes) if panel.changes else base


def _solve_panel(base, panel: Panel, out: Path, workers: int, progress) -> None:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    run_sweep(base, list(panel.settings), out, workers=workers, chain=panel.keys[-1], progress=progress)


def _panel_rows(panel: Panel, out: Path) -> list[dict]:
    """The panel's sweep.csv rows; a case with no row (never reached) is a failed row."""
    have = {r["case"]: r for r in (read_rows(out / "sweep.csv") if (out / "sweep.csv").is_file() else [])}
    rows = []
    for group in chains(list(panel.settings), panel.keys[-1]):
        for c in group:
            rows.append(have.get(c.index) or {"case": c.index, **c.changes, "success": False,
                                               "reason": "not solved (no result on disk)"})
    return sorted(rows, key=lambda r: tuple(_order(r.get(k)) for k in panel.keys))


def _order(v):
    return (0, v, "") if isinstance(v, (int, float)) else (1, 0.0, str(v))


def _plot_panels(study: Study, rows: list[dict]) -> list[dict]:
    out = []
    for panel in study.panels:
        colour = "r" if panel.colour == "r" else panel.colour
        out.append({"title": panel.name.replace("_", " "), "colour_label": LABELS.get(colour, colour),
                    "log": colour == "r",
                    "points": [{"duty_factor": r["duty_factor"], "phase_relationship": r["phase_relationship"],
                                "value": r[colour], "group": (str(r[panel.marker]) if panel.marker else ""),
                                "success": r["success"], "sim_duty_factor": r.get("sim_duty_factor"),
                                "sim_phase_relationship": r.get("sim_phase_relationship")}
                               for r in rows if r["panel"] == panel.name],
                    "group_label": LABELS.get(panel.marker, "") if panel.marker else ""})
    return out


# --------------------------------------------------------------------------- markdown
def _pct(v) -> str:
    return "-" if not isinstance(v, (int, float)) or not math.isfinite(v) else f"{100 * v:.1f}"


def _dpct(v) -> str:
    return "-" if not isinstance(v, (int, float)) or not math.isfinite(v) else f"{100 * v:+.1f}"


def study_markdown(study: Study, rows: list[dict], simulate: int) -> str:
    """``<study>.md``: the setting, then one table per panel (failed cases as FAILED)."""
    sim = bool(simulate) and any("sim_strides" in r for r in rows)
    lines = [f"# {study.figure} of seed 001: {study.title}", "",
             f"Generated by `spacegaits study {study.name}`; do not edit by hand. Each point is the optimised "
             f"stride of {SWEEP_PROBLEM} (seed 5.4.3 design: k 4200 N/m, l0 0.30 m, d 0.25 m, bound at 1 m/s, "
             "apex 0.32 m, Earth, 0 deg) with robot.body_mass = 9.22 kg and the values below, solved as a "
             "continuation along the last swept key (`spacegaits sweep --chain`; order "
             + "; ".join(f"{p.keys[-1]}: {', '.join(fmt(v) for v in p.settings[-1].values)}" for p in study.panels)
             + "). Duty factor (mean over fore and hind) and phase relationship in % of the stride; "
             "r = k l0 / (M g) with M the total mass (body + two virtual legs, 10.46 kg at the seed setting). "
             "The seed's pronk / bound border: phase relationship 3 %."
             + (f" `sim`: the `spacegaits simulate` run of the stride ({simulate} strides, no return map; the "
                "values of its steady strides), `d`: simulated minus optimised, percentage points." if sim else
                " Not simulated (run with `--simulate N` for the simulated values)."), ""]
    if study.cases_of:
        lines += [f"The cases are those of the `{study.cases_of}` study ({study.cases_of}_cases/).", ""]
    for panel in study.panels:
        prow = [r for r in rows if r["panel"] == panel.name]
        ok = sum(r["success"] for r in prow)
        lines += [f"## {panel.name.replace('_', ' ')} ({ok}/{len(prow)} converged)", ""]
        head = [LABELS.get(k, k) for k in panel.keys] + ["g [m/s^2]", "r", "result", "gait", "cost",
                                                          "duty [%]", "PR [%]"]
        if sim:
            head += ["sim strides", "sim gait", "sim duty [%]", "d duty", "sim PR [%]", "d PR"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in prow:
            cells = [fmt(r[k]) if isinstance(r[k], float) else str(r[k]) for k in panel.keys]
            cells += [fmt(r["g"]), fmt(r["r"], 3), "ok" if r["success"] else f"FAILED ({r['reason']})",
                      str(r["gait_class"] or "-"), fmt(r["cost"]), _pct(r["duty_factor"]),
                      _pct(r["phase_relationship"])]
            if sim:
                if "sim_strides" in r:
                    stop = r.get("sim_stopped_because")
                    cells += [f"{r['sim_strides']}" + ("" if stop == "completed" else f" ({stop})"),
                              str(r.get("sim_gait") or "-"), _pct(r.get("sim_duty_factor")),
                              _dpct(r.get("d_duty_factor")), _pct(r.get("sim_phase_relationship")),
                              _dpct(r.get("d_phase_relationship"))]
                else:
                    cells += ["not simulated"] + ["-"] * 5
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["The seed's trends, measured: trends.md.", ""]
    return "\n".join(lines)


def read_study_rows(results: Path, name: str) -> list[dict] | None:
    """The rows of ``RESULTS/<name>.csv`` (None when the study has not been run)."""
    path = Path(results) / f"{name}.csv"
    return read_rows(path) if path.is_file() else None
