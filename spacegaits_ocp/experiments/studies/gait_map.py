"""The gait-selection map (issue #14 item 3; ``spacegaits study gait_map``).

For every body of ``spacegaits bodies`` that is not reference-only, at each speed of
:data:`SPEEDS` below its escape velocity (a body whose escape velocity is below all of them gets
:data:`ESCAPE_FRACTIONS` of it), every sagittal contact sequence of :data:`SEQUENCES` is solved
with the design free (:data:`GAIT_MAP_PROBLEM`, cost J2, the mechanical cost of transport) and the
sequences are ranked by J2 among the cases that succeeded (IPOPT success and the physical checks).
Each (body, sequence) is one chain along ascending speed, solved by continuation
(:func:`~spacegaits_ocp.experiments.sweep.run_sweep` with ``chain = "gait.speed"``): the first
speed from the file's cold start(s), each next one from its predecessor's stored solution and,
where that fails, from the file's cold start(s) too (``rescue``; the better kept).  The coronal
pace is left out (that model has no forward motion).

Per body (:func:`body_changes`): ``gait.duration_max`` scaled by sqrt(g_Earth / g) (flight times
grow as 1 / sqrt(g)) and ``gait.escape_limit`` where the escape velocity is below
:data:`ESCAPE_LIMIT_BELOW`.  Cases in ``RESULTS/gait_map_cases/<body>/`` (one sweep per body, read
back on a rerun); writes ``RESULTS/gait_map.csv``, ``gait_map.md`` and ``gait_map.png``
(RESULTS default results/sweeps/).  A case that failed is kept as failed; one that was never
solved (an interrupted run) as "not solved".
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.bodies import BODIES, CelestialBody, get_body
from spacegaits_ocp.experiments.studies.common import fmt, read_rows, say
from spacegaits_ocp.experiments.sweep import Setting, SweepInterrupted, run_sweep
from spacegaits_ocp.shipped import resolve_problem

#: The map's base problem (design free, J2, speed fixed per case, apex free, local search).
GAIT_MAP_PROBLEM = "problems/quadruped_gait_map.toml"
#: The sagittal contact sequences compared.
SEQUENCES = ("bound", "bound_double", "pronk")
#: The speeds [m/s] (each body: those below its escape velocity).
SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
#: A body whose escape velocity is below every speed of SPEEDS gets these fractions of it.
ESCAPE_FRACTIONS = (0.25, 0.5, 0.75)
#: gait.escape_limit (take-off speed <= escape velocity) on bodies with an escape velocity below
#: this [m/s]: the asteroids; elsewhere it could never bind.
ESCAPE_LIMIT_BELOW = 100.0
#: gait.duration_max of the base file at g_Earth [s]; scaled by sqrt(g_Earth / g) per body.
DURATION_MAX_EARTH = 2.0
#: The base file's gait.speed_min [m/s] (a fixed speed must lie above it) and the one of a body
#: whose speeds go below it (Itokawa; as problems/quadruped_itokawa_hop.toml).
BASE_SPEED_MIN, SPEED_MIN_LOW = 0.1, 0.01
#: The chain key.
CHAIN_KEY = "gait.speed"
#: A case that no run has solved yet.
NOT_SOLVED = "not solved"
#: The columns of gait_map.csv.
COLUMNS = ("body", "g", "escape_velocity", "speed", "sequence", "success", "rank", "winner", "J2", "J1",
           "k", "l0", "d", "stride_time", "apex_height", "duration_max", "escape_limit", "status", "reason",
           "start", "iterations_total", "wall_time_s")


def map_bodies() -> list[CelestialBody]:
    """The bodies of the map: every body of ``spacegaits bodies`` but the reference-only ones."""
    return [b for b in BODIES if not b.reference_only]


def body_speeds(body: CelestialBody, speeds=SPEEDS) -> tuple[float, ...]:
    """``speeds`` below the body's escape velocity; when none is, :data:`ESCAPE_FRACTIONS` of it
    (Itokawa, 0.2 m/s: 0.05, 0.1, 0.15 m/s)."""
    below = tuple(float(v) for v in speeds if v < body.escape_velocity)
    return below or tuple(round(f * body.escape_velocity, 12) for f in ESCAPE_FRACTIONS)


def body_changes(body: CelestialBody, speeds=SPEEDS) -> dict:
    """The per-body changes of the base problem: the body, ``gait.duration_max`` =
    DURATION_MAX_EARTH sqrt(g_Earth / g) (rounded up to 3 significant digits),
    ``gait.escape_limit`` below :data:`ESCAPE_LIMIT_BELOW` and, where the body's lowest speed is
    below the base file's ``gait.speed_min`` (0.1 m/s), ``gait.speed_min`` = SPEED_MIN_LOW."""
    scale = DURATION_MAX_EARTH * math.sqrt(1.0 / body.g_ratio)
    digits = 10 ** (math.floor(math.log10(scale)) - 2)
    out = {"environment.body": body.name, "gait.duration_max": float(math.ceil(scale / digits - 1e-9) * digits),
           "gait.escape_limit": body.escape_velocity < ESCAPE_LIMIT_BELOW}
    if min(body_speeds(body, speeds)) < BASE_SPEED_MIN:
        out["gait.speed_min"] = SPEED_MIN_LOW
    return out


