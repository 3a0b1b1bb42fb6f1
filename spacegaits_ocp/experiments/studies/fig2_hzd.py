"""Fig. 2 of seed 000 by hybrid zero dynamics, the seed's method (``spacegaits study fig2_hzd``).

Per cost, every k of :data:`FIG2_HZD_STIFFNESS` (Fig. 2's grid extended to 25 kN/m, where the
HZD joint optima lie) from a cold start and by continuation from the neighbouring k
(:func:`~spacegaits_ocp.solve.continuation.outward_order` from the grid k nearest to the joint
optimum), and the k-free problem for the joint optimum (:func:`fig2_hzd_chain`), into
``RESULTS/fig2_hzd_cases/`` (read back on resume, :mod:`spacegaits_ocp.experiments.cases`; each
case keeps its decision vector so that a read-back case still starts its neighbours); needs no
``comparison.csv``.  About a minute with ``--workers 2``.  Writes ``RESULTS/fig2_hzd.md``,
``fig2_hzd.csv`` and ``fig2_hzd.png``.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.cases import StoredCase, lower_case, solve_case
from spacegaits_ocp.experiments.compare import SEED_TABLE_II
from spacegaits_ocp.experiments.studies.common import COSTS, fmt, say, summary_optimum
from spacegaits_ocp.experiments.studies.curves import (
    Fig2Curve,
    curve_row,
    curves_markdown,
    fig2_curves,
    write_fig2_csv,
)
from spacegaits_ocp.experiments.studies.fig2 import FIG2_STIFFNESS
from spacegaits_ocp.shipped import resolve_problem
from spacegaits_ocp.solve import backend_for
from spacegaits_ocp.solve.continuation import nearest_value, outward_order

#: Fig. 2 by hybrid zero dynamics (the seed's method): per cost, the fixed-k base problem (its
#: design.k set per case) and the k-free problem of the joint optimum.
FIG2_HZD_PROBLEMS = {c: f"problems/biped_hzd_{c}_k0.toml" for c in COSTS}
FIG2_HZD_JOINT = {c: f"problems/biped_hzd_{c}_kfree.toml" for c in COSTS}
#: Fixed stiffnesses [N/m]: Fig. 2's grid (:data:`FIG2_STIFFNESS`, 0 to 7000 every 500) and
#: beyond it to 25 kN/m, where the HZD joint optima of J1 (~8.7 kN/m) and J3 (~22.6 kN/m) lie.
FIG2_HZD_STIFFNESS = FIG2_STIFFNESS + (8000.0, 9000.0, 10000.0, 12500.0, 15000.0, 20000.0, 25000.0)
#: Cold starts per fixed-k case (the analytic guess; the continuation adds the neighbour's optimum).
FIG2_HZD_STARTS = 1
#: Seed 000, Table II (HZD): J at k = 0 and at the jointly optimised k.
SEED_TABLE2 = {c: (SEED_TABLE_II[(c, "zero")], SEED_TABLE_II[(c, "free")]) for c in COSTS}
FIG2_HZD_TITLE = "# Fig. 2 of seed 000 by hybrid zero dynamics: optimal cost at fixed leg stiffness"


def fig2_hzd_chain(cost: str, results: str, grid=FIG2_HZD_STIFFNESS, changes: dict | None = None,
                   progress=None, solve: bool = True) -> dict:
    """The HZD Fig. 2 cases of one cost, in ``results/fig2_hzd_cases/<cost>/``:

    1. ``cold/k=<k>/``: every grid k from :data:`FIG2_HZD_STARTS` cold start(s) (the analytic
       guess; at k = 0 this is the problem biped_hzd_<cost>_k0);
    2. ``kfree/``: the problem biped_hzd_<cost>_kfree from its analytic guess and from the least
       cold fixed-k gait;
    3. ``continuation/k=<k>/``: the grid k nearest to that joint optimum from the joint gait, then
       outwards (:func:`~spacegaits_ocp.solve.continuation.outward_order`), each k from the lower
       optimum (cold or continuation) of its neighbour towards it;
    4. ``kfree_from_best/``: when a fixed-k optimum is below the joint one, the k-free problem
       from that gait (the joint optimum is the lower of 2 and 4).

    Returns ``{"rows": sweep.csv-like rows (sources "cold start" and "continuation"), "joint":
    summary of the joint optimum, "wall_time_s": of this call, "case_time_s": the cases' own solve
    times (as first solved)}``.  With ``solve`` False every case is read back
    (:func:`~spacegaits_ocp.experiments.cases.solve_case`).
    ``grid`` [N/m] and ``changes`` (further problem changes, e.g. a coarse quadrature for tests)
    default to the study's."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    t0 = time.perf_counter()
    changes = dict(changes or {})
    base = problem_file.load(resolve_problem(FIG2_HZD_PROBLEMS[cost]))
    joint_prob = problem_file.load(resolve_problem(FIG2_HZD_JOINT[cost]))
    if changes:
        base, joint_prob = base.with_changes(changes), joint_prob.with_changes(changes)
    root = Path(results) / "fig2_hzd_cases" / cost
    kw = {"keep_blocks": True, "solve": solve}

    def tell(msg):
        say(progress, f"fig2 hzd {cost}: {msg}")

    def problem_at(k):
        return base.with_changes({"design.k": k}, name=f"{base.name}__k={k:g}")

    grid = sorted(float(k) for k in grid)
    cold: dict[float, StoredCase] = {}
    for k in grid:
        cold[k] = solve_case(problem_at(k), root / "cold" / f"k={k:g}", FIG2_HZD_STARTS, **kw)
        tell(f"cold k = {k:g} N/m: J = {cold[k].cost(cost):.5g}" + ("" if cold[k].success else " FAILED"))

    def least(cases):
        ok = [c for c in cases if c.success]
        return min(ok, key=lambda c: c.cost(cost)) if ok else None

    best_cold = least(cold.values())
    joint = solve_case(joint_prob, root / "kfree", 1, guess=best_cold.blocks if best_cold else None, **kw)
    tell(f"k free: J = {joint.cost(cost):.5g} at k = {joint.k:.0f} N/m")
    cont: dict[float, StoredCase] = {}
    for k, nb in outward_order(grid, nearest_value(grid, joint.k)):
        guess = joint.blocks if nb is None else lower_case(cold[nb], cont[nb], cost).blocks
        cont[k] = solve_case(problem_at(k), root / "continuation" / f"k={k:g}", 0, guess=guess, **kw)
        tell(f"continuation k = {k:g} N/m (from {'the joint optimum' if nb is None else f'k = {nb:g}'}): "
             f"J = {cont[k].cost(cost):.5g}" + ("" if cont[k].success else " FAILED"))
    best = least([lower_case(cold[k], cont[k], cost) for k in grid])
    if best is not None and (not joint.success or best.cost(cost) < joint.cost(cost)):
        from_best = solve_case(joint_prob, root / "kfree_from_best", 0, guess=best.blocks, **kw)
        tell(f"k free from the k = {best.k:g} gait: J = {from_best.cost(cost):.5g} at k = {from_best.k:.0f} N/m")
        joint = lower_case(joint, from_best, cost)
    rows = [curve_row(cost, k, cold[k].summary, "cold start") for k in grid]
    rows += [curve_row(cost, k, cont[k].summary, "continuation") for k in grid]
    cases = list(cold.values()) + list(cont.values()) + [joint]
    return {"rows": rows, "joint": joint.summary, "wall_time_s": time.perf_counter() - t0,
            "case_time_s": sum(c.wall for c in cases)}


