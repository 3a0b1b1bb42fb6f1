"""The J3 weight gamma (seed 000, finding (e); ``spacegaits study gamma``).

J3 = gamma J1 + J2 with k free (:data:`GAMMA_PROBLEM`) for each gamma of :data:`GAMMA_VALUES`,
solved as a continuation: every gamma from cold starts *and* from the optimum of its neighbour,
ascending then descending, then ascending once more from the least fixed-k J3 gait of Fig. 2
(``fig2.csv``), beside the J1- and J2-optimal gaits of ``comparison.csv``.  Cases in
``RESULTS/gamma_cases/`` (read back on resume, :mod:`spacegaits_ocp.experiments.cases`); writes
``RESULTS/gamma.md``, ``gamma.csv`` and ``gamma.png``.
"""

from __future__ import annotations

import csv
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spacegaits_ocp import problem as problem_file
from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.cases import StoredCase, solve_case
from spacegaits_ocp.experiments.studies.common import SEED_KOPT, fmt, known_optima, read_rows, say
from spacegaits_ocp.experiments.studies.fig2 import FIG2_PROBLEM, fig2_base
from spacegaits_ocp.records.common import read_summary
from spacegaits_ocp.shipped import resolve_problem

#: J3 weight study: the base problem (J3, k free) and the weights [-] (seed: 0.001 to 0.01,
#: with its chosen 0.0032).
GAMMA_PROBLEM = "problems/biped_J3_kfree.toml"
#: Each gamma's case is solved by the local multistart (``search.method = "local"``): the study's
#: continuation over gamma (ascending, descending, seeded from Fig. 2) is its global strategy, and
#: sixteen design searches would take hours.  The Table II J3 optimum is the design search's.
GAMMA_CHANGES = {"search.method": "local"}
GAMMA_VALUES = (0.001, 0.0025, 0.0032, 0.004, 0.0055, 0.007, 0.0085, 0.01)
#: Cold starts per gamma in the ascending pass.
GAMMA_STARTS = 2
#: Share gamma J1 / J3 above which J1 "dominates" J3 (below 1 - this: J2 dominates).  The seed
#: calls its 63 % / 37 % split at gamma = 0.0032 "approximately equally contributing".
DOMINANCE_SHARE = 2.0 / 3.0
#: Seed 000 Sec. V B: the J3 optimum at its chosen gamma.
SEED_J3 = {"gamma": 0.0032, "J1": 16.81, "J2": 0.0899, "share_J1": 0.63}
#: The columns of gamma.csv.
GAMMA_COLUMNS = ("gamma", "J1", "J2", "J3", "share_J1", "k", "success")


@dataclass(frozen=True)
class GammaPoint:
    """The J3 optimum (k free) at one weight gamma.

    Attributes
    ----------
    gamma : float
    J1, J2, J3 : float
        Costs of the optimum [-] (J3 = gamma J1 + J2).
    k : float
        Optimal stiffness [N/m].
    success : bool
    """

    gamma: float
    J1: float
    J2: float
    J3: float
    k: float
    success: bool

    @property
    def share_J1(self) -> float:
        """gamma J1 / J3: the part of J3 from motor heat."""
        return self.gamma * self.J1 / self.J3

    @property
    def regime(self) -> str:
        s = self.share_J1
        return "J1 dominates" if s >= DOMINANCE_SHARE else ("J2 dominates" if s <= 1 - DOMINANCE_SHARE else "mixed")


def gamma_point(gamma: float, summary: dict) -> GammaPoint:
    """The :class:`GammaPoint` of a solve's summary.json at weight ``gamma``."""
    c = summary["costs"]
    return GammaPoint(float(gamma), c["J1"], c["J2"], c["J3"], float(summary["design"]["k"]),
                      bool(summary["success"]))


