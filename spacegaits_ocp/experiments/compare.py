"""The seed's Table II for a problem: each cost at k = 0 and with k free.

Every optimum is also evaluated on the other costs.  Cases are solved in an
order that lets a case start from the optimum of the cost its ``solver.warm_start``
names (:data:`spacegaits_ocp.solve.backends.biped.AUTO_WARM_START`: J2 from J3 at k = 0, J2 and J3
from J1 with k free) at the same stiffness; the other finished optima of that
stiffness (and for k free the same cost's k = 0 optimum) are further starts.  Each
case's results are written as soon as it is solved (a long comparison never loses
finished work).  Each case directory keeps the default figures of a result
(:data:`~spacegaits_ocp.records.biped.DEFAULT_PLOTS`; ``plots="all"`` for every one).

The starts are a table over the cases (:func:`case_starts`), not a chain: a case starts from
the optima of other costs at its own stiffness, which
:func:`~spacegaits_ocp.solve.continuation.problem_chain` (one predecessor per problem) does not
express.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from spacegaits_ocp.analysis.sequential import SequentialStiffness, sequential_stiffness
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.problem import Problem
from spacegaits_ocp.records import write_result
from spacegaits_ocp.solve import SolveResult, backend_for, solve
from spacegaits_ocp.solve.search import searches

#: Seed 000, Table II and its text (HZD, Bezier degree 4, fmincon): the anchors.
SEED_TABLE_II = {
    ("J1", "zero"): 209.27, ("J1", "free"): 7.587,
    ("J2", "zero"): 0.0726, ("J2", "free"): 0.0578,
    ("J3", "zero"): 1.2976, ("J3", "free"): 0.1437,
}
#: Cross-evaluations the seed reports (optimised cost, stiffness) -> {cost: value}.
SEED_CROSS = {
    ("J1", "free"): {"J2": 0.1364},
    ("J2", "free"): {"J1": 17.17},
    ("J3", "free"): {"J1": 16.81, "J2": 0.0899},
}
SEED_FINDINGS = {
    "J1_free_max_spring_energy": 60.7,
    "J2_free_max_spring_energy": 3.4,
    "J1_free_total_actuation_J1": 148.2,
}
ORDER = [("J1", "zero"), ("J1", "free"), ("J3", "zero"), ("J3", "free"), ("J2", "zero"), ("J2", "free")]


@dataclass
class Case:
    """One solved case of the comparison.

    ``sequential`` (k = 0 cases): the stiffness that minimises the same cost for this
    case's motion held fixed (the seed's sequential design, :mod:`analysis.sequential`).
    """

    cost: str
    stiffness: str
    report: SolveResult
    summary: dict
    sequential: SequentialStiffness | None = None

    @property
    def row(self) -> dict:
        s = self.summary
        return {
            "cost": self.cost,
            "stiffness": self.stiffness,
            "success": s["success"],
            "J1": s["costs"]["J1"],
            "J2": s["costs"]["J2"],
            "J3": s["costs"]["J3"],
            "k": s["design"]["k"],
            "step_length": s["gait"]["step_length"],
            "step_time": s["gait"]["step_time"],
            "speed": s["gait"]["speed"],
            "max_stance_spring_energy": s["metrics"]["max_stance_spring_energy"],
            "com_vertical_excursion": s["metrics"]["com_vertical_excursion"],
            "com_shape": s["metrics"]["com_shape"],
            "com_mid_step_rise": s["metrics"]["com_mid_step_rise"],
            "com_rise": s["metrics"]["com_rise_above_impact"],
            "com_drop": s["metrics"]["com_drop_below_impact"],
            "max_grf_y": s["metrics"]["max_grf_y"],
            "spring_share": s["metrics"]["spring_share_of_stance_leg_force"],
            "J1_total_actuation": s["metrics"]["J1_total_actuation"],
            "intervals": s["transcription"]["intervals"],
            "reintegration_error": s["checks"]["reintegration"]["value"],
            "impact_momentum_error": s["checks"]["impact_momentum"]["value"],
            "ipopt_status": s["status"],
            "iterations": s["solver"]["iterations"],
            "solve_time_s": s["solver"]["wall_time_s"],
            "build_time_s": s["solver"]["build_time_s"],
            "sequential_k": self.sequential.k if self.sequential else None,
            "sequential_J": self.sequential.costs[self.cost] if self.sequential else None,
        }


def case_problem(base: Problem, cost: str, stiffness: str) -> Problem:
    changes = {"cost": cost, "design.k_mode": "fixed" if stiffness == "zero" else "free"}
    if stiffness == "zero":
        changes["design.k"] = 0.0
    elif base["design"]["k_mode"] == "fixed":
        # A fixed-k base file: use its value as the initial guess inside the default bounds.
        ds = base["design"]
        changes["design.k"] = min(max(ds["k"], ds["k_min"]), ds["k_max"])
    return base.with_changes(changes, name=f"{base.name}__{cost}_{'k0' if stiffness == 'zero' else 'kfree'}")


def case_of(problem: Problem) -> tuple[str, str]:
    """The (cost, stiffness) case a problem file states: its cost, and "zero" for k fixed at 0,
    "free" for k free.  A file with k fixed elsewhere is no case of the table (InputError)."""
    ds = problem["design"]
    if ds["k_mode"] == "free":
        return problem.cost, "free"
    if ds["k"] == 0.0:
        return problem.cost, "zero"
    raise InputError(str(problem.path or problem.name), "design.k", ds["k"],
                     "0 (the k = 0 case) or design.k_mode = 'free' (the k free case) for a file of a Table II case")


def case_files(problems: list[Problem]) -> dict[tuple[str, str], Problem]:
    """The cases that several problem files state (:func:`case_of`), one file per case; the files
    must be one robot: the same ``[robot]`` and ``[environment]`` tables (InputError naming the
    first file that differs, or the second file of a case)."""
    first = problems[0]
    out: dict[tuple[str, str], Problem] = {}
    for prob in problems:
        src = str(prob.path or prob.name)
        if prob.model != "biped":
            raise InputError(src, "model", prob.model, "'biped' (compare runs the biped's k = 0 / k free table)")
        for table in ("robot", "environment"):
            if prob[table] != first[table]:
                raise InputError(src, f"[{table}]", "a different table",
                                 f"the [{table}] of {first.path or first.name}: the files of one table are one robot")
        case = case_of(prob)
        if case in out:
            raise InputError(src, "cost", prob.cost, f"one file per case: {out[case].path or out[case].name} "
                             f"is the {case[0]} k {case[1]} case already")
        out[case] = prob
    return out


def case_starts(prob: Problem, cost: str, stiffness: str, done: dict) -> tuple:
    """(warm, also_from) of :func:`~spacegaits_ocp.solve.solve` for one case, from the
    finished cases ``done`` ({(cost, stiffness): Case}): ``warm`` is the optimum of the cost
    that ``solver.warm_start`` names, at this stiffness (None when not done: the solve then
    solves it itself); ``also_from`` the other finished optima at this stiffness (the
    constraints are the same) and, for k free, this cost's k = 0 optimum (k = 0 is feasible)."""
    pre = backend_for(prob).warm_start_cost(prob)
    warm = done[(pre, stiffness)].report.solution if (pre, stiffness) in done else None
    also = [c.report.solution for (c_cost, c_stiff), c in done.items()
            if c_stiff == stiffness and c_cost not in (cost, pre)]
    if stiffness == "free" and (cost, "zero") in done:
        also.append(done[(cost, "zero")].report.solution)
    return warm, also