def fig2_hzd_seed_comparison(curves: list[Fig2Curve]) -> list[str]:
    """The seed's Table II (HZD) beside this study's k = 0 and joint optima, one line per cost."""
    lines = ["Seed 000, Table II (HZD, Bezier M = 4) beside this study (same transcription): "]
    parts = []
    for c in curves:
        J0, Jk = SEED_TABLE2[c.cost]
        mine = "-" if c.joint_J is None else \
            f"{fmt(c.joint_J)} at k = {c.joint_k:.0f} N/m, ratio {fmt(c.joint_normalised, 3)}"
        parts.append(f"{c.cost}: seed {fmt(J0)} -> {fmt(Jk)} (ratio {fmt(Jk / J0, 3)}); here {fmt(c.reference)} -> {mine}")
    return [lines[0] + "; ".join(parts) + ". The seed's Fig. 2 spans k up to its joint optima; the grid here "
            "extends Fig. 2's 0-7000 N/m to 25 kN/m for the same reason."]


def fig2_hzd_markdown(curves: list[Fig2Curve], failed: list[str], grid) -> str:
    """fig2_hzd.md: the Fig. 2 table and findings (:func:`~.curves.curves_markdown`) with the HZD
    study's description and Table II beside the seed's."""
    intro = ("Generated by `spacegaits study fig2_hzd`; do not edit by hand. Each fixed k solved by hybrid "
             "zero dynamics (Bezier virtual constraints, problems/biped_hzd_<cost>_k0.toml with design.k "
             f"set per case) over {len(grid)} stiffnesses ({min(grid):g} to {max(grid):g} N/m: Fig. 2's grid and "
             f"beyond): a cold start ({FIG2_HZD_STARTS} analytic guess, as the first start of "
             "biped_hzd_<cost>_k0; fig2_hzd_cases/<cost>/cold/) and a continuation (the "
             "grid k nearest to the joint k from the joint optimum, then outwards, each k from the lower optimum "
             "of its neighbour, IPOPT warm-started; fig2_hzd_cases/<cost>/continuation/); the lower successful "
             "optimum at each k is kept. Ratios to the k = 0 optimum; the jointly optimised k and its cost: "
             "biped_hzd_<cost>_kfree from its analytic guess and from the least cold fixed-k gait, and again "
             "from the least fixed-k gait of the whole curve when that is lower (the lower kept). A value in "
             "parentheses failed its solve or a check.")
    return curves_markdown(curves, failed, FIG2_HZD_TITLE, intro, extra=fig2_hzd_seed_comparison(curves),
                           optima_source="biped_hzd_<cost>_kfree")


