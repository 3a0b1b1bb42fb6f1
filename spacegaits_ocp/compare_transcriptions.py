"""Free collocation vs hybrid zero dynamics for the six Table II problems (issue 3, item 4).

Run from the repository root::

    python -m spacegaits_ocp.compare_transcriptions [--results results/biped] [--steps 65]

For each cost J1, J2, J3 and k = 0 / k free it

1. reads the free-collocation optimum ``RESULTS/<cost>_<k0|kfree>/`` (written by
   ``spacegaits compare problems/biped_J1_kfree.toml --out results/biped``),
2. solves ``problems/biped_hzd_<cost>_<k0|kfree>.toml`` into ``RESULTS/hzd_<cost>_<k>/``
   (summary.json, trajectory.csv, plots),
3. simulates both in closed loop (:mod:`spacegaits_ocp.simulate.biped_closed_loop`; the
   free optimum as a quintic spline of its actuated coordinates against theta) into
   ``RESULTS/hzd_<cost>_<k>/simulation/`` and ``RESULTS/transcriptions/free_<cost>_<k>/`` (the
   free result directories themselves are left alone),

and writes ``RESULTS/transcriptions.md`` (and ``transcriptions.json``): cost, k_opt, solve
time, delta_zero^2 and whether each optimum walks stably under the controller.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from spacegaits_ocp.compare import SEED_TABLE_II
from spacegaits_ocp.shipped import problem_path

ROOT = Path(__file__).resolve().parent.parent
CASES = [(c, k) for c in ("J1", "J2", "J3") for k in ("k0", "kfree")]


def _free_row(d: Path) -> dict:
    s = json.loads((d / "summary.json").read_text())
    return {"cost_value": s["costs"][s["cost"]], "k": s["design"]["k"], "success": s["success"],
            "solve_time_s": s["solver"]["wall_time_s"] + s["solver"].get("build_time_s", 0.0),
            "starts": s["solver"].get("starts"), "step_time": s["gait"]["step_time"],
            "step_length": s["gait"]["step_length"]}


def _sim_cells(sim: dict) -> dict:
    return {"steps": sim["steps_completed"], "stopped_because": sim["stopped_because"],
            "max_eigenvalue": (sim["poincare_eigenvalues"][0] if sim["fixed_point"]["found"] else None),
            "orbitally_stable": sim["orbitally_stable"], "fixed_point_found": sim["fixed_point"]["found"],
            "fixed_point_failure": sim["fixed_point"].get("failure", ""),
            "fit_error": sim["virtual_constraints"]["fit_error"]}


def run(results: Path, steps: int, progress=print) -> list[dict]:
    from spacegaits_ocp.problem import load
    from spacegaits_ocp.records import write_result
    from spacegaits_ocp.simulate.biped_closed_loop import simulate_result_dir
    from spacegaits_ocp.solve import solve

    rows = []
    for cost, k in CASES:
        free_dir = results / f"{cost}_{k}"
        hzd_dir = results / f"hzd_{cost}_{k}"
        row = {"cost": cost, "stiffness": "zero" if k == "k0" else "free"}
        if (free_dir / "summary.json").is_file():
            row["free"] = _free_row(free_dir)
            progress(f"{cost} {k}: simulating the free-collocation optimum")
            row["free"]["simulation"] = _sim_cells(simulate_result_dir(
                free_dir, steps=steps, out=results / "transcriptions" / f"free_{cost}_{k}", progress=progress))
        prob = load(problem_path(f"biped_hzd_{cost}_{k}"))
        t0 = time.perf_counter()
        report = solve(prob, progress=progress)
        s = write_result(report, hzd_dir)
        total = time.perf_counter() - t0
        row["hzd"] = {"cost_value": s["costs"][cost], "k": s["design"]["k"], "success": report.success,
                      "delta_zero_sq": s["delta_zero_sq"], "solve_time_s": s["solver"]["wall_time_s"]
                      + s["solver"]["build_time_s"], "command_time_s": total, "starts": s["solver"]["starts"],
                      "per_start_s": s["solver"]["wall_time_s"] / s["solver"]["starts"],
                      "step_time": s["gait"]["step_time"], "step_length": s["gait"]["step_length"]}
        if "free" in row and row["hzd"]["cost_value"] < row["free"]["cost_value"]:
            # The free collocation contains every HZD gait: started from this one, it must do
            # at least as well (the shipped free optimum is then a worse local optimum).
            progress(f"{cost} {k}: HZD below the free optimum; free collocation from the HZD optimum")
            free = solve(load(problem_path(f"biped_{cost}_{k}")), starts=1, warm=report.solution,
                         progress=progress)
            row["free"]["from_hzd"] = {"cost_value": free.solution.costs[cost], "k": free.solution.stiffness,
                                       "success": free.success}
        progress(f"{cost} {k}: simulating the HZD optimum")
        sim = simulate_result_dir(hzd_dir, steps=steps, out=hzd_dir / "simulation", progress=progress)
        row["hzd"]["simulation"] = _sim_cells(sim)
        row["hzd"]["simulation"]["delta_zero_sq_simulated"] = sim.get("delta_zero_sq_simulated")
        rows.append(row)
    return rows


def _f(x, fmt="{:.4g}"):
    return "-" if x is None else fmt.format(x)


def _steps_cell(sim: dict | None) -> str:
    if not sim:
        return "-"
    text = str(sim["steps"])
    if sim["stopped_because"] != "completed":
        text += f" ({sim['stopped_because']})"
    if not sim["fixed_point_found"]:
        text += "; no periodic orbit: " + (sim.get("fixed_point_failure") or "Newton did not converge")
    return text


def markdown(rows: list[dict], steps: int) -> str:
    lines = [
        "# Free collocation vs HZD (Bezier M = 4), the six Table II problems",
        "",
        ("Regenerate: `python -m spacegaits_ocp.compare_transcriptions` (reads the free optima in "
         "`results/biped/<cost>_<k>/`, solves `problems/biped_hzd_*.toml`, simulates both in closed loop)."),
        "",
        ("Closed loop: input-output linearising feedback on the virtual constraints (the HZD polynomials; "
         "for the free optimum a quintic interpolating spline of q1..q4 against theta through its trajectory.csv), "
         f"{steps} steps from a perturbed post-impact state; 'max abs eig' is the largest modulus of the "
         "numerically linearised Poincare map at the closed loop's periodic orbit (< 1: orbitally "
         "stable; '-' when no periodic orbit was found).  Solve time: IPOPT wall time of all starts plus "
         "the NLP build, as recorded in summary.json (free: the shipped run, several starts in parallel "
         "workers and mesh refinement; HZD: this run, starts in series)."),
        "",
        ("| cost | k | free J | free k [N/m] | free solve [s] | free max abs eig | free steps | "
         "HZD J | HZD k [N/m] | HZD solve [s] (per start) | delta_zero^2 | simulated | HZD steps | HZD / free "
         "| seed J (HZD, fmincon) |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        f, h = r.get("free"), r["hzd"]
        fs = f["simulation"] if f else None
        hs = h["simulation"]
        ratio = h["cost_value"] / f["cost_value"] if f else None
        lines.append(
            f"| {r['cost']} | {r['stiffness']} | {_f(f and f['cost_value'])} | {_f(f and f['k'], '{:.0f}')} | "
            f"{_f(f and f['solve_time_s'], '{:.1f}')} | "
            f"{_f(fs and fs['max_eigenvalue'], '{:.5f}')} | "
            f"{_steps_cell(fs)} | "
            f"{_f(h['cost_value'])} | {_f(h['k'], '{:.0f}')} | {h['solve_time_s']:.1f} ({h['per_start_s']:.2f}) | "
            f"{h['delta_zero_sq']:.5f} | {_f(hs['delta_zero_sq_simulated'], '{:.5f}')} | "
            f"{_steps_cell(hs)} | "
            f"{_f(ratio, '{:.3g}')} | {SEED_TABLE_II[(r['cost'], r['stiffness'])]:g} |")
    lower = [r for r in rows if r.get("free") and r["hzd"]["cost_value"] < r["free"]["cost_value"]]
    lines += ["", "## Free collocation is a relaxation of the HZD family", ""]
    if not lower:
        lines.append("On every problem the free-collocation optimum costs no more than the HZD optimum.")
    for r in lower:
        f, h = r["free"], r["hzd"]
        fh = f.get("from_hzd")
        text = (f"{r['cost']}, k {r['stiffness']}: the HZD optimum ({h['cost_value']:.5g}) is below the shipped "
                f"free optimum ({f['cost_value']:.5g}), which is therefore a local optimum of the multistart")
        if fh:
            text += (f"; the free collocation started from the HZD optimum reaches {fh['cost_value']:.5g} "
                     f"(k = {fh['k']:.0f} N/m, checks {'passed' if fh['success'] else 'FAILED'})"
                     + (", below the HZD cost, as a relaxation must." if fh["cost_value"] <= h["cost_value"]
                        else ", still above it: not explained by this run."))
        lines.append("- " + text)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    ap = argparse.ArgumentParser(prog="python -m spacegaits_ocp.compare_transcriptions",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(ROOT / "results" / "biped"), help="results directory")
    ap.add_argument("--steps", type=int, default=65, help="closed-loop steps per simulation")
    ap.add_argument("--table-only", action="store_true",
                    help="rewrite transcriptions.md from an existing transcriptions.json")
    args = ap.parse_args(argv)
    results = Path(args.results)
    if args.table_only:
        data = json.loads((results / "transcriptions.json").read_text())
        if isinstance(data, list):  # written before the file recorded its step count
            data = {"rows": data, "steps": args.steps}
        (results / "transcriptions.md").write_text(markdown(data["rows"], data["steps"]))
        print(f"wrote {results / 'transcriptions.md'}")
        return 0

    def progress(msg):
        sys.stderr.write(msg + "\n")
        sys.stderr.flush()

    rows = run(results, args.steps, progress)
    from spacegaits_ocp.records.common import write_json

    write_json(results / "transcriptions.json", {"steps": args.steps, "rows": rows})
    (results / "transcriptions.md").write_text(markdown(rows, args.steps))
    print(f"wrote {results / 'transcriptions.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