def equal_share_gamma(points: list[GammaPoint]) -> float | None:
    """The gamma where gamma J1 / J3 crosses 1/2 (linear in log gamma between successful
    neighbours); None when it does not cross inside the range."""
    pts = sorted((p for p in points if p.success), key=lambda p: p.gamma)
    for a, b in itertools.pairwise(pts):
        fa, fb = a.share_J1 - 0.5, b.share_J1 - 0.5
        if fa == 0:
            return a.gamma
        if fa * fb < 0:
            t = fa / (fa - fb)
            return float(np.exp(np.log(a.gamma) + t * (np.log(b.gamma) - np.log(a.gamma))))
    return None


def gamma_findings(points: list[GammaPoint], optima: dict) -> list[str]:
    """Finding (e) in numbers."""
    ok = sorted((p for p in points if p.success), key=lambda p: p.gamma)
    if not ok:
        return ["No successful J3 optimum: finding (e) cannot be judged."]
    lines = []
    regimes = ", ".join(f"{p.gamma:g}: {100 * p.share_J1:.0f} % ({p.regime})" for p in ok)
    lines.append(f"Share of gamma J1 in J3 by gamma: {regimes}.")
    g_eq = equal_share_gamma(ok)
    seed_note = ("seed: J1 dominates above 0.004, J2 below 0.003, equal contributions (63 % / 37 %) only "
                 "near 0.0032")
    if g_eq is None:
        lines.append(f"The share does not cross 50 % inside [{ok[0].gamma:g}, {ok[-1].gamma:g}] ({seed_note}).")
    else:
        lines.append(f"Equal contributions at gamma = {g_eq:.4g} (interpolated; {seed_note}).")
    kmin, kmax = min(p.k for p in ok), max(p.k for p in ok)
    j1 = [p.J1 for p in ok]
    j2 = [p.J2 for p in ok]
    lines.append(f"Over gamma {ok[0].gamma:g} to {ok[-1].gamma:g}: k_opt {kmin:.0f} to {kmax:.0f} N/m, "
                 f"J1 {min(j1):.4g} to {max(j1):.4g} (x{max(j1) / min(j1):.3g}), J2 {min(j2):.4g} to "
                 f"{max(j2):.4g} (x{max(j2) / min(j2):.3g}).")
    o1, o2 = optima.get(("J1", "free")), optima.get(("J2", "free"))
    if o1 is not None and o2 is not None:
        lines.append(f"References (comparison.csv): the J1-optimal gait has J1 = {o1.J['J1']:.4g}, "
                     f"J2 = {o1.J['J2']:.4g}, k = {o1.k:.0f} N/m; the J2-optimal gait J1 = {o2.J['J1']:.4g}, "
                     f"J2 = {o2.J['J2']:.4g}, k = {o2.k:.0f} N/m. At gamma = {ok[-1].gamma:g} the J3 optimum "
                     f"has J1 / J1* = {ok[-1].J1 / o1.J['J1']:.3g} and J2 / J2* = {ok[-1].J2 / o2.J['J2']:.3g}; "
                     f"at gamma = {ok[0].gamma:g}, J1 / J1* = {ok[0].J1 / o1.J['J1']:.3g} and J2 / J2* = "
                     f"{ok[0].J2 / o2.J['J2']:.3g}.")
        cross = (o1.J["J2"] - o2.J["J2"]) / (o2.J["J1"] - o1.J["J1"]) if o2.J["J1"] != o1.J["J1"] else None
        seed_cross = (0.1364 - SEED_KOPT["J2"]) / (17.17 - SEED_KOPT["J1"])  # seed's cross-evaluations
        if cross is not None:
            gains = ", ".join(f"{p.gamma:g}: {min(p.gamma * o1.J['J1'] + o1.J['J2'], p.gamma * o2.J['J1'] + o2.J['J2']) / p.J3:.3g}"
                              for p in ok)
            lines.append(f"Evaluated on J3, the J1-optimal and the J2-optimal gaits tie at gamma = {cross:.3g} "
                         f"(the seed's cross-evaluations give {seed_cross:.3g}); below it the J2-optimal gait is the "
                         "better of the two, above it the J1-optimal one. The J3 optimum beats the better of the "
                         f"two by a factor (by gamma) {gains}.")
    hi = [p for p in ok if p.gamma > 0.004]
    lo = [p for p in ok if p.gamma < 0.003]
    if hi:
        j1dom = [p for p in hi if p.regime == "J1 dominates"]
        lines.append(f"Verdict 'J1 dominates above gamma = 0.004': {'holds' if len(j1dom) == len(hi) else 'does NOT hold'} "
                     f"here ({len(j1dom)} of {len(hi)} weights above 0.004 have a share >= "
                     f"{100 * DOMINANCE_SHARE:.0f} %; largest share {100 * max(p.share_J1 for p in hi):.0f} %).")
    if lo:
        j2dom = [p for p in lo if p.regime == "J2 dominates"]
        lines.append(f"Verdict 'J2 dominates below gamma = 0.003': {'holds' if len(j2dom) == len(lo) else 'does NOT hold'} "
                     f"here ({len(j2dom)} of {len(lo)} weights below 0.003 have a share <= "
                     f"{100 * (1 - DOMINANCE_SHARE):.0f} %).")
    jumps = [(abs(b.k - a.k), a, b) for a, b in itertools.pairwise(ok)]
    if jumps:
        _, a, b = max(jumps, key=lambda t: t[0])
        lines.append(f"Largest change of k_opt between neighbouring gammas: {a.k:.0f} -> {b.k:.0f} N/m from gamma = "
                     f"{a.gamma:g} to {b.gamma:g} (J1 {a.J1:.4g} -> {b.J1:.4g}, J2 {a.J2:.4g} -> {b.J2:.4g}).")
    # sensitivity: largest relative change of J1 between neighbouring gammas per relative change of gamma
    slopes = [abs(np.log(b.J1 / a.J1) / np.log(b.gamma / a.gamma)) for a, b in itertools.pairwise(ok)]
    if slopes:
        i = int(np.argmax(slopes))
        lines.append(f"Sensitivity: |d ln J1 / d ln gamma| up to {slopes[i]:.3g} (between gamma = {ok[i].gamma:g} "
                     f"and {ok[i + 1].gamma:g}); the seed calls the result very sensitive to gamma.")
    return lines