@dataclass(frozen=True)
class MapCase:
    """One (body, speed, sequence) of the map.

    Attributes
    ----------
    body : str
    speed : float
        [m/s]
    sequence : str
    success : bool
        IPOPT success and every physical check.
    row : dict
        The case's row of its body's sweep.csv ({} when not solved).
    rank : int or None
        1 for the least J2 among the successful sequences at (body, speed), ...; None if failed.
    """

    body: str
    speed: float
    sequence: str
    success: bool
    row: dict
    rank: int | None = None

    @property
    def J2(self) -> float | None:
        v = self.row.get("J2")
        return v if isinstance(v, float) and math.isfinite(v) else None

    @property
    def solved(self) -> bool:
        return bool(self.row)

    @property
    def reason(self) -> str:
        if not self.row:
            return NOT_SOLVED
        return "" if self.success else str(self.row.get("reason") or self.row.get("status") or "failed")


def rank_cases(cases: list[MapCase]) -> list[MapCase]:
    """The cases with their rank by J2 among the successful ones of the same (body, speed)."""
    out = []
    groups: dict[tuple, list[MapCase]] = {}
    for c in cases:
        groups.setdefault((c.body, c.speed), []).append(c)
    ranks = {}
    for group in groups.values():
        ok = sorted((c for c in group if c.success and c.J2 is not None), key=lambda c: c.J2)
        ranks.update({id(c): i + 1 for i, c in enumerate(ok)})
    for c in cases:
        out.append(MapCase(c.body, c.speed, c.sequence, c.success, c.row, ranks.get(id(c))))
    return out


def winners(cases: list[MapCase]) -> dict[tuple[str, float], MapCase | None]:
    """``{(body, speed): the rank-1 case, or None when no sequence succeeded}``."""
    out: dict[tuple[str, float], MapCase | None] = {}
    for c in cases:
        out.setdefault((c.body, c.speed), None)
        if c.rank == 1:
            out[(c.body, c.speed)] = c
    return out


def _case_dir(results: Path, body: str) -> Path:
    return Path(results) / "gait_map_cases" / body.lower()


def _key(v: float) -> float:
    return round(float(v), 9)


def _read_body(out: Path) -> dict[tuple[str, float], dict]:
    """``{(sequence, speed): sweep.csv row}`` of a body's sweep (empty when it has none)."""
    path = out / "sweep.csv"
    if not path.is_file():
        return {}
    return {(str(r["gait.sequence"]), _key(r["gait.speed"])): r for r in read_rows(path)}


def csv_rows(cases: list[MapCase], grid: dict) -> list[dict]:
    """The rows of gait_map.csv (``grid``: {body: (CelestialBody, changes)})."""
    rows = []
    for c in cases:
        body, changes = grid[c.body]
        r = c.row
        rows.append({"body": c.body, "g": body.g, "escape_velocity": body.escape_velocity, "speed": c.speed,
                     "sequence": c.sequence, "success": c.success, "rank": c.rank, "winner": c.rank == 1,
                     "J2": r.get("J2"), "J1": r.get("J1"), "k": r.get("design.k"), "l0": r.get("design.l0"),
                     "d": r.get("design.d"), "stride_time": r.get("gait.stride_time"),
                     "apex_height": r.get("gait.apex_height"), "duration_max": changes["gait.duration_max"],
                     "escape_limit": changes["gait.escape_limit"],
                     "status": r.get("status") if r else NOT_SOLVED, "reason": c.reason,
                     "start": r.get("start"), "iterations_total": r.get("iterations_total"),
                     "wall_time_s": r.get("wall_time_s")})
    return rows


