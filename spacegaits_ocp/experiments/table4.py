"""The seed's Table 4 (quadruped design optima, Earth and Mars) beside this project's.

Regenerate ``results/quadruped/`` with one command::

    spacegaits table4 --solve

which solves every shipped ``quadruped_*`` problem into ``results/quadruped/<name>/``
(:func:`spacegaits_ocp.records.solve_and_write`, the default two figures per directory) and
then writes ``results/quadruped/table4.md`` and ``table4.csv`` from the Earth and Mars design
optima (``quadruped_earth_design``, ``quadruped_mars_design``) and ``gaits.md`` / ``gaits.csv``
(one line per solved problem: costs, design, gait, Hildebrand class).  Without
``--solve`` only the tables are rebuilt from the result directories already there.

Reading of the seed's rows in this formulation (spec ``quadruped.md``): the seed's
"initial conditions" xdot_0, y_0, thetadot_0 are a state at the apex of a flight (zero
vertical velocity, y_0 >= l0 + 0.01); here they are the body's forward speed, the system
CoM height and the body pitch rate at the apex of the constrained flight of the periodic
stride, so y_0 = h_des and xdot_0 is close to the mean speed xdot_des.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp import records
from spacegaits_ocp.records.common import read_summary
from spacegaits_ocp.shipped import problem_files

#: Seed 001, Table 4: (row, unit, Earth, Mars).
SEED_TABLE4 = [
    ("xdot_des", "m/s", 0.79, 0.96),
    ("h_des", "m", 0.33, 0.32),
    ("xdot_0", "m/s", 0.79, 0.52),
    ("y_0", "m", 0.34, 0.37),
    ("thetadot_0", "rad/s", 0.00, 0.19),
    ("k", "N/m", 5631.00, 6000.00),
    ("l0", "m", 0.27, 0.28),
    ("d", "m", 0.20, 0.25),
]
DESIGN_PROBLEMS = {"Earth": "quadruped_earth_design", "Mars": "quadruped_mars_design"}
#: The same problems with the design held at the seed's own Table 4 optimum.
SEED_DESIGN_PROBLEMS = {"Earth": "quadruped_earth_seed_design", "Mars": "quadruped_mars_seed_design"}
#: The command that regenerates the tables (named in their markdown).
REGENERATE = "spacegaits table4 --solve"


def apex_state(result_dir: Path) -> dict:
    """Body forward speed, system CoM height and pitch rate at the CoM's highest sample of
    the first flight phase in ``trajectory.csv``."""
    with open(Path(result_dir) / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    first, block = None, []
    for i, r in enumerate(rows):
        if r["phase"] == "flight":
            if first is None or i == first + len(block):
                first = i if first is None else first
                block.append(r)
        elif first is not None:
            break
    if not block:
        return {"xdot_0": None, "y_0": None, "thetadot_0": None}
    k = int(np.argmax([float(r["com_y"]) for r in block]))
    r = block[k]
    return {"xdot_0": float(r["x_dot"]), "y_0": float(r["com_y"]), "thetadot_0": float(r["theta_dot"])}


def project_row(result_dir: Path) -> dict:
    """Table 4 quantities of one solved design problem."""
    s = read_summary(result_dir)
    out = {"xdot_des": s["gait"]["speed"], "h_des": s["gait"]["apex_height"], "k": s["design"]["k"],
           "l0": s["design"]["l0"], "d": s["design"]["d"]}
    out.update(apex_state(result_dir))
    out["summary"] = s
    return out


def _fmt(v, unit):
    if v is None:
        return "-"
    return f"{v:.0f}" if unit == "N/m" else f"{v:.2f}"


def write_table4(results: Path) -> list[Path]:
    """``table4.md`` and ``table4.csv`` in ``results`` from the Earth and Mars result directories."""
    results = Path(results)
    ours = {}
    for body, name in DESIGN_PROBLEMS.items():
        d = results / name
        ours[body] = project_row(d) if (d / "summary.json").is_file() else None
    header = ["parameter", "unit", "seed Earth", "this project Earth", "seed Mars", "this project Mars"]
    rows = []
    for key, unit, e, m in SEED_TABLE4:
        rows.append([key, unit, _fmt(e, unit), _fmt(ours["Earth"][key] if ours["Earth"] else None, unit),
                     _fmt(m, unit), _fmt(ours["Mars"][key] if ours["Mars"] else None, unit)])
    extra = []
    for label, unit, get in (
        ("cost (mean abs tau)^2", "N^2 m^2", lambda s: s["costs"]["seed"]),
        ("J1", "N m s", lambda s: s["costs"]["J1"]),
        ("J2", "-", lambda s: s["costs"]["J2"]),
        ("J3", "-", lambda s: s["costs"]["J3"]),
        ("mean duty factor", "-", lambda s: s["hildebrand"]["mean_duty_factor"]),
        ("phase relationship", "-", lambda s: s["hildebrand"]["phase_relationship"]),
        ("gait class", "-", lambda s: s["hildebrand"]["label"]),
        ("success (IPOPT and checks)", "-", lambda s: s["success"]),
    ):
        vals = []
        for body in ("Earth", "Mars"):
            o = ours[body]
            v = get(o["summary"]) if o else None
            vals.append("-" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v)))
        extra.append([label, unit, "not given", vals[0], "not given", vals[1]])
    with open(results / "table4.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows + extra)
    lines = ["# Seed 001 Table 4 (design optimisation, bound) beside this project's optima", "",
             ("Problems: `problems/quadruped_earth_design.toml`, `problems/quadruped_mars_design.toml` "
             "(Table 3 robot, seed eq. 24 bounds, eq. 25 start, cost (time-mean of the summed |tau|)^2)."),
             f"Regenerate: `{REGENERATE}`.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows + extra]
    lines += ["", ("The seed's optimum comes from fmincon over 65-stride simulations with a PD leg "
              "controller; here the periodic stride itself is the decision variable (direct "
              "collocation), and xdot_0, y_0, thetadot_0 are read at the apex of the constrained "
              "flight (see `spacegaits_ocp/experiments/table4.py`).")]
    for body, name in DESIGN_PROBLEMS.items():
        lines += design_search_lines(body, ours[body], results / SEED_DESIGN_PROBLEMS[body])
    (results / "table4.md").write_text("\n".join(lines) + "\n")
    return [results / "table4.md", results / "table4.csv"]


def design_search_lines(body: str, ours: dict | None, seed_dir: Path) -> list[str]:
    """The k profile of a design problem (summary.json's ``search``), whether its cost falls
    monotonically to the k bound and which leg's torque makes it, and the seed's own design
    point solved here."""
    if ours is None or "search" not in ours["summary"]:
        return []
    s = ours["summary"]
    pts = [p for p in s["search"]["profile"] if p["success"]]
    failed = [p for p in s["search"]["profile"] if not p["success"]]
    out = ["", f"## {body}: the cost over k (design search, l0 and d free at each k)", "",
           ("| k [N/m] | seed cost [N^2 m^2] | l0 [m] | d [m] | mean \\|tau\\| rear [N m] | mean \\|tau\\| front [N m] "
           "| speed [m/s] |"), "|---|---|---|---|---|---|---|"]
    for p in s["search"]["profile"]:
        if not p["success"]:  # shown, not dropped
            out.append(f"| {p['k']:.0f} | failed ({p.get('status', 'no status')}) | | | | | |")
            continue
        tau = p.get("mean_abs_torque", {})
        out.append(f"| {p['k']:.0f} | {p['costs']['seed']:.4g} | {p['design']['l0']:.3f} | {p['design']['d']:.3f} "
                   f"| {tau.get('rear', float('nan')):.3g} | {tau.get('front', float('nan')):.3g} "
                   f"| {p['speed']:.3g} |")
    if len(pts) >= 2:
        cost = np.array([p["costs"]["seed"] for p in pts])
        falls = bool(np.all(np.diff(cost) <= 1e-9 * np.abs(cost[:-1]) + 1e-12))
        first, last = pts[0], pts[-1]
        drop = {leg: first["mean_abs_torque"][leg] - last["mean_abs_torque"][leg] for leg in first["mean_abs_torque"]}
        main = max(drop, key=drop.get)
        k_max = s["design"]["k"] >= 0.999 * max(p["k"] for p in s["search"]["profile"])
        active = {e["key"]: e["d_cost_d_value"] for e in s.get("active_constraints", {}).get("by_key", [])}
        where = (f"the {len(pts)} converged profile points ({len(failed)} failed: k = "
                 + ", ".join(f"{p['k']:.0f}" for p in failed) + " N/m)") if failed else "the profile"
        out += ["", (f"The seed cost {'falls monotonically' if falls else 'does not fall monotonically'} over "
                     f"{where}, from {first['costs']['seed']:.4g} at k = {first['k']:.0f} to {last['costs']['seed']:.4g} at "
                     f"k = {last['k']:.0f} N/m; the reported optimum has k = {s['design']['k']:.0f} N/m"
                     + (" (the bound design.k_max" + (f", d cost / d k_max = {active['design.k_max']:.3g} per N/m"
                                                       if "design.k_max" in active else "") + ")" if k_max else "")
                     + f". The cost is (the time-mean of the summed |tau|)^2; of its two terms the {main} hip's mean "
                     f"torque falls most with k ({first['mean_abs_torque'][main]:.3g} -> "
                     f"{last['mean_abs_torque'][main]:.3g} N m; the other "
                     + ", ".join(f"{leg} {first['mean_abs_torque'][leg]:.3g} -> {last['mean_abs_torque'][leg]:.3g} N m"
                                 for leg in drop if leg != main)
                     + "): a stiffer leg returns more of the stance energy by itself, so the hips push less.")]
    if (seed_dir / "summary.json").is_file():
        sd = read_summary(seed_dir)
        out += ["", (f"The seed's own design point (k = {sd['design']['k']:.0f} N/m, l0 = {sd['design']['l0']:.2f} m, "
                     f"d = {sd['design']['d']:.2f} m; `{seed_dir.name}`) costs {sd['costs']['seed']:.4g} here "
                     f"({'success' if sd['success'] else 'failed: ' + str(sd.get('reason'))}), against "
                     f"{s['costs']['seed']:.4g} at this project's optimum.")]
    return out


def write_gaits(results: Path) -> list[Path]:
    """One line per solved problem in ``results``: ``gaits.md`` and ``gaits.csv``."""
    results = Path(results)
    header = ["problem", "model", "body", "slope_deg", "sequence", "cost", "success", "seed", "J1", "J2", "J3",
              "k", "l0", "d", "speed", "apex", "stride_time", "mean_duty_factor", "phase_relationship", "gait",
              "iterations", "wall_s"]
    rows = []
    for d in sorted(p for p in results.iterdir() if (p / "summary.json").is_file()):
        s = read_summary(d)
        h = s["hildebrand"]
        rows.append([s["problem"], s["model"], s["environment"]["body"], s["environment"]["slope_deg"],
                     "-".join(s["gait"]["sequence"]), s["cost"], s["success"], s["costs"]["seed"],
                     s["costs"]["J1"], s["costs"]["J2"], s["costs"]["J3"], s["design"]["k"], s["design"]["l0"],
                     s["design"]["d"], s["gait"]["speed"], s["gait"]["apex_height"], s["gait"]["stride_time"],
                     h["mean_duty_factor"], h["phase_relationship"], h["label"], s["solver"]["iterations"],
                     s["solver"].get("wall_time_s", s["solver"].get("wall_s"))])

    def f(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return "-" if v is None else str(v)

    with open(results / "gaits.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    lines = ["# Solved quadruped problems", "", f"Regenerate: `{REGENERATE}`.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(f(v) for v in r) + " |" for r in rows]
    (results / "gaits.md").write_text("\n".join(lines) + "\n")
    return [results / "gaits.md", results / "gaits.csv"]


def quadruped_problems(problems: Path | None = None) -> list[Path]:
    """The quadruped problem files: ``quadruped_*.toml`` in ``problems``, or the shipped ones."""
    if problems is None:
        return [p for p in problem_files() if p.stem.startswith("quadruped_")]
    return sorted(Path(problems).glob("quadruped_*.toml"))


def solve_all(results: Path, problems: Path | None = None, plots="default", workers: int | None = None,
              progress=None) -> list[bool]:
    """Solve every quadruped problem (:func:`quadruped_problems`) into ``results/<name>/``;
    returns whether each succeeded (IPOPT and every check)."""
    ok = []
    for path in quadruped_problems(problems):
        prob = problem_file.load(path)
        out = Path(results) / prob.name
        result, summary = records.solve_and_write(prob, out, plots=plots, workers=workers, progress=progress)
        if progress:
            progress(records.outcome_line(result, summary, out))
        ok.append(result.success)
    return ok


def run(results: Path, solve: bool = False, problems: Path | None = None, plots="default",
        workers: int | None = None, progress=None) -> tuple[list[bool], list[Path]]:
    """Solve the quadruped problems first when ``solve`` (:func:`solve_all`), then write
    table4.md / .csv and gaits.md / .csv into ``results``; returns each solve's success and
    the tables written."""
    results = Path(results)
    results.mkdir(parents=True, exist_ok=True)
    ok = solve_all(results, problems, plots=plots, workers=workers, progress=progress) if solve else []
    return ok, write_table4(results) + write_gaits(results)
