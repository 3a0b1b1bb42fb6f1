"""The seed's study of the biped (seed 000, Sec. V B): four parts, each one command.

- ``fig2``: the fixed-stiffness sweep of Fig. 2: the optimal cost at each fixed k
  (:data:`FIG2_STIFFNESS`, N/m) for J1, J2 and J3, normalised by the cost at k = 0, beside the
  jointly optimised k of ``comparison.csv`` (``spacegaits compare``).  Solved with
  :func:`spacegaits_ocp.sweep.run_sweep` into ``RESULTS/fig2_sweep/`` (finished cases are read
  back, so an interrupted study resumes).
- ``fig2_hzd``: the same by hybrid zero dynamics, the seed's method (:func:`run_fig2_hzd`): per
  cost, every k of :data:`FIG2_HZD_STIFFNESS` (Fig. 2's grid extended to 25 kN/m, where the HZD
  joint optima lie) from a cold start and by continuation from the neighbouring k, and the k-free
  problem for the joint optimum, into ``RESULTS/fig2_hzd_cases/`` (read back on resume); needs no
  ``comparison.csv``.  About a minute with ``--workers 2``.
- ``gamma``: the J3 weight: J3 with k free for each gamma of :data:`GAMMA_VALUES`, solved as a
  continuation (every gamma from cold starts *and* from the optimum of its neighbour, ascending
  then descending, then ascending from the least fixed-k J3 gait of Fig. 2), beside the J1- and J2-optimal gaits of ``comparison.csv``.
- ``pose``: the fixed double-support pose (``gait.fixed_pose``) with k free for J1 and J2
  (``problems/study_pose_*.toml``), beside the unconstrained optima of ``comparison.csv``.

Each part writes ``RESULTS/<part>.md`` (table and the seed's finding in numbers),
``RESULTS/<part>.csv`` and ``RESULTS/<part>.png``.  The table code works on the rows
(dicts) of ``sweep.csv`` / ``comparison.csv`` and is independent of any solve.

Run: ``spacegaits study fig2|fig2_hzd|gamma|pose [--results results/biped] [--workers N] [--no-solve]``
(or ``python -m spacegaits_ocp.study ...``).
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.shipped import resolve_problem
from spacegaits_ocp.transcription.biped_gait import fixed_pose as fixed_pose_of

COSTS = ("J1", "J2", "J3")
#: Fig. 2: the base problem (its cost and design.k are overridden per case) ...
FIG2_PROBLEM = "problems/biped_J1_k0.toml"
#: ... with these changes: the shipped free-collocation Fig. 2 was solved without the presolve
#: ladder that the file has since switched on for its own solve (``transcription.presolve``).
FIG2_CHANGES = {"transcription.presolve": 0}
#: Fixed stiffnesses [N/m], 0 to 7000 every 500 (spanning the jointly optimised 2300-4500 N/m),
#: in an interleaved order so that an interrupted study still spans the whole range.
FIG2_STIFFNESS = (0.0, 3500.0, 7000.0, 1500.0, 5000.0, 2500.0, 4500.0, 500.0, 6000.0, 1000.0, 3000.0,
                  4000.0, 2000.0, 5500.0, 6500.0)
#: Multistart per Fig. 2 case (J2 also starts from the J3 optimum: solver.warm_start).
FIG2_STARTS = 1
#: The least-cost region of a fixed-k curve: grid costs within this fraction of its minimum.
LEAST_COST_WITHIN = 0.10
#: Multistart of the continuation's first case (the grid k nearest to the joint optimum).
FIG2_ANCHOR_STARTS = 4
#: J3 weight study: the base problem (J3, k free) and the weights [-] (seed: 0.001 to 0.01,
#: with its chosen 0.0032).
GAMMA_PROBLEM = "problems/biped_J3_kfree.toml"
GAMMA_VALUES = (0.001, 0.0025, 0.0032, 0.004, 0.0055, 0.007, 0.0085, 0.01)
GAMMA_STARTS = 2
#: Share gamma J1 / J3 above which J1 "dominates" J3 (below 1 - this: J2 dominates).  The seed
#: calls its 63 % / 37 % split at gamma = 0.0032 "approximately equally contributing".
DOMINANCE_SHARE = 2.0 / 3.0
#: Fixed double-support pose problems, by cost.
POSE_PROBLEMS = {"J1": "problems/study_pose_J1_kfree.toml", "J2": "problems/study_pose_J2_kfree.toml"}
#: Seed 000 Table II (k = k_opt) and the fixed-pose costs of Sec. V B.
SEED_KOPT = {"J1": 7.587, "J2": 0.0578, "J3": 0.1437}
SEED_POSE = {"J1": 13.81, "J2": 0.087}
SEED_J3 = {"gamma": 0.0032, "J1": 16.81, "J2": 0.0899, "share_J1": 0.63}


# --------------------------------------------------------------------------- reading
def _value(text: str):
    if text in ("True", "False"):
        return text == "True"
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        return text


def read_rows(path: Path) -> list[dict]:
    """Rows of a CSV written by the project (sweep.csv, comparison.csv): numbers as floats,
    ``True``/``False`` as bools, empty cells as None."""
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "file", str(path), "an existing CSV (run the study / compare first)")
    with open(path, newline="") as fh:
        return [{k: _value(v) for k, v in row.items()} for row in csv.DictReader(fh)]


@dataclass(frozen=True)
class Optimum:
    """One optimum of ``comparison.csv``: cost, stiffness case, J1/J2/J3 [-], k [N/m], and the
    intervals of its final mesh (None when not recorded)."""

    cost: str
    stiffness: str
    success: bool
    J: dict
    k: float
    intervals: int | None = None


def comparison_optima(rows: list[dict]) -> dict[tuple[str, str], Optimum]:
    """``{(cost, "zero" | "free"): Optimum}`` from the rows of ``comparison.csv``."""
    out = {}
    for r in rows:
        n = r.get("intervals")
        out[(r["cost"], r["stiffness"])] = Optimum(r["cost"], r["stiffness"], bool(r["success"]),
                                                   {c: r[c] for c in COSTS}, float(r["k"]),
                                                   int(n) if isinstance(n, (int, float)) else None)
    return out


#: comparison.csv's stiffness cases and the case directories ``spacegaits compare`` writes.
CASE_DIRS = {"zero": "k0", "free": "kfree"}


def _intervals(summary: dict) -> int | None:
    """The final mesh's intervals of a solve's summary.json (None when not recorded)."""
    n = summary.get("transcription", {}).get("intervals")
    return int(n) if n is not None else None


def known_optima(results: Path) -> dict[tuple[str, str], Optimum]:
    """The Table II optima of ``results``: comparison.csv's rows, completed from the case
    directories ``<cost>_k0`` / ``<cost>_kfree`` (summary.json) that compare writes first."""
    results = Path(results)
    out = {}
    if (results / "comparison.csv").is_file():
        out = comparison_optima(read_rows(results / "comparison.csv"))
    for cost in COSTS:
        for case, suffix in CASE_DIRS.items():
            path = results / f"{cost}_{suffix}" / "summary.json"
            if (cost, case) not in out and path.is_file():
                s = json.loads(path.read_text())
                out[(cost, case)] = _summary_optimum(cost, case, s)
    return out


# --------------------------------------------------------------------------- Fig. 2
@dataclass
class Fig2Curve:
    """The fixed-stiffness curve of one cost.

    Attributes
    ----------
    cost : str
    k : numpy.ndarray
        (n,) fixed stiffnesses [N/m], increasing.
    J : numpy.ndarray
        (n,) optimal cost at each k [-] (NaN where no case finished).
    success : numpy.ndarray
        (n,) bool: IPOPT succeeded and every physical check passed.
    reference : float
        J at k = 0 used for the normalisation: the lowest successful k = 0 optimum known (this
        sweep's and comparison.csv's).
    reference_source : str
    joint_k, joint_J : float or None
        The jointly optimised stiffness [N/m] and cost (comparison.csv).
    source : numpy.ndarray
        (n,) where each J came from (the rows' ``source``: the lower successful one is kept).
    by_source : dict
        ``{source: (n,) J}`` each source's own optimum (NaN where it has none).
    """

    cost: str
    k: np.ndarray
    J: np.ndarray
    success: np.ndarray
    reference: float
    reference_source: str
    joint_k: float | None = None
    joint_J: float | None = None
    source: np.ndarray | None = None
    by_source: dict = field(default_factory=dict)

    @property
    def normalised(self) -> np.ndarray:
        return self.J / self.reference

    @property
    def joint_normalised(self) -> float | None:
        return None if self.joint_J is None else self.joint_J / self.reference

    @property
    def best_index(self) -> int:
        """Index of the least successful fixed-k cost."""
        J = np.where(self.success, self.J, np.inf)
        if not np.isfinite(J).any():
            raise ValueError(f"{self.cost}: no successful fixed-stiffness case")
        return int(np.argmin(J))

    def curve_at(self, k: float) -> float | None:
        """The successful fixed-k costs interpolated linearly in log J at ``k`` [N/m] (None
        outside the grid)."""
        ok = self.success & np.isfinite(self.J) & (self.J > 0)
        if ok.sum() < 2 or not self.k[ok][0] <= k <= self.k[ok][-1]:
            return None
        return float(np.exp(np.interp(k, self.k[ok], np.log(self.J[ok]))))

    @property
    def least_cost_bracket(self) -> tuple[float, float]:
        """(k below, k above) the grid's least-cost stiffness: its neighbours on the grid [N/m]."""
        i = self.best_index
        return float(self.k[max(i - 1, 0)]), float(self.k[min(i + 1, len(self.k) - 1)])

    def least_cost_region(self, within: float = LEAST_COST_WITHIN) -> tuple[float, float]:
        """(lowest, highest) grid k [N/m] of the contiguous run of successful fixed-k costs within
        ``within`` (relative) of the grid minimum around it, widened by the neighbouring grid
        points (the minimum lies somewhere between them)."""
        i = self.best_index
        lim = self.J[i] * (1 + within)
        good = self.success & (self.J <= lim)
        lo = hi = i
        while lo > 0 and good[lo - 1]:
            lo -= 1
        while hi < len(self.k) - 1 and good[hi + 1]:
            hi += 1
        return float(self.k[max(lo - 1, 0)]), float(self.k[min(hi + 1, len(self.k) - 1)])


def fig2_curves(rows: list[dict], optima: dict | None = None, costs=COSTS,
                key: str = "design.k", optima_source: str = "comparison.csv") -> list[Fig2Curve]:
    """The normalised fixed-stiffness curves from the rows of the Fig. 2 sweep.

    Parameters
    ----------
    rows : list of dict
        sweep.csv rows (``cost``, ``key``, the costs, ``success``).
    optima : dict, optional
        :func:`comparison_optima` (the joint optima and further k = 0 optima).
    costs : sequence of str
    key : str
        The stiffness column [N/m].
    optima_source : str
        Where ``optima`` came from (the normalisation's label).

    Raises
    ------
    ValueError
        A cost without any successful k = 0 optimum (nothing to normalise by).
    """
    optima = optima or {}
    curves = []
    for cost in costs:
        mine = [r for r in rows if r.get("cost") == cost and isinstance(r.get(key), float)]
        ks = sorted({r[key] for r in mine})
        J = np.full(len(ks), np.nan)
        ok = np.zeros(len(ks), dtype=bool)
        src = np.full(len(ks), "", dtype=object)
        by_source: dict[str, np.ndarray] = {}
        for r in mine:
            i = ks.index(r[key])
            val = r.get(cost)
            if not isinstance(val, float):
                continue
            good = bool(r.get("success"))
            name = str(r.get("source") or "sweep")
            if good:
                col = by_source.setdefault(name, np.full(len(ks), np.nan))
                col[i] = val if np.isnan(col[i]) else min(col[i], val)
            # several rows at one k (sources, repeated studies): the least successful one
            if np.isnan(J[i]) or (good and not ok[i]) or (good == ok[i] and val < J[i]):
                J[i], ok[i], src[i] = val, good, name
        zero = [(J[i], "this sweep") for i, k in enumerate(ks) if k == 0.0 and ok[i]]
        opt0 = optima.get((cost, "zero"))
        if opt0 is not None and opt0.success:
            zero.append((opt0.J[cost], optima_source))
        if not zero:
            raise ValueError(f"{cost}: no successful k = 0 optimum to normalise by")
        ref, ref_src = min(zero)
        joint = optima.get((cost, "free"))
        curves.append(Fig2Curve(cost, np.array(ks), J, ok, float(ref), ref_src,
                                joint.k if joint is not None and joint.success else None,
                                joint.J[cost] if joint is not None and joint.success else None,
                                src, by_source))
    return curves


def _g(v, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def fig2_findings(curves: list[Fig2Curve], optima_source: str = "comparison.csv") -> list[str]:
    """The seed's claims about Fig. 2, in numbers, one paragraph per cost."""
    lines = []
    for c in curves:
        i = c.best_index
        lo, hi = c.least_cost_region()
        head = (f"**{c.cost}:** least fixed-k cost {_g(c.J[i])} at k = {c.k[i]:g} N/m "
                f"({_g(c.normalised[i], 3)} of J(k = 0) = {_g(c.reference)}); ")
        if c.joint_k is None:
            lines.append(head + f"no joint optimum in {optima_source} to compare with.")
            continue
        inside = lo <= c.joint_k <= hi
        head += (f"jointly optimised k = {c.joint_k:.0f} N/m with J = {_g(c.joint_J)} "
                 f"({_g(c.joint_normalised, 3)} of J(k = 0)). ")
        head += (f"The joint k {'lies' if inside else 'does NOT lie'} in the least-cost region of the grid "
                 f"([{lo:g}, {hi:g}] N/m: the grid points within {100 * LEAST_COST_WITHIN:.0f} % of the grid "
                 "minimum and their neighbours). ")
        ratio = c.J[i] / c.joint_J
        if ratio >= 1 - 1e-3:
            head += (f"The best fixed-k optimum is {ratio:.4g} times the joint optimum (never below, as it "
                     "must be: fixing k removes a degree of freedom). ")
        else:
            head += (f"The best fixed-k optimum is BELOW the joint optimum ({ratio:.3g} times): the joint "
                     f"solve missed that local optimum (k = {c.k[i]:g} N/m is feasible for it). ")
        at = c.curve_at(c.joint_k)
        if at is not None:
            on = at / c.joint_J
            head += (f"The fixed-k curve at the joint k (log-interpolated) is {_g(at)}, {on:.4g} times the "
                     "joint optimum: the triangle " + ("lies on the curve (within 10 %)." if on <= 1.1 else
                     "lies BELOW the curve, i.e. the fixed-k solves near k_opt ended in costlier local optima "
                     "than the joint solve (multistart / continuation would lower the curve)."))
        ok = c.success & np.isfinite(c.J)
        kk, JJ = c.k[ok], c.J[ok]
        if len(JJ) > 2:
            steps = np.abs(np.diff(np.log(JJ)))
            j = int(np.argmax(steps))
            head += (f" Roughness: the largest change between neighbouring grid points is x{np.exp(steps[j]):.3g} "
                     f"(k = {kk[j]:g} -> {kk[j + 1]:g} N/m)" + (", a sign of distinct local optima (gait families)"
                                                               " along the grid." if steps[j] > np.log(2) else "."))
        lines.append(head)
    return lines


def fig2_markdown(curves: list[Fig2Curve], failed: list[str], title: str | None = None,
                  intro: str | None = None, extra: list[str] = (), optima_source: str = "comparison.csv") -> str:
    """fig2.md: the table (each cost and its ratio to J(k = 0)) and the findings.  ``title`` and
    ``intro`` replace the free-collocation study's heading and description, ``extra`` paragraphs
    follow the findings (the HZD study's, :func:`fig2_hzd_markdown`)."""
    ks = sorted({float(k) for c in curves for k in c.k})
    head = "| k [N/m] | " + " | ".join(f"{c.cost} | {c.cost} / {c.cost}(0)" for c in curves) + " |"
    if intro is None:
        intro = ("Generated by `spacegaits study fig2`; do not edit by hand. Each fixed k solved by free "
                 f"collocation from problems/biped_J1_k0.toml (cost and design.k set per case, "
                 "transcription.presolve = 0): a cold "
                 f"sweep ({FIG2_STARTS} start(s); J2 also from the J3 optimum; fig2_sweep/, `spacegaits sweep`) "
                 f"and a continuation (the grid k nearest to the joint k from {FIG2_ANCHOR_STARTS} starts, "
                 "then outwards, each k from one cold start and its neighbour's optimum; fig2_cases/); the "
                 "lower successful optimum at each k is kept. Ratios to the "
                 "lowest known k = 0 optimum; the jointly optimised k and its cost from comparison.csv "
                 "(`spacegaits compare`). A value in parentheses failed its solve or a check.")
    lines = [title or "# Fig. 2 of seed 000: optimal cost at fixed leg stiffness", "", intro, "",
             head, "|" + "---|" * (1 + 2 * len(curves))]
    for k in ks:
        cells = [f"{k:g}"]
        for c in curves:
            idx = np.flatnonzero(c.k == k)
            if not len(idx):
                cells += ["-", "-"]
                continue
            i = idx[0]
            J, r = _g(c.J[i]), _g(c.normalised[i], 3)
            cells += ([J, r] if c.success[i] else [f"({J})", f"({r})"])
        lines.append("| " + " | ".join(cells) + " |")
    joint = ["joint: " + ", ".join(f"{c.cost} k = {_g(c.joint_k, 5)}" for c in curves)]
    for c in curves:
        joint += [_g(c.joint_J), _g(c.joint_normalised, 3)]
    lines.append("| " + " | ".join(joint) + " |")
    sources = sorted({name for c in curves for name in c.by_source})
    if len(sources) > 1:
        lines += ["", "Each source's own optimum (the table above keeps the lower one at each k):", "",
                  "| k [N/m] | " + " | ".join(f"{c.cost} {name}" for c in curves for name in sources) + " |",
                  "|" + "---|" * (1 + len(curves) * len(sources))]
        for k in ks:
            cells = [f"{k:g}"]
            for c in curves:
                idx = np.flatnonzero(c.k == k)
                for name in sources:
                    col = c.by_source.get(name)
                    cells.append(_g(col[idx[0]]) if col is not None and len(idx) else "-")
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Normalisation J(k = 0): " + "; ".join(
        f"{c.cost} = {_g(c.reference)} ({c.reference_source})" for c in curves), ""]
    lines += ["## The seed's finding, in numbers", "",
              ("Seed: the fixed-k curves verify Table II (the triangles of the joint optima) and the "
              "jointly optimised stiffnesses agree with the least-cost regions of the curves."), ""]
    for para in fig2_findings(curves, optima_source):
        lines += [para, ""]
    for para in extra:
        lines += [para, ""]
    if failed:
        lines += ["Cases that failed (not used for the minima): " + "; ".join(failed), ""]
    return "\n".join(lines)