def write_map_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else f"{r[k]:.10g}" if isinstance(r[k], float) else r[k])
                        for k in COLUMNS})


def _runs(results: Path) -> list[dict]:
    path = Path(results) / "gait_map_cases" / "runs.json"
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return []


def _add_run(results: Path, elapsed: float, solved: int, workers: int) -> None:
    path = Path(results) / "gait_map_cases" / "runs.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_runs(results) + [{"elapsed_s": round(elapsed, 1), "solved": solved,
                                                   "workers": workers}], indent=1))


def findings(cases: list[MapCase], bounds: dict) -> list[str]:
    """The map in numbers: wins per sequence, and how often the optimal design sits at a bound
    (``bounds``: {"k": (min, max), ...} of the base problem)."""
    win = winners(cases)
    counts: dict[str, int] = {}
    for (body, speed), w in win.items():
        solved = any(c.solved for c in cases if c.body == body and c.speed == speed)
        label = w.sequence if w else ("none converged" if solved else "not solved")
        counts[label] = counts.get(label, 0) + 1
    lines = ["## Findings", "",
             "Cells won: " + ", ".join(f"{seq} {n}" for seq, n in sorted(counts.items(), key=lambda t: -t[1]))
             + f" (of {len(win)} cells).", ""]
    ok = [c for c in cases if c.success]
    at = []
    for name, (lo, hi) in bounds.items():
        vals = [c.row.get(f"design.{name}") for c in ok]
        vals = [v for v in vals if isinstance(v, float)]
        tol = 1e-3 * max(abs(hi), 1e-9)
        n_lo, n_hi = sum(abs(v - lo) <= tol for v in vals), sum(abs(v - hi) <= tol for v in vals)
        at.append(f"{name} at its lower bound {lo:g} in {n_lo}, at its upper bound {hi:g} in {n_hi}")
    if ok and at:
        lines += [f"The optimal design of the {len(ok)} successful cases: " + "; ".join(at)
                  + " (a design at a bound: the bound, not the physics, sets that optimum).", ""]
    return lines