def run_comparison(base: Problem, out_dir: Path, costs=("J1", "J2", "J3"), stiffness=("zero", "free"),
                   starts=None, workers=None, seed=None, plots: bool | str = True, progress=None,
                   files: dict | None = None) -> list[Case]:
    """Solve every (cost, stiffness) case and write the comparison files (``plots``: each case
    directory's figures, :data:`~spacegaits_ocp.records.common.PLOTS`; any but none also writes
    comparison.png).  ``files`` ({(cost, stiffness): Problem}, :func:`case_files`): the problem
    file of a case as it stands; the other cases are ``base`` with the cost and k mode changed
    (:func:`case_problem`)."""
    files = files or {}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    done: dict[tuple[str, str], Case] = {}
    for cost, stiff in ORDER:
        if cost not in costs or stiff not in stiffness:
            continue
        prob = files.get((cost, stiff)) or case_problem(base, cost, stiff)
        warm, also = case_starts(prob, cost, stiff, done)
        if stiff == "free" and searches(prob):
            # the design search; the finished optima start further joint solves
            warm, also = None, ([warm] if warm is not None else []) + also
        report = solve(prob, starts=starts, workers=workers, seed=seed, warm=warm,
                       also_from=also, progress=progress)
        case_dir = out_dir / f"{cost}_{'k0' if stiff == 'zero' else 'kfree'}"
        summary = write_result(report, case_dir, plots=plots)
        seq = None
        if stiff == "zero":
            ds = base["design"]
            seq = sequential_stiffness(report.solution, cost, base[""]["gamma"], ds["k_min"], ds["k_max"])
        done[(cost, stiff)] = Case(cost, stiff, report, summary, seq)
        write_tables(base, list(done.values()), out_dir, plots=False)
    cases = list(done.values())
    write_tables(base, cases, out_dir, plots=plots not in (False, "none"))
    return cases