def run_fig2_hzd(results: Path, workers: int = 1, solve: bool = True, progress=print, grid=FIG2_HZD_STIFFNESS,
                 changes: dict | None = None) -> list[Fig2Curve]:
    """Solve (or, with ``solve`` False, only read back) the HZD Fig. 2 study
    (:func:`fig2_hzd_chain`, one process per cost, at most ``workers`` at once) and write
    fig2_hzd.md, fig2_hzd.csv, fig2_hzd.png.  ``grid`` and ``changes`` as in the chain."""
    from spacegaits_ocp.plots.study import plot_fig2  # matplotlib only when the figure is drawn

    results = Path(results)
    t0 = time.perf_counter()
    if solve:
        results.mkdir(parents=True, exist_ok=True)
        _build_hzd_kernels(progress)
    elif not (results / "fig2_hzd_cases").is_dir():
        raise InputError(str(results), "fig2_hzd_cases", "missing", "solved cases (run without --no-solve)")
    order = ("J3", "J2", "J1")  # the slowest first: with 2 workers the third runs beside the shorter
    if workers > 1 and solve:
        with ProcessPoolExecutor(max_workers=min(workers, len(COSTS))) as pool:
            futs = {c: pool.submit(fig2_hzd_chain, c, str(results), grid, changes) for c in order}
            out = {c: futs[c].result() for c in order}
    else:
        out = {c: fig2_hzd_chain(c, str(results), grid, changes, progress, solve=solve) for c in order}
    for c in order:
        say(progress, f"fig2 hzd {c}: {len(out[c]['rows'])} fixed-k cases and the joint optimum, "
                      f"{out[c]['wall_time_s']:.1f} s in this run ({out[c]['case_time_s']:.1f} s when solved)")
    rows = [r for c in COSTS for r in out[c]["rows"]]
    optima = {(c, "free"): summary_optimum(c, "free", out[c]["joint"]) for c in COSTS}
    curves = fig2_curves(rows, optima, optima_source="biped_hzd_<cost>_kfree")
    failed = [f"{r['cost']} k = {r['design.k']:g} ({r['source']}): {r.get('reason')}"
              for r in rows if not r.get("success")]
    (results / "fig2_hzd.md").write_text(fig2_hzd_markdown(curves, failed, sorted(set(grid))))
    write_fig2_csv(curves, results / "fig2_hzd.csv")
    plot_fig2(curves, results / "fig2_hzd.png",
              title="Optimal cost at fixed stiffness by HZD (seed 000, Fig. 2); hollow: failed case")
    say(progress, f"fig2 hzd: {time.perf_counter() - t0:.1f} s wall")
    return curves


def _build_hzd_kernels(progress) -> None:
    """Build the HZD NLP once in this process, so that its compiled kernels (``solver.compile =
    "auto"``) are on disk before any worker needs them."""
    prob = problem_file.load(resolve_problem(FIG2_HZD_PROBLEMS["J1"]))
    if prob["solver"]["compile"] != "auto":
        return
    t0 = time.perf_counter()
    backend_for(prob).build(prob)
    say(progress, f"fig2 hzd: built the HZD NLP in {time.perf_counter() - t0:.0f} s (compiled kernels cached "
                  "for later runs)")