def write_fig2_csv(curves: list[Fig2Curve], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cost", "k", "J", "J_over_J0", "success", "J0", "joint_k", "joint_J"])
        for c in curves:
            for i in range(len(c.k)):
                w.writerow([c.cost, f"{c.k[i]:g}", f"{c.J[i]:.10g}", f"{c.normalised[i]:.10g}",
                            bool(c.success[i]), f"{c.reference:.10g}", _g(c.joint_k, 10), _g(c.joint_J, 10)])


def anchor_stiffness(grid, joint_k: float | None) -> float:
    """The grid stiffness nearest to the jointly optimised k (the middle of the grid without one)."""
    grid = np.sort(np.asarray(grid, dtype=float))
    if joint_k is None:
        return float(grid[len(grid) // 2])
    return float(grid[int(np.argmin(np.abs(grid - joint_k)))])


def continuation_order(grid, anchor: float) -> list[tuple[float, float | None]]:
    """``(k, k of the neighbour it starts from)``: the anchor first (no neighbour), then
    outwards on both sides, each k from its neighbour towards the anchor."""
    grid = sorted(float(k) for k in grid)
    i = grid.index(anchor)
    order = [(anchor, None)]
    order += [(grid[j], grid[j - 1]) for j in range(i + 1, len(grid))]
    order += [(grid[j], grid[j + 1]) for j in range(i - 1, -1, -1)]
    return order


def fig2_chain(cost: str, results: str, joint_k: float | None, progress=None, grid=FIG2_STIFFNESS,
               changes: dict | None = None) -> list[dict]:
    """The continuation of one cost over :data:`FIG2_STIFFNESS`: the grid k nearest to the joint
    optimum from :data:`FIG2_ANCHOR_STARTS` cold starts, then outwards, each k from one cold start
    and from its neighbour's optimum.  Cases in ``results/fig2_cases/<cost>/k=<k>/``; returns
    sweep.csv-like rows.  ``grid`` [N/m] and ``changes`` (further problem changes, e.g. a
    coarse mesh for tests) default to the study's."""
    from spacegaits_ocp.models.biped import build_biped

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    base = fig2_base()
    model = build_biped()
    solved: dict[float, StudyCase] = {}
    rows = []
    for k, nb in continuation_order(grid, anchor_stiffness(grid, joint_k)):
        prob = base.with_changes({**(changes or {}), "cost": cost, "design.k": k},
                                 name=f"{base.name}__{cost}_k={k:g}")
        seed = solved.get(nb) if nb is not None else None
        seeds = [seed.report.solution] if seed is not None and seed.report is not None else []
        case = solve_case(prob, Path(results) / "fig2_cases" / cost / f"k={k:g}",
                          FIG2_ANCHOR_STARTS if nb is None else 1, seeds, model=model)
        solved[k] = case
        s = case.summary
        rows.append({"cost": cost, "design.k": k, "success": bool(s["success"]), "reason": s.get("reason"),
                     **{c: s["costs"][c] for c in COSTS}, "source": "continuation"})
        _say(progress, f"fig2 continuation {cost}: k = {k:g} N/m: J = {s['costs'][cost]:.5g}"
                       + ("" if s["success"] else f" FAILED ({s.get('reason')})"))
    return rows


def run_fig2(results: Path, workers: int = 1, solve: bool = True, progress=print) -> list[Fig2Curve]:
    """Solve (or read back) the Fig. 2 sweep (cold starts, :func:`run_sweep`) and its
    continuation (:func:`fig2_chain`, one process per cost, at most ``workers`` at once), and
    write fig2.md, fig2.csv, fig2.png from the lower of the two optima at each (cost, k)."""
    from concurrent.futures import ProcessPoolExecutor

    from spacegaits_ocp.plots.study import plot_fig2
    from spacegaits_ocp.sweep import Setting, run_sweep

    results = Path(results)
    sweep_dir = results / "fig2_sweep"
    optima = known_optima(results)
    joint = {c: (optima[(c, "free")].k if (c, "free") in optima else None) for c in COSTS}
    chain_rows: list[dict] = []
    if solve:
        base = fig2_base()
        run_sweep(base, [Setting("design.k", FIG2_STIFFNESS), Setting("cost", COSTS)], sweep_dir,
                  workers=workers, starts=FIG2_STARTS, progress=progress)
        if workers > 1:
            with ProcessPoolExecutor(max_workers=min(workers, len(COSTS))) as pool:
                futs = [pool.submit(fig2_chain, c, str(results), joint[c]) for c in COSTS]
                for f in futs:
                    chain_rows += f.result()
        else:
            for c in COSTS:
                chain_rows += fig2_chain(c, str(results), joint[c], progress)
    else:
        chain_rows = _read_chain_rows(results)
    rows = [dict(r, source="cold sweep") for r in read_rows(sweep_dir / "sweep.csv")] + chain_rows
    curves = fig2_curves(rows, optima)
    failed = [f"{r['cost']} k = {r['design.k']:g}: {r.get('reason') or r.get('status')}"
              for r in rows if not r.get("success")]
    (results / "fig2.md").write_text(fig2_markdown(curves, failed))
    write_fig2_csv(curves, results / "fig2.csv")
    plot_fig2(curves, results / "fig2.png")
    return curves


def _read_chain_rows(results: Path) -> list[dict]:
    rows = []
    for cost in COSTS:
        for path in sorted((Path(results) / "fig2_cases" / cost).glob("k=*/summary.json")):
            s = json.loads(path.read_text())
            rows.append({"cost": cost, "design.k": float(path.parent.name[2:]),
                         "success": bool(s["success"]), "reason": s.get("reason"),
                         **{c: s["costs"][c] for c in COSTS}, "source": "continuation"})
    return rows


# --------------------------------------------------------------------------- Fig. 2 by HZD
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
SEED_TABLE2 = {"J1": (209.27, 7.587), "J2": (0.0726, 0.0578), "J3": (1.2976, 0.1437)}
FIG2_HZD_TITLE = "# Fig. 2 of seed 000 by hybrid zero dynamics: optimal cost at fixed leg stiffness"


def _guess_digest(blocks: dict | None) -> str | None:
    if not blocks:
        return None
    h = hashlib.sha1()
    for name in sorted(blocks):
        h.update(name.encode())
        h.update(np.ascontiguousarray(blocks[name], dtype=float).tobytes())
    return h.hexdigest()


@dataclass
class HZDCase:
    """One solved HZD problem of the study: its summary.json and its decision vector by block
    (``blocks``, for continuation starts; stored in ``study_case.json``)."""

    summary: dict
    blocks: dict
    wall: float = 0.0

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])

    def cost(self, cost: str) -> float:
        return float(self.summary["costs"][cost])

    @property
    def k(self) -> float:
        return float(self.summary["design"]["k"])


def solve_hzd_case(prob, out_dir: Path, starts: int, guess: dict | None = None, model=None, hzd=None,
                   ocps: dict | None = None, reuse: bool = True, solve: bool = True, progress=None) -> HZDCase:
    """Solve the HZD problem ``prob`` from ``starts`` cold starts and, when given, from ``guess``
    (another case's blocks, its ``k`` included; IPOPT's warm-start options) into ``out_dir``
    (summary.json, trajectory.csv, study_case.json with the decision vector), or read it back when
    ``study_case.json`` records the same problem values, starts and guess.  ``ocps`` keeps the
    NLPs of earlier cases by stiffness mode (a fixed-k NLP serves every fixed k).  With ``solve``
    False a case that is not on disk is an :class:`InputError`."""
    from spacegaits_ocp.records import solve_and_write
    from spacegaits_ocp.solve.hzd_solution import BlocksStart

    out_dir = Path(out_dir)
    marker = out_dir / "study_case.json"
    stamp = {"problem": prob.digest(), "starts": starts, "guess": _guess_digest(guess)}
    if reuse and marker.is_file() and (out_dir / "summary.json").is_file():
        info = json.loads(marker.read_text())
        if all(info.get(k) == v for k, v in stamp.items()):
            return HZDCase(json.loads((out_dir / "summary.json").read_text()),
                           {k: np.array(v) for k, v in info["blocks"].items()}, info.get("wall_time_s", 0.0))
    if not solve:
        raise InputError(str(out_dir), "study_case.json", "missing or stale", "a solved case (run without --no-solve)")
    t0 = time.perf_counter()
    report, summary = solve_and_write(prob, out_dir, plots=False, starts=starts, workers=1,
                                      also_from=[BlocksStart(guess)] if guess else [], progress=progress)
    wall = time.perf_counter() - t0
    blocks = report.solution.blocks
    marker.write_text(json.dumps({**stamp, "wall_time_s": wall, "blocks": {k: v.tolist() for k, v in blocks.items()}})
                      + "\n")
    return HZDCase(summary, blocks, wall)


def _better(a: HZDCase | None, b: HZDCase | None, cost: str) -> HZDCase | None:
    """The lower successful of two cases (a successful one before a failed one)."""
    cands = [c for c in (a, b) if c is not None]
    if not cands:
        return None
    return min(cands, key=lambda c: (not c.success, c.cost(cost)))


def _hzd_row(cost: str, k: float, case: HZDCase, source: str) -> dict:
    s = case.summary
    return {"cost": cost, "design.k": k, "success": bool(s["success"]), "reason": s.get("reason"),
            **{c: s["costs"][c] for c in COSTS}, "source": source}


def fig2_hzd_chain(cost: str, results: str, grid=FIG2_HZD_STIFFNESS, changes: dict | None = None,
                   progress=None, solve: bool = True) -> dict:
    """The HZD Fig. 2 cases of one cost, in ``results/fig2_hzd_cases/<cost>/``:

    1. ``cold/k=<k>/``: every grid k from :data:`FIG2_HZD_STARTS` cold start(s) (the analytic
       guess; at k = 0 this is the problem biped_hzd_<cost>_k0);
    2. ``kfree/``: the problem biped_hzd_<cost>_kfree from its analytic guess and from the least
       cold fixed-k gait;
    3. ``continuation/k=<k>/``: the grid k nearest to that joint optimum from the joint gait, then
       outwards, each k from the lower optimum (cold or continuation) of its neighbour towards it;
    4. ``kfree_from_best/``: when a fixed-k optimum is below the joint one, the k-free problem
       from that gait (the joint optimum is the lower of 2 and 4).

    Returns ``{"rows": sweep.csv-like rows (sources "cold start" and "continuation"), "joint":
    summary of the joint optimum, "wall_time_s": of this call, "case_time_s": the cases' own solve
    times (as first solved)}``.  With ``solve`` False every case is read back (:func:`solve_hzd_case`).
    ``grid`` [N/m] and ``changes`` (further problem changes, e.g. a coarse quadrature for tests)
    default to the study's."""
    from spacegaits_ocp import problem as problem_file
    from spacegaits_ocp.models.biped import build_biped
    from spacegaits_ocp.models.biped_hzd import build_biped_hzd

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    t0 = time.perf_counter()
    changes = dict(changes or {})
    base = problem_file.load(resolve_problem(FIG2_HZD_PROBLEMS[cost]))
    joint_prob = problem_file.load(resolve_problem(FIG2_HZD_JOINT[cost]))
    if changes:
        base, joint_prob = base.with_changes(changes), joint_prob.with_changes(changes)
    model = build_biped()
    hzd = build_biped_hzd(model, base["transcription"]["bezier_degree"])
    root = Path(results) / "fig2_hzd_cases" / cost
    kw = {"model": model, "hzd": hzd, "ocps": {}, "solve": solve}

    def say(msg):
        _say(progress, f"fig2 hzd {cost}: {msg}")

    def problem_at(k):
        return base.with_changes({"design.k": k}, name=f"{base.name}__k={k:g}")

    grid = sorted(float(k) for k in grid)
    cold = {}
    for k in grid:
        cold[k] = solve_hzd_case(problem_at(k), root / "cold" / f"k={k:g}", FIG2_HZD_STARTS, **kw)
        say(f"cold k = {k:g} N/m: J = {cold[k].cost(cost):.5g}" + ("" if cold[k].success else " FAILED"))

    def least(cases):
        ok = [c for c in cases if c.success]
        return min(ok, key=lambda c: c.cost(cost)) if ok else None

    best_cold = least(cold.values())
    joint = solve_hzd_case(joint_prob, root / "kfree", 1, best_cold.blocks if best_cold else None, **kw)
    say(f"k free: J = {joint.cost(cost):.5g} at k = {joint.k:.0f} N/m")
    cont: dict[float, HZDCase] = {}
    for k, nb in continuation_order(grid, anchor_stiffness(grid, joint.k)):
        guess = joint.blocks if nb is None else _better(cold[nb], cont[nb], cost).blocks
        cont[k] = solve_hzd_case(problem_at(k), root / "continuation" / f"k={k:g}", 0, guess, **kw)
        say(f"continuation k = {k:g} N/m (from {'the joint optimum' if nb is None else f'k = {nb:g}'}): "
            f"J = {cont[k].cost(cost):.5g}" + ("" if cont[k].success else " FAILED"))
    best = least([_better(cold[k], cont[k], cost) for k in grid])
    if best is not None and (not joint.success or best.cost(cost) < joint.cost(cost)):
        from_best = solve_hzd_case(joint_prob, root / "kfree_from_best", 0, best.blocks, **kw)
        say(f"k free from the k = {best.k:g} gait: J = {from_best.cost(cost):.5g} at k = {from_best.k:.0f} N/m")
        joint = _better(joint, from_best, cost)
    rows = [_hzd_row(cost, k, cold[k], "cold start") for k in grid]
    rows += [_hzd_row(cost, k, cont[k], "continuation") for k in grid]
    cases = list(cold.values()) + list(cont.values()) + [joint]
    return {"rows": rows, "joint": joint.summary, "wall_time_s": time.perf_counter() - t0,
            "case_time_s": sum(c.wall for c in cases)}


def _summary_optimum(cost: str, case: str, s: dict) -> Optimum:
    """The :class:`Optimum` of a solve's summary.json ``s``."""
    return Optimum(cost, case, bool(s["success"]), dict(s["costs"]), float(s["design"]["k"]), _intervals(s))


def fig2_hzd_seed_comparison(curves: list[Fig2Curve]) -> list[str]:
    """The seed's Table II (HZD) beside this study's k = 0 and joint optima, one line per cost."""
    lines = ["Seed 000, Table II (HZD, Bezier M = 4) beside this study (same transcription): "]
    parts = []
    for c in curves:
        J0, Jk = SEED_TABLE2[c.cost]
        mine = "-" if c.joint_J is None else \
            f"{_g(c.joint_J)} at k = {c.joint_k:.0f} N/m, ratio {_g(c.joint_normalised, 3)}"
        parts.append(f"{c.cost}: seed {_g(J0)} -> {_g(Jk)} (ratio {_g(Jk / J0, 3)}); here {_g(c.reference)} -> {mine}")
    return [lines[0] + "; ".join(parts) + ". The seed's Fig. 2 spans k up to its joint optima; the grid here "
            "extends Fig. 2's 0-7000 N/m to 25 kN/m for the same reason."]


def fig2_hzd_markdown(curves: list[Fig2Curve], failed: list[str], grid) -> str:
    """fig2_hzd.md: :func:`fig2_markdown` with the HZD study's description and Table II beside the seed's."""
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
    return fig2_markdown(curves, failed, title=FIG2_HZD_TITLE, intro=intro,
                         extra=fig2_hzd_seed_comparison(curves), optima_source="biped_hzd_<cost>_kfree")


def run_fig2_hzd(results: Path, workers: int = 1, solve: bool = True, progress=print, grid=FIG2_HZD_STIFFNESS,
                 changes: dict | None = None) -> list[Fig2Curve]:
    """Solve (or, with ``solve`` False, only read back) the HZD Fig. 2 study
    (:func:`fig2_hzd_chain`, one process per cost, at most ``workers`` at once) and write
    fig2_hzd.md, fig2_hzd.csv, fig2_hzd.png.  ``grid`` and ``changes`` as in the chain."""
    from concurrent.futures import ProcessPoolExecutor

    from spacegaits_ocp.plots.study import plot_fig2

    results = Path(results)
    t0 = time.perf_counter()
    if solve:
        results.mkdir(parents=True, exist_ok=True)
        _warm_hzd_kernels(progress)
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
        _say(progress, f"fig2 hzd {c}: {len(out[c]['rows'])} fixed-k cases and the joint optimum, "
                       f"{out[c]['wall_time_s']:.1f} s in this run ({out[c]['case_time_s']:.1f} s when solved)")
    rows = [r for c in COSTS for r in out[c]["rows"]]
    optima = {(c, "free"): _summary_optimum(c, "free", out[c]["joint"]) for c in COSTS}
    curves = fig2_curves(rows, optima, optima_source="biped_hzd_<cost>_kfree")
    failed = [f"{r['cost']} k = {r['design.k']:g} ({r['source']}): {r.get('reason')}"
              for r in rows if not r.get("success")]
    (results / "fig2_hzd.md").write_text(fig2_hzd_markdown(curves, failed, sorted(set(grid))))
    write_fig2_csv(curves, results / "fig2_hzd.csv")
    plot_fig2(curves, results / "fig2_hzd.png",
              title="Optimal cost at fixed stiffness by HZD (seed 000, Fig. 2); hollow: failed case")
    _say(progress, f"fig2 hzd: {time.perf_counter() - t0:.1f} s wall")
    return curves


def _warm_hzd_kernels(progress) -> None:
    """Compile the HZD kernels once in this process (before any worker needs them)."""
    from spacegaits_ocp import problem as problem_file
    from spacegaits_ocp.models.biped import build_biped
    from spacegaits_ocp.models.biped_hzd import build_biped_hzd
    from spacegaits_ocp.transcription.biped_common import robot_parameters
    from spacegaits_ocp.transcription.hzd import hzd_kernels

    prob = problem_file.load(resolve_problem(FIG2_HZD_PROBLEMS["J1"]))
    if prob["solver"]["compile"] != "auto":
        return
    model = build_biped()
    k = hzd_kernels(model, build_biped_hzd(model, prob["transcription"]["bezier_degree"]),
                    robot_parameters(prob), compile=True)
    if k.seconds:
        _say(progress, f"fig2 hzd: compiled the HZD kernels in {k.seconds:.0f} s (cached for later runs)")


# --------------------------------------------------------------------------- solved cases on disk
def fig2_base():
    """The free-collocation Fig. 2 base problem: :data:`FIG2_PROBLEM` with :data:`FIG2_CHANGES`."""
    from spacegaits_ocp import problem as problem_file

    return problem_file.load(resolve_problem(FIG2_PROBLEM)).with_changes(FIG2_CHANGES)


@dataclass
class StudyCase:
    """One solved problem of the study: its summary.json and, when solved in this run, the
    :class:`~spacegaits_ocp.solve.SolveReport` (for continuation starts)."""

    summary: dict
    report: object = None
    wall: float = 0.0


def solve_case(prob, out_dir: Path, starts: int, also_from=(), reuse: bool = True, progress=None,
               model=None) -> StudyCase:
    """Solve ``prob`` into ``out_dir`` (summary.json, trajectory.csv, plots), or read it back
    when ``out_dir/study_case.json`` records the same problem values and starts."""
    from spacegaits_ocp.records import solve_and_write

    out_dir = Path(out_dir)
    marker = out_dir / "study_case.json"
    stamp = {"problem": prob.digest(), "starts": starts}
    if reuse and marker.is_file() and (out_dir / "summary.json").is_file():
        info = json.loads(marker.read_text())
        if all(info.get(k) == v for k, v in stamp.items()):
            return StudyCase(json.loads((out_dir / "summary.json").read_text()), None, info.get("wall_time_s", 0.0))
    t0 = time.perf_counter()
    report, summary = solve_and_write(prob, out_dir, plots=True, starts=starts, workers=1,
                                      also_from=list(also_from), progress=progress)
    wall = time.perf_counter() - t0
    marker.write_text(json.dumps({**stamp, "wall_time_s": wall, "also_from": len(also_from)}, indent=2) + "\n")
    return StudyCase(summary, report, wall)


# --------------------------------------------------------------------------- gamma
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
    lines = ["# The J3 weight gamma (seed 000, finding (e))", "",
             ("Generated by `spacegaits study gamma`; do not edit by hand. J3 = gamma J1 + J2 with k free "
             f"(problems/biped_J3_kfree.toml, gamma set per case), each gamma solved from {GAMMA_STARTS} cold "
             "start(s) and from the optima of its neighbours (ascending, then descending pass), then once more "
             "ascending from the gait of the least fixed-k J3 of Fig. 2 (fig2.csv); the lowest successful J3 is "
             "kept; cases in gamma_cases/. `cold J3` is a cold-start-only solve (gamma_sweep/, `spacegaits sweep`) where "
             "one exists. Share = gamma J1 / J3."), "",
             "| gamma | J1 | J2 | J3 | share gamma J1 | regime | k_opt [N/m] | success | cold J3 | cold k |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for p in sorted(points, key=lambda p: p.gamma):
        c = cold.get(round(p.gamma, 12))
        lines.append(f"| {p.gamma:g} | {_g(p.J1)} | {_g(p.J2)} | {_g(p.J3)} | {100 * p.share_J1:.0f} % | "
                     f"{p.regime} | {max(p.k, 0.0):.0f} | {p.success} | {_g(c.J3) if c else '-'} | "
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


def _family_pass(results: Path, base, order, case_dir, changes, model, progress) -> None:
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
    seed = solve_case(fixed, Path(results) / "gamma_cases" / f"fig2_seed_k={k:g}", 1, model=model,
                      reuse=not missing)  # its solution is needed in memory only when a case is missing
    _say(progress, f"gamma pass 3: the fixed-k J3 gait at k = {k:g} N/m: J3 = {seed.summary['costs']['J3']:.5g}")
    prev = None
    for g in order:
        prob = base.with_changes({**(changes or {}), "gamma": g}, name=f"{base.name}__gamma={g:g}__fig2")
        seeds = [c.report.solution for c in (seed, prev) if c is not None and c.report is not None]
        prev = solve_case(prob, case_dir[g] / "fig2_seeded", 1, seeds, progress=progress, model=model)
        _say(progress, f"gamma = {g:g} (from the Fig. 2 gait): J3 = {prev.summary['costs']['J3']:.5g}, "
                       f"k = {prev.summary['design']['k']:.0f} N/m")


def fig2_cross_check(results: Path, points: list[GammaPoint]) -> str | None:
    """A line comparing the J3 optimum at the Fig. 2 problem's gamma with the least fixed-k J3 of
    fig2.csv (a fixed k is feasible for the k-free problem: a lower fixed-k J3 is a local optimum
    the continuation missed)."""
    from spacegaits_ocp import problem as problem_file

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
    from spacegaits_ocp import problem as problem_file
    from spacegaits_ocp.models.biped import build_biped
    from spacegaits_ocp.plots.study import plot_gamma

    results = Path(results)
    base = problem_file.load(resolve_problem(GAMMA_PROBLEM))
    order = sorted(values)
    case_dir = {g: results / "gamma_cases" / f"gamma={g:g}" for g in order}
    final: dict[float, StudyCase] = {}
    if solve:
        model = build_biped()
        first: dict[float, StudyCase] = {}
        prev = None
        for g in order:  # ascending: cold starts + the optimum at the next lower gamma
            prob = base.with_changes({**(changes or {}), "gamma": g}, name=f"{base.name}__gamma={g:g}__up")
            seeds = [prev.report.solution] if prev is not None and prev.report is not None else []
            first[g] = prev = solve_case(prob, case_dir[g] / "ascending", GAMMA_STARTS, seeds, progress=progress,
                                         model=model)
            _say(progress, f"gamma = {g:g} (ascending): J3 = {prev.summary['costs']['J3']:.5g}, "
                           f"k = {prev.summary['design']['k']:.0f} N/m")
        prev = None
        for g in reversed(order):  # descending: this gamma's ascending optimum + the next higher gamma's
            prob = base.with_changes({**(changes or {}), "gamma": g}, name=f"{base.name}__gamma={g:g}")
            seeds = [c.report.solution for c in (first[g], prev) if c is not None and c.report is not None]
            prev = solve_case(prob, case_dir[g], 1, seeds, progress=progress, model=model)
            _say(progress, f"gamma = {g:g} (descending): J3 = {prev.summary['costs']['J3']:.5g}, "
                           f"k = {prev.summary['design']['k']:.0f} N/m")
        _family_pass(results, base, order, case_dir, changes, model, progress)
    for g in order:  # the lower successful J3 of the descending pass and the Fig. 2-seeded pass
        for path in (case_dir[g] / "summary.json", case_dir[g] / "fig2_seeded" / "summary.json"):
            if not path.is_file():
                continue
            s = json.loads(path.read_text())
            old = final.get(g)
            if old is None or (s["success"], -s["costs"]["J3"]) > (old.summary["success"], -old.summary["costs"]["J3"]):
                final[g] = StudyCase(s)
    points = [gamma_point(g, final[g].summary) for g in order if g in final]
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
        w.writerow(["gamma", "J1", "J2", "J3", "share_J1", "k", "success"])
        for p in sorted(points, key=lambda p: p.gamma):
            w.writerow([f"{p.gamma:g}", f"{p.J1:.10g}", f"{p.J2:.10g}", f"{p.J3:.10g}", f"{p.share_J1:.6g}",
                        f"{p.k:.6g}", p.success])
    plot_gamma(points, list(cold.values()), optima, results / "gamma.png")
    return points


# --------------------------------------------------------------------------- fixed pose
@dataclass(frozen=True)
class PoseRow:
    """A cost with and without the fixed double-support pose (k free both times)."""

    cost: str
    free: float
    pose: float
    k_free: float
    k_pose: float
    success: bool
    seed_free: float | None = None
    seed_pose: float | None = None
    intervals_free: int | None = None
    intervals_pose: int | None = None

    @property
    def increase(self) -> float:
        """Relative cost increase from imposing the pose [-]."""
        return self.pose / self.free - 1.0

    @property
    def seed_increase(self) -> float | None:
        return None if self.seed_free is None else self.seed_pose / self.seed_free - 1.0


def pose_rows(pose_summaries: dict[str, dict], optima: dict) -> list[PoseRow]:
    """One :class:`PoseRow` per cost with a pose solve and a k-free optimum in comparison.csv."""
    rows = []
    for cost, s in pose_summaries.items():
        free = optima.get((cost, "free"))
        if free is None:
            continue
        rows.append(PoseRow(cost, free.J[cost], s["costs"][cost], free.k, float(s["design"]["k"]),
                            bool(s["success"]) and free.success, SEED_KOPT.get(cost), SEED_POSE.get(cost),
                            free.intervals, _intervals(s)))
    return rows


def final_configuration(trajectory_csv: Path) -> np.ndarray | None:
    """q (5,) at the last row (pre-impact) of a solve's trajectory.csv, or None without the file."""
    path = Path(trajectory_csv)
    if not path.is_file():
        return None
    rows = read_rows(path)
    return np.array([rows[-1][f"q{i}"] for i in range(1, 6)]) if rows else None


def pose_markdown(rows: list[PoseRow], summaries: dict[str, dict], angle: float,
                  free_final: dict | None = None) -> str:
    """pose.md; ``free_final``: {cost: q (5,) before impact of the unconstrained optimum}."""
    lines = ["# Fixed double-support pose (seed 000, finding (d))", "",
             ("Generated by `spacegaits study pose`; do not edit by hand. k free, with the pose "
             f"q(T) = (a, -a, 0, 0, a), a = {angle:.6g} rad ({np.degrees(angle):.4g} deg; torso upright, "
             f"legs at rest length, step length {2 * np.sin(angle):.4g} l0) imposed at impact "
             "(problems/study_pose_*.toml, `gait.fixed_pose = true`), beside the unconstrained k-free optimum "
             "of comparison.csv. The seed's pose vector is garbled in the OCR (\"[~ =, -m, 0, 0, ...]\"): "
             "the symmetric structure with zero deflections is legible, the angle pi/8 is this project's "
             "choice."), "",
             ("| cost | J (k free) | J (fixed pose) | increase | k free [N/m] | k pose [N/m] | success | "
             "seed J | seed J pose | seed increase |"), "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.cost} | {_g(r.free)} | {_g(r.pose)} | {100 * r.increase:+.0f} % | {r.k_free:.0f} | "
                     f"{r.k_pose:.0f} | {r.success} | {_g(r.seed_free)} | {_g(r.seed_pose)} | "
                     f"{'-' if r.seed_increase is None else f'{100 * r.seed_increase:+.0f} %'} |")
    lines += ["", "## The seed's finding (d), in numbers", "",
              ("Seed: imposing a fixed double-support pose raises the costs by 50-80 % (J1 7.587 -> 13.81, "
              "J2 0.0578 -> 0.087)."), ""]
    for r in rows:
        s = summaries[r.cost]
        meshes_differ = None not in (r.intervals_free, r.intervals_pose) and r.intervals_free != r.intervals_pose
        verdict = ("holds" if 0.5 <= r.increase <= 0.8 else
                   "holds qualitatively (a rise), outside 50-80 %" if r.increase > 0 else
                   f"does NOT hold: no increase, but the two optima are on different meshes ({r.intervals_pose} "
                   f"intervals with the pose, after refinement, against {r.intervals_free}); with the inputs "
                   "constant on each interval a finer mesh gives the motors more freedom, so this is not a "
                   "like-for-like comparison" if meshes_differ else
                   "does NOT hold: no increase (the pose gait is feasible for the unconstrained problem, whose "
                   "solve missed this better local optimum)")
        g = s.get("gait", {})
        lines.append(f"**{r.cost}:** {_g(r.free)} -> {_g(r.pose)} ({100 * r.increase:+.0f} %): {verdict}. "
                     f"Pose gait: step {_g(g.get('step_length'))} m in {_g(g.get('step_time'))} s, k "
                     f"{r.k_free:.0f} -> {r.k_pose:.0f} N/m." + ("" if r.success else
                                                                  f" Solve FAILED: {s.get('reason')}."))
        q = (free_final or {}).get(r.cost)
        if q is not None:
            dev = np.abs(q - fixed_pose_of(angle))
            lines[-1] += (f" The unconstrained optimum ends its step at q = ({', '.join(f'{v:.4g}' for v in q)}), "
                          f"max |q(T) - pose| = {dev.max():.3g} (rad / m): "
                          + ("it already ends its step close to this pose." if dev.max() < 0.05
                             else "far from this pose."))
        lines.append("")
    return "\n".join(lines)


def run_pose(results: Path, solve: bool = True, progress=print, changes: dict | None = None) -> list[PoseRow]:
    """Solve (or read back) the fixed-pose problems and write pose.md, pose.csv, pose.png
    (``changes``: further problem changes, e.g. a coarse mesh for tests)."""
    from spacegaits_ocp import problem as problem_file
    from spacegaits_ocp.plots.study import plot_pose

    results = Path(results)
    summaries = {}
    angle = None
    for cost, file in POSE_PROBLEMS.items():
        prob = problem_file.load(resolve_problem(file))
        if changes:
            prob = prob.with_changes(changes)
        angle = prob["gait"]["pose_angle"]
        out = results / f"pose_{cost}_kfree"
        if solve:
            case = solve_case(prob, out, prob["solver"]["starts"], progress=progress)
            summaries[cost] = case.summary
        elif (out / "summary.json").is_file():
            summaries[cost] = json.loads((out / "summary.json").read_text())
    optima = known_optima(results)
    rows = pose_rows(summaries, optima)
    if not rows:
        raise InputError(str(results), "pose_J1_kfree, pose_J2_kfree", "none solved",
                         "solved cases (run without --no-solve) and k-free optima in comparison.csv")
    free_final = {r.cost: final_configuration(results / f"{r.cost}_kfree" / "trajectory.csv") for r in rows}
    (results / "pose.md").write_text(pose_markdown(rows, summaries, angle, free_final))
    with open(results / "pose.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cost", "J_free", "J_pose", "increase", "k_free", "k_pose", "success", "seed_J_free",
                    "seed_J_pose"])
        for r in rows:
            w.writerow([r.cost, f"{r.free:.10g}", f"{r.pose:.10g}", f"{r.increase:.6g}", f"{r.k_free:.6g}",
                        f"{r.k_pose:.6g}", r.success, r.seed_free, r.seed_pose])
    plot_pose(rows, results / "pose.png")
    return rows


# --------------------------------------------------------------------------- command line
PARTS = ("fig2", "fig2_hzd", "gamma", "pose")


def _say(progress, msg: str) -> None:
    if progress:
        progress(msg)


def run(part: str, results: Path = Path("results/biped"), workers: int = 1, solve: bool = True,
        progress=print):
    """Run one part of the study (see the module docstring)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if part not in PARTS:
        raise InputError("command line", "part", part, "one of " + ", ".join(PARTS))
    results = Path(results)
    if part == "fig2_hzd":  # self-contained: solves its own k = 0 and k-free HZD optima
        return run_fig2_hzd(results, workers=workers, solve=solve, progress=progress)
    if not known_optima(results):
        raise InputError(str(results), "comparison.csv", "missing", "a directory with the results of "
                         "`spacegaits compare problems/biped_J1_kfree.toml --out DIR` (--results DIR)")
    if part == "fig2":
        return run_fig2(results, workers=workers, solve=solve, progress=progress)
    if part == "gamma":
        return run_gamma(results, solve=solve, progress=progress)
    return run_pose(results, solve=solve, progress=progress)


def main(argv=None) -> int:
    import sys

    from spacegaits_ocp.cli import main as cli_main

    return cli_main(["study", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(main())