def map_markdown(cases: list[MapCase], grid: dict, settings: dict, runs: list[dict]) -> str:
    """gait_map.md: the map (winner and J2 per cell), every case, what failed and why, the
    settings and the regeneration command with its wall time."""
    win = winners(cases)
    speeds = sorted({c.speed for c in cases})
    names = list(grid)
    n_ok = sum(c.success for c in cases)
    n_failed = sum(c.solved and not c.success for c in cases)
    n_open = sum(not c.solved for c in cases)
    lines = ["# Gait-selection map: the least mechanical cost of transport J2 by body and speed", "",
             ("Generated by `spacegaits study gait_map`; do not edit by hand. For every body of `spacegaits "
              "bodies` but the reference-only Jupiter and every speed below its escape velocity, each sagittal "
              f"contact sequence ({', '.join(settings['sequences'])}) is solved with the design (k, l0, d) free "
              f"and the apex free within l0 + [0.01, 0.10] m ({GAIT_MAP_PROBLEM}, cost J2) and ranked by J2 "
              "among the cases that succeeded (IPOPT success and every physical check). The coronal pace is "
              "left out: that model has no forward motion."), "",
             f"{len(cases)} cases: {n_ok} succeeded, {n_failed} failed, {n_open} not solved.", "",
             "## The map (winning sequence, its J2)", "",
             "| body | " + " | ".join(f"{v:g} m/s" for v in speeds) + " |",
             "|---|" + "---|" * len(speeds)]
    for name in names:
        cells = []
        for v in speeds:
            if (name, v) not in win:
                cells.append("")
                continue
            w = win[(name, v)]
            group = [c for c in cases if c.body == name and c.speed == v]
            if w is None:
                cells.append("not solved" if all(not c.solved for c in group) else "**none converged**")
            else:
                bad = sum(c.solved and not c.success for c in group)
                open_ = sum(not c.solved for c in group)
                notes = [f"{bad} failed"] * bool(bad) + [f"{open_} not solved"] * bool(open_)
                cells.append(f"**{w.sequence}** {fmt(w.J2)}" + (f" ({', '.join(notes)})" if notes else ""))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "An empty cell: the speed is not in that body's grid (at or above its escape velocity).", ""]
    lines += findings(cases, settings.get("bounds") or {})
    lines += ["## Every case", "",
              "| body | speed [m/s] | sequence | success | rank | J2 | J1 | k [N/m] | l0 [m] | d [m] | wall [s] | reason |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cases:
        r = c.row
        lines.append(f"| {c.body} | {c.speed:g} | {c.sequence} | {c.success if c.solved else '-'} | "
                     f"{c.rank or '-'} | {fmt(c.J2)} | {fmt(r.get('J1'))} | {fmt(r.get('design.k'))} | "
                     f"{fmt(r.get('design.l0'), 3)} | {fmt(r.get('design.d'), 3)} | {fmt(r.get('wall_time_s'), 3)} | "
                     f"{c.reason} |")
    failed = [c for c in cases if not c.success]
    lines += ["", "## What failed and why", ""]
    if not failed:
        lines.append("Every case succeeded.")
    else:
        reasons: dict[str, list[MapCase]] = {}
        for c in failed:
            reasons.setdefault(c.reason, []).append(c)
        for reason, group in sorted(reasons.items(), key=lambda t: -len(t[1])):
            by_body: dict[str, list[MapCase]] = {}
            for c in group:
                by_body.setdefault(c.body, []).append(c)
            if reason == NOT_SOLVED:
                where = ", ".join(f"{b} {len(g)}" for b, g in by_body.items())
            else:
                where = "; ".join(f"{b}: " + ", ".join(f"{c.sequence} {c.speed:g}" for c in g)
                                  for b, g in by_body.items())
            lines.append(f"- {reason} ({len(group)}): {where}")
    lines += ["", "## Settings", "",
              (f"Base problem {GAIT_MAP_PROBLEM}: design free (k in [100, 20000] N/m, l0 in [0.20, 0.40] m, d in "
               "[0.20, 0.30] m), cost J2, the speed fixed per case, the apex free within l0 + [0.01, 0.10] m, "
               "the file's mesh and checks (8 intervals per phase, Radau degree 4, up to 3 refinements), "
               "`search.method = \"local\"`: the file's multistart alone (one cold start), not the design search "
               "(a profile over k, minutes per case); the continuation along speed is this study's search."
               + (f" Further changes: {settings['changes']}." if settings.get("changes") else "")), "",
              (f"Continuation: each (body, sequence) is a chain along ascending speed (`spacegaits sweep` with "
               f"`--chain {CHAIN_KEY}`): the lowest speed from the file's cold start, each further speed from "
               "its predecessor's stored solution and, only where that solve fails, from the file's cold start "
               "too (the better kept: `start` in the csv says which won); the kept result, failed or not, is the "
               "next speed's start; after a case that raised, the next starts cold."), "",
              "| body | g [m/s^2] | escape velocity [m/s] | speeds [m/s] | gait.duration_max [s] | gait.escape_limit |",
              "|---|---|---|---|---|---|"]
    for name, (body, changes) in grid.items():
        sp = sorted({c.speed for c in cases if c.body == name})
        lines.append(f"| {name} | {body.g:.4g} | {body.escape_velocity:g} | {', '.join(f'{v:g}' for v in sp)} | "
                     f"{changes['gait.duration_max']:g} | {changes['gait.escape_limit']} |")
    lines += ["", (f"gait.duration_max = {DURATION_MAX_EARTH:g} s sqrt(g_Earth / g): flight times grow as 1 / sqrt(g). "
                   f"gait.escape_limit (take-off speed at most the escape velocity) where it is below "
                   f"{ESCAPE_LIMIT_BELOW:g} m/s. A body whose escape velocity is below every speed of the grid "
                   f"gets {', '.join(f'{f:g}' for f in ESCAPE_FRACTIONS)} of it"
                   + "".join(f"; {name}: gait.speed_min = {ch['gait.speed_min']:g} m/s (its speeds are below the "
                             f"file's {BASE_SPEED_MIN:g})" for name, (_, ch) in grid.items() if "gait.speed_min" in ch)
                   + "."), ""]
    total = sum(float(c.row.get("wall_time_s") or 0.0) for c in cases)
    elapsed = sum(r["elapsed_s"] for r in runs)
    workers = sorted({r["workers"] for r in runs})
    lines += ["## Regeneration", "",
              "    spacegaits study gait_map --workers 2",
              "",
              (f"Solve time of the cases {total / 60:.1f} min in all (the sum of their wall times); elapsed "
               f"{elapsed / 60:.1f} min over {len(runs)} run(s) that solved cases (--workers "
               f"{', '.join(str(w) for w in workers) or '-'}). Finished cases are read back from "
               "gait_map_cases/ on a rerun; `--no-solve` rewrites the csv, md and png from them."), ""]
    return "\n".join(lines)


def run_gait_map(results: Path = Path("results/sweeps"), workers: int = 1, solve: bool = True, progress=print,
                 bodies=None, speeds=SPEEDS, sequences=SEQUENCES, changes: dict | None = None,
                 starts: int | None = None) -> list[MapCase]:
    """Solve (or read back) the map and write gait_map.csv, .md and .png into ``results``.

    Parameters
    ----------
    results : path
    workers : int
        Chains solved at once (processes), within each body's sweep.
    solve : bool
        False: only rewrite the csv, md and png from the cases on disk.
    bodies : list of str, optional
        Default :func:`map_bodies`.
    speeds, sequences : tuple
        The grid (each body's speeds by :func:`body_speeds`).
    changes : dict, optional
        Further problem changes for every case (e.g. a coarse mesh for tests).
    starts : int, optional
        Override the file's multistart.

    Returns
    -------
    list of MapCase
        Every case of the grid, in body, speed, sequence order (failed and unsolved ones too).

    Raises
    ------
    SweepInterrupted
        After the csv, md and png of the finished cases are written.
    """
    from spacegaits_ocp.plots.study import plot_gait_map  # matplotlib only when the figure is drawn

    results = Path(results)
    base = problem_file.load(resolve_problem(GAIT_MAP_PROBLEM))
    chosen = [get_body(b) for b in bodies] if bodies is not None else map_bodies()
    grid = {b.name: (b, {**body_changes(b, speeds), **(changes or {})}) for b in chosen}
    for b in chosen:  # every case valid (a bad value raises here) before any is solved
        for seq in sequences:
            for v in body_speeds(b, speeds):
                base.with_changes({**grid[b.name][1], "gait.sequence": seq, CHAIN_KEY: v})
    stop = None
    clock, solved = time.perf_counter(), 0
    if solve:
        try:
            for b in chosen:
                problem = base.with_changes(grid[b.name][1], name=f"{base.name}_{b.name.lower()}")
                settings = [Setting("gait.sequence", tuple(sequences)), Setting(CHAIN_KEY, body_speeds(b, speeds))]
                say(progress, f"gait map: {b.name}, {len(sequences)} sequence(s) x speeds "
                              f"{', '.join(f'{v:g}' for v in body_speeds(b, speeds))} m/s")
                try:
                    out = run_sweep(problem, settings, _case_dir(results, b.name), workers=workers,
                                    starts=starts, progress=progress, chain=CHAIN_KEY, rescue=True)
                except SweepInterrupted as err:
                    stop = err
                    break
                solved += len(out.rows) - out.reused
        finally:  # an interrupted body's finished cases are counted by the next run
            if solved or stop is not None:
                _add_run(results, time.perf_counter() - clock, solved, workers)
    cases = []
    for b in chosen:
        stored = _read_body(_case_dir(results, b.name))
        for v in body_speeds(b, speeds):
            for seq in sequences:
                row = stored.get((seq, _key(v)), {})
                cases.append(MapCase(b.name, v, seq, bool(row.get("success")) if row else False, row))
    cases = rank_cases(cases)
    results.mkdir(parents=True, exist_ok=True)
    write_map_csv(csv_rows(cases, grid), results / "gait_map.csv")
    bounds = {v: (base["design"][f"{v}_min"], base["design"][f"{v}_max"]) for v in ("k", "l0", "d")}
    text = map_markdown(cases, grid, {"sequences": sequences, "changes": changes, "bounds": bounds}, _runs(results))
    (results / "gait_map.md").write_text(text)
    cells = {(name, v): (w.sequence if w else None, w.J2 if w else None,
                         sum(c.solved and not c.success for c in cases if c.body == name and c.speed == v),
                         any(c.solved for c in cases if c.body == name and c.speed == v))
             for (name, v), w in winners(cases).items()}
    plot_gait_map(cells, list(grid), tuple(sequences), results / "gait_map.png")
    if stop is not None:
        raise stop
    return cases
