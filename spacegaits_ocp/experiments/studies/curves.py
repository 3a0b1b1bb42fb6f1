"""The fixed-stiffness curves of Fig. 2 (seed 000): the optimal cost at each fixed k beside the
jointly optimised k, by free collocation (:mod:`.fig2`) or by HZD (:mod:`.fig2_hzd`).

The code works on rows like those of ``sweep.csv`` (``cost``, ``design.k``, J1, J2, J3,
``success``, ``source``) and is independent of any solve.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.experiments.studies.common import COSTS, fmt

#: The least-cost region of a fixed-k curve: grid costs within this fraction of its minimum.
LEAST_COST_WITHIN = 0.10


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


def fig2_findings(curves: list[Fig2Curve], optima_source: str = "comparison.csv") -> list[str]:
    """The seed's claims about Fig. 2, in numbers, one paragraph per cost."""
    lines = []
    for c in curves:
        i = c.best_index
        lo, hi = c.least_cost_region()
        head = (f"**{c.cost}:** least fixed-k cost {fmt(c.J[i])} at k = {c.k[i]:g} N/m "
                f"({fmt(c.normalised[i], 3)} of J(k = 0) = {fmt(c.reference)}); ")
        if c.joint_k is None:
            lines.append(head + f"no joint optimum in {optima_source} to compare with.")
            continue
        inside = lo <= c.joint_k <= hi
        head += (f"jointly optimised k = {c.joint_k:.0f} N/m with J = {fmt(c.joint_J)} "
                 f"({fmt(c.joint_normalised, 3)} of J(k = 0)). ")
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
            head += (f"The fixed-k curve at the joint k (log-interpolated) is {fmt(at)}, {on:.4g} times the "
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


def curves_markdown(curves: list[Fig2Curve], failed: list[str], title: str, intro: str, extra: list[str] = (),
                    optima_source: str = "comparison.csv") -> str:
    """A Fig. 2 markdown file: ``title``, the ``intro`` paragraph, the table (each cost and its
    ratio to J(k = 0)), each source's own optima, the findings and the ``extra`` paragraphs
    (:func:`~.fig2.fig2_markdown`, :func:`~.fig2_hzd.fig2_hzd_markdown`)."""
    ks = sorted({float(k) for c in curves for k in c.k})
    head = "| k [N/m] | " + " | ".join(f"{c.cost} | {c.cost} / {c.cost}(0)" for c in curves) + " |"
    lines = [title, "", intro, "",
             head, "|" + "---|" * (1 + 2 * len(curves))]
    for k in ks:
        cells = [f"{k:g}"]
        for c in curves:
            idx = np.flatnonzero(c.k == k)
            if not len(idx):
                cells += ["-", "-"]
                continue
            i = idx[0]
            J, r = fmt(c.J[i]), fmt(c.normalised[i], 3)
            cells += ([J, r] if c.success[i] else [f"({J})", f"({r})"])
        lines.append("| " + " | ".join(cells) + " |")
    joint = ["joint: " + ", ".join(f"{c.cost} k = {fmt(c.joint_k, 5)}" for c in curves)]
    for c in curves:
        joint += [fmt(c.joint_J), fmt(c.joint_normalised, 3)]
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
                    cells.append(fmt(col[idx[0]]) if col is not None and len(idx) else "-")
            lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Normalisation J(k = 0): " + "; ".join(
        f"{c.cost} = {fmt(c.reference)} ({c.reference_source})" for c in curves), ""]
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
    """fig2.csv (or fig2_hzd.csv): one row per cost and k."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cost", "k", "J", "J_over_J0", "success", "J0", "joint_k", "joint_J"])
        for c in curves:
            for i in range(len(c.k)):
                w.writerow([c.cost, f"{c.k[i]:g}", f"{c.J[i]:.10g}", f"{c.normalised[i]:.10g}",
                            bool(c.success[i]), f"{c.reference:.10g}", fmt(c.joint_k, 10), fmt(c.joint_J, 10)])


def curve_row(cost: str, k: float, summary: dict, source: str) -> dict:
    """A sweep.csv-like row of one fixed-k case for :func:`fig2_curves`."""
    return {"cost": cost, "design.k": k, "success": bool(summary["success"]), "reason": summary.get("reason"),
            **{c: summary["costs"][c] for c in COSTS}, "source": source}