def gamma_markdown(points: list[GammaPoint], cold: dict, optima: dict) -> str:
    """gamma.md: the table (``cold``: {round(gamma, 12): GammaPoint} of a cold-start-only sweep)
    and finding (e) in numbers."""
    lines = ["# The J3 weight gamma (seed 000, finding (e))", "",
             ("Generated by `spacegaits study gamma`; do not edit by hand. J3 = gamma J1 + J2 with k free "
             f"(problems/biped_J3_kfree.toml, gamma set per case), each gamma solved from {GAMMA_STARTS} cold "
             "start(s) and from the optima of its neighbours (ascending, then descending pass), then once more "
             "ascending from the gait of the least fixed-k J3 of Fig. 2 (fig2.csv); the lowest successful J3 is "
             "kept; cases in gamma_cases/, each by the local multistart (search.method = local: the continuation "
             "over gamma is this study's search). `cold J3` is a cold-start-only solve (gamma_sweep/, `spacegaits sweep`) where "
             "one exists. Share = gamma J1 / J3."), "",
             "| gamma | J1 | J2 | J3 | share gamma J1 | regime | k_opt [N/m] | success | cold J3 | cold k |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for p in sorted(points, key=lambda p: p.gamma):
        c = cold.get(round(p.gamma, 12))
        lines.append(f"| {p.gamma:g} | {fmt(p.J1)} | {fmt(p.J2)} | {fmt(p.J3)} | {100 * p.share_J1:.0f} % | "
                     f"{p.regime} | {max(p.k, 0.0):.0f} | {p.success} | {fmt(c.J3) if c else '-'} | "
                     f"{f'{max(c.k, 0.0):.0f}' if c else '-'} |")
    lines += ["", (f"Seed at gamma = {SEED_J3['gamma']}: J1 = {SEED_J3['J1']}, J2 = {SEED_J3['J2']}, "
              f"share {100 * SEED_J3['share_J1']:.0f} %."), "", "## The seed's finding (e), in numbers", "",
              ("Seed: J3 mixes J1 and J2; for gamma above 0.004 J1 dominates (result like the J1 optimum), "
              "below 0.003 J2 dominates; the result is very sensitive to gamma."), ""]
    for para in gamma_findings(points, optima):
        lines += [para, ""]
    worse = [(p, cold[round(p.gamma, 12)]) for p in points if round(p.gamma, 12) in cold]
    worse = [(p, c) for p, c in worse if c.success and c.J3 > 1.01 * p.J3]
    if worse:
        lines += ["Local optima: cold starts alone ended " + "; ".join(
            f"{c.J3 / p.J3:.3g} times higher at gamma = {p.gamma:g} (k = {max(c.k, 0.0):.0f} N/m)" for p, c in worse)
            + ", so the continuation matters.", ""]
    return "\n".join(lines)


def _starts(*cases: StoredCase | None) -> list:
    """The continuation starts from ``cases`` (those solved in this run)."""
    return [s for s in (c.start() if c is not None else None for c in cases) if s is not None]


def _family_pass(results: Path, base, order, case_dir, changes, progress) -> None:
    """Third pass: every gamma (ascending) from one cold start, the optimum of the previous gamma
    of this pass, and the gait of the least fixed-k J3 of fig2.csv (re-solved here from one cold
    start at that k), into ``gamma=<g>/fig2_seeded/``.  Skipped without fig2.csv."""
    path = Path(results) / "fig2.csv"
    if not path.is_file():
        return
    rows = [r for r in read_rows(path) if r["cost"] == "J3" and r["success"] and isinstance(r["J"], float)]
    if not rows:
        return
    k = min(rows, key=lambda r: r["J"])["k"]
    fixed = fig2_base().with_changes(
        {**(changes or {}), "cost": "J3", "design.k": k}, name=f"biped_J3_fixed_k={k:g}")
    missing = any(not (case_dir[g] / "fig2_seeded" / "summary.json").is_file() for g in order)
    seed = solve_case(fixed, Path(results) / "gamma_cases" / f"fig2_seed_k={k:g}", 1,
                      reuse=not missing)  # its solution is needed in memory only when a case is missing
    say(progress, f"gamma pass 3: the fixed-k J3 gait at k = {k:g} N/m: J3 = {seed.cost('J3'):.5g}")
    prev = None
    for g in order:
        prob = base.with_changes({**(changes or {}), "gamma": g}, name=f"{base.name}__gamma={g:g}__fig2")
        prev = solve_case(prob, case_dir[g] / "fig2_seeded", 1, _starts(seed, prev), progress=progress)
        say(progress, f"gamma = {g:g} (from the Fig. 2 gait): J3 = {prev.cost('J3'):.5g}, k = {prev.k:.0f} N/m")


def fig2_cross_check(results: Path, points: list[GammaPoint]) -> str | None:
    """A line comparing the J3 optimum at the Fig. 2 problem's gamma with the least fixed-k J3 of
    fig2.csv (a fixed k is feasible for the k-free problem: a lower fixed-k J3 is a local optimum
    the continuation missed)."""
    path = Path(results) / "fig2.csv"
    if not path.is_file():
        return None
    g = problem_file.load(resolve_problem(FIG2_PROBLEM))[""]["gamma"]
    here = [p for p in points if abs(p.gamma - g) < 1e-12 and p.success]
    rows = [r for r in read_rows(path) if r["cost"] == "J3" and r["success"] and isinstance(r["J"], float)]
    if not here or not rows:
        return None
    best = min(rows, key=lambda r: r["J"])
    p = here[0]
    if best["J"] < p.J3 * (1 - 1e-3):
        return (f"Cross-check with Fig. 2 (gamma = {g:g}): the fixed-k J3 optimum at k = {best['k']:g} N/m has "
                f"J3 = {best['J']:.4g}, {best['J'] / p.J3:.3g} times this study's k-free J3 optimum ({p.J3:.4g}, k = "
                f"{p.k:.0f} N/m): the continuation missed that gait family at gamma = {g:g}, so the k_opt switch "
                "found above lies at or below where it is reported.")
    return (f"Cross-check with Fig. 2 (gamma = {g:g}): no fixed-k J3 optimum is below this study's k-free one "
            f"({p.J3:.4g}; least fixed-k {best['J']:.4g} at k = {best['k']:g} N/m).")


def run_gamma(results: Path, solve: bool = True, progress=print, values=GAMMA_VALUES,
              changes: dict | None = None) -> list[GammaPoint]:
    """Solve (or read back) the gamma continuation and write gamma.md, gamma.csv, gamma.png
    (``values``: the weights; ``changes``: further problem changes, e.g. a coarse mesh for tests)."""
    from spacegaits_ocp.plots.study import plot_gamma  # matplotlib only when the figure is drawn

    results = Path(results)
    # the study's own continuation over gamma is its search: each case by the local multistart
    base = problem_file.load(resolve_problem(GAMMA_PROBLEM)).with_changes(GAMMA_CHANGES)
    order = sorted(values)
    case_dir = {g: results / "gamma_cases" / f"gamma={g:g}" for g in order}
    final: dict[float, dict] = {}
    if solve:
        first: dict[float, StoredCase] = {}
        prev = None
        for g in order:  # ascending: cold starts + the optimum at the next lower gamma
            prob = base.with_changes({**(changes or {}), "gamma": g}, name=f"{base.name}__gamma={g:g}__up")
            first[g] = prev = solve_case(prob, case_dir[g] / "ascending", GAMMA_STARTS, _starts(prev),
                                         progress=progress)
            say(progress, f"gamma = {g:g} (ascending): J3 = {prev.cost('J3'):.5g}, k = {prev.k:.0f} N/m")
        prev = None
        for g in reversed(order):  # descending: this gamma's ascending optimum + the next higher gamma's
            prob = base.with_changes({**(changes or {}), "gamma": g}, name=f"{base.name}__gamma={g:g}")
            prev = solve_case(prob, case_dir[g], 1, _starts(first[g], prev), progress=progress)
            say(progress, f"gamma = {g:g} (descending): J3 = {prev.cost('J3'):.5g}, k = {prev.k:.0f} N/m")
        _family_pass(results, base, order, case_dir, changes, progress)
    for g in order:  # the lower successful J3 of the descending pass and the Fig. 2-seeded pass
        for d in (case_dir[g], case_dir[g] / "fig2_seeded"):
            if not (d / "summary.json").is_file():
                continue
            s = read_summary(d)
            old = final.get(g)
            if old is None or (s["success"], -s["costs"]["J3"]) > (old["success"], -old["costs"]["J3"]):
                final[g] = s
    points = [gamma_point(g, final[g]) for g in order if g in final]
    if not points:
        raise InputError(str(results / "gamma_cases"), "cases", "none", "solved cases (run without --no-solve)")
    cold = {}
    cold_csv = results / "gamma_sweep" / "sweep.csv"
    if cold_csv.is_file():
        for r in read_rows(cold_csv):
            if isinstance(r.get("J3"), float):
                cold[round(r["gamma"], 12)] = GammaPoint(r["gamma"], r["J1"], r["J2"], r["J3"], r["design.k"],
                                                         bool(r["success"]))
    optima = known_optima(results)
    text = gamma_markdown(points, cold, optima)
    check = fig2_cross_check(results, points)
    if check:
        text += check + "\n"
    (results / "gamma.md").write_text(text)
    with open(results / "gamma.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(GAMMA_COLUMNS)
        for p in sorted(points, key=lambda p: p.gamma):
            w.writerow([f"{p.gamma:g}", f"{p.J1:.10g}", f"{p.J2:.10g}", f"{p.J3:.10g}", f"{p.share_J1:.6g}",
                        f"{p.k:.6g}", p.success])
    plot_gamma(points, list(cold.values()), optima, results / "gamma.png")
    return points