def write_tables(base: Problem, cases: list[Case], out_dir: Path, plots: bool = True) -> None:
    rows = [c.row for c in cases]
    if not rows:
        return
    with open(out_dir / "comparison.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out_dir / "comparison.md").write_text(comparison_markdown(base, cases))
    if plots:
        from spacegaits_ocp.plots.biped import plot_comparison

        plot_comparison(rows, out_dir / "comparison.png")


def _fmt(v, digits=4) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    return f"{v:.{digits}g}"


def comparison_markdown(base: Problem, cases: list[Case]) -> str:
    by = {(c.cost, c.stiffness): c.row for c in cases}
    sources = list(dict.fromkeys(str(c.report.problem.path) for c in cases if c.report.problem.path)) \
        or [str(base.path or base.name)]
    lines = [
        f"# Table II for `{base.name}`",
        "",
        f"Generated by `spacegaits compare {' '.join(sources)}`; do not edit by hand.",
        "Free direct collocation (Radau/Legendre, piecewise-constant inputs, mesh refined until the",
        "re-integration and dense-grid checks pass) beside the seed's HZD optimum (Bezier degree 4, fmincon).",
        "",
        "## Each cost at k = 0 and with k free",
        "",
        "| cost | J at k = 0 | J at k = k_opt | ratio | k_opt [N/m] | seed k = 0 | seed k_opt | seed ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cost in ("J1", "J2", "J3"):
        z, f = by.get((cost, "zero")), by.get((cost, "free"))
        jz = z[cost] if z else None
        jf = f[cost] if f else None
        ratio = jf / jz if (jz and jf is not None) else None
        sz, sf = SEED_TABLE_II[(cost, "zero")], SEED_TABLE_II[(cost, "free")]
        lines.append(f"| {cost} | {_fmt(jz)} | {_fmt(jf)} | {_fmt(ratio, 3)} | {_fmt(f['k'] if f else None, 5)} "
                     f"| {sz:g} | {sf:g} | {sf / sz:.4f} |")
    lines += [
        "",
        "## Every optimum evaluated on every cost",
        "",
        ("| optimised | k | success | J1 | J2 | J3 | seed J1 | seed J2 | k [N/m] | step length [m] | step time [s] "
        "| max spring energy [J] | CoM excursion [m] | CoM | intervals | re-integration error | impact momentum error "
        "| IPOPT | iterations |"),
        "|" + "---|" * 19,
    ]
    for c in cases:
        r = c.row
        seed = SEED_CROSS.get((c.cost, c.stiffness), {})
        s1 = seed.get("J1", SEED_TABLE_II[(c.cost, c.stiffness)] if c.cost == "J1" else None)
        s2 = seed.get("J2", SEED_TABLE_II[(c.cost, c.stiffness)] if c.cost == "J2" else None)
        lines.append(
            f"| {c.cost} | {'0' if c.stiffness == 'zero' else 'free'} | {r['success']} | {_fmt(r['J1'])} "
            f"| {_fmt(r['J2'])} | {_fmt(r['J3'])} | {_fmt(s1)} | {_fmt(s2)} | {_fmt(r['k'], 5)} "
            f"| {_fmt(r['step_length'])} | {_fmt(r['step_time'])} | {_fmt(r['max_stance_spring_energy'])} "
            f"| {_fmt(r['com_vertical_excursion'])} | {r['com_shape']} | {r['intervals']} "
            f"| {r['reintegration_error']:.2e} | {r['impact_momentum_error']:.2e} | {r['ipopt_status']} "
            f"| {r['iterations']} |")
    lines += [
        "",
        "## Sequential design: the gait at k = 0, then only k for that gait",
        "",
        ("With the k = 0 motion held fixed, springs k replace part of the leg motors' force "
        "(u_i(k) = u_i(0) + k q_i); the best k for each cost, beside the joint optimum."),
        "",
        "| cost | J at k = 0 | sequential k [N/m] | J sequential | ratio | joint k_opt [N/m] | J joint | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for cost in ("J1", "J2", "J3"):
        z, f = by.get((cost, "zero")), by.get((cost, "free"))
        if not z or z.get("sequential_k") is None:
            continue
        jf = f[cost] if f else None
        lines.append(f"| {cost} | {_fmt(z[cost])} | {_fmt(z['sequential_k'], 5)} | {_fmt(z['sequential_J'])} "
                     f"| {_fmt(z['sequential_J'] / z[cost], 3)} | {_fmt(f['k'] if f else None, 5)} | {_fmt(jf)} "
                     f"| {_fmt(jf / z[cost] if jf is not None else None, 3)} |")
    lines += ["", "## The seed's findings, in numbers", ""]
    lines += findings(by)
    return "\n".join(lines) + "\n"


def findings(by: dict) -> list[str]:
    out = []
    z1, f1 = by.get(("J1", "zero")), by.get(("J1", "free"))
    if z1 and f1:
        ratio = f1["J1"] / z1["J1"]
        holds = ratio < 0.1 and z1["com_shape"] == "arc" and f1["com_shape"] == "dip"
        out += [
            (f"**(a) J1: freeing k lowers the cost by more than an order of magnitude and the CoM turns "
            f"from an arc into a dip.** {'Holds' if holds else 'Does not hold fully'}: "
            f"J1 {z1['J1']:.4g} -> {f1['J1']:.4g} (ratio {ratio:.3g}; seed 7.587 / 209.27 = 0.036) with "
            f"k_opt = {f1['k']:.0f} N/m. CoM rise above / drop below its impact height: "
            f"{z1['com_rise'] * 100:.2f} / {z1['com_drop'] * 100:.2f} cm at k = 0 ({z1['com_shape']}), "
            f"{f1['com_rise'] * 100:.2f} / {f1['com_drop'] * 100:.2f} cm with k free ({f1['com_shape']}). Max stance-spring energy {f1['max_stance_spring_energy']:.1f} J (seed 60.7 J); "
            f"the spring carries {100 * f1['spring_share']:.0f} % of the stance-leg force; J1 of the total "
            f"actuation u - K q on this gait is {f1['J1_total_actuation']:.4g} (seed 148.2)."),
            "",
        ]
    z2, f2 = by.get(("J2", "zero")), by.get(("J2", "free"))
    if z2 and f2:
        ratio = f2["J2"] / z2["J2"]
        out += [
            (f"**(b) J2: freeing k lowers the cost by only about 20 %, the gait barely changes, the optimal "
            f"spring is very stiff and stores only a few J.** Here J2 {z2['J2']:.4g} -> {f2['J2']:.4g} "
            f"(ratio {ratio:.3g}, seed 0.7965) with k_opt = {f2['k']:.0f} N/m, max stance-spring energy "
            f"{f2['max_stance_spring_energy']:.2f} J (seed 3.4 J); CoM {z2['com_shape']} at k = 0 and "
            f"{f2['com_shape']} with k free (rise / drop {z2['com_rise'] * 100:.2f} / {z2['com_drop'] * 100:.2f} cm "
            f"and {f2['com_rise'] * 100:.2f} / {f2['com_drop'] * 100:.2f} cm); step {z2['step_length']:.3f} / {f2['step_length']:.3f} m "
            f"in {z2['step_time']:.3f} / {f2['step_time']:.3f} s."),
            "",
            ("Why the ratio can differ from the seed's 0.80: the seed optimises inside the HZD family "
            "(degree-4 Bezier virtual constraints in theta, fixed by impact invariance); this free "
            "collocation is a relaxation of that family (any piecewise-constant input history on the "
            "refined mesh), bounded only by the actuator limits of the problem file. J2 counts "
            "|u dq| and nothing of |u| itself, so a gait may hold large motor forces at almost zero "
            "joint speed against a deflection or stroke bound; the spring then does the positive "
            "work. The numbers above are physically checked (re-integration, dense-grid GRF and "
            "friction, impact momentum), so a ratio far below 0.8 is a property of the relaxed "
            "problem and its limits, not an artefact of the mesh."),
            "",
        ]
    seq = {c: by[(c, "zero")] for c in ("J1", "J2") if (c, "zero") in by and by[(c, "zero")].get("sequential_k") is not None}
    if len(seq) == 2:
        s1, s2 = seq["J1"], seq["J2"]
        # relative gains, with round-off below 1e-12 shown as none
        g1, g2 = (max(0.0, round(1 - s["sequential_J"] / s[c], 12)) for s, c in ((s1, "J1"), (s2, "J2")))
        holds = s1["sequential_k"] < 1.0 and g2 < 0.05
        out += [
            f"**(c) Sequentially (gait at k = 0, then only k), J1 keeps k = 0 and J2 gains almost nothing.** "
            f"{'Holds' if holds else 'Does not hold'}: for the J1 gait the best k is {s1['sequential_k']:.4g} N/m "
            f"({100 * g1:.3g} % lower J1), for the J2 gait {s2['sequential_k']:.4g} N/m ({100 * g2:.3g} % lower J2); "
            f"jointly optimised, the same costs fall by {100 * (1 - by[('J1', 'free')]['J1'] / s1['J1']):.3g} % and "
            f"{100 * (1 - by[('J2', 'free')]['J2'] / s2['J2']):.3g} %."
            if ("J1", "free") in by and ("J2", "free") in by else
            f"**(c)** sequential k: J1 {s1['sequential_k']:.4g} N/m, J2 {s2['sequential_k']:.4g} N/m.",
            "",
        ]
    z3, f3 = by.get(("J3", "zero")), by.get(("J3", "free"))
    if z3 and f3:
        out += [
            (f"**J3 (gamma = 0.0032):** {z3['J3']:.4g} -> {f3['J3']:.4g} (ratio {f3['J3'] / z3['J3']:.3g}, "
            f"seed 0.1107); on the k-free J3 optimum J1 = {f3['J1']:.4g} (seed 16.81), J2 = {f3['J2']:.4g} "
            f"(seed 0.0899); k_opt = {f3['k']:.0f} N/m."),
            "",
        ]
    failed = [f"{c} ({s})" for (c, s), r in by.items() if not r["success"]]
    if failed:
        out += [f"Cases that did not pass every check (see their summary.json): {', '.join(failed)}.", ""]
    return out
