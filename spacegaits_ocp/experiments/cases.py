"""Stored cases: the result directories of a sweep's or a study's cases, read back instead of
solved again, so that an interrupted experiment resumes where it stopped.

A case directory holds what :func:`spacegaits_ocp.records.write_result` writes and the marker
``case.json``, written after the results, which records what the case was solved for:

``problem``      :meth:`~spacegaits_ocp.problem.Problem.digest` of the case's problem;
``starts``       its multistart (None: the file's ``solver.starts``);
``seed``         the seed of its random guesses (None: the file's ``solver.seed``);
``guess``        SHA-1 of the decision vector by block it was also started from (an HZD
                 continuation start) or None;
``mode``         (sweeps) ``"cold"`` (solved on its own) or ``"chain"`` (a point of a chain);
``after``        (chained sweep cases) SHA-1 of the predecessor's ``solution.json`` it was
                 started from, None for the first point of a chain;
``wall_time_s``  the solve's wall time [s];
``also_from``    how many further starts came from other solutions;
``blocks``       (HZD studies) the optimum's decision vector by block, a continuation start for
                 another case after this one is read back;
``error``        (sweeps) why the case's solve raised: such a marker is never read back.

A case is read back when its marker's :data:`STAMP_KEYS` are the ones asked for, it has no
``error`` and ``summary.json`` is there; otherwise it is solved (:func:`solve_case`).  The marker
is written atomically (a watcher never reads half of it).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.records import solve_and_write
from spacegaits_ocp.records.common import read_summary, write_json
from spacegaits_ocp.solve.hzd_solution import BlocksStart

#: The marker file of a stored case.
MARKER = "case.json"
#: The marker's keys that must match for a case to be read back.
STAMP_KEYS = ("problem", "starts", "seed", "guess", "mode", "after")


def guess_digest(blocks: dict | None) -> str | None:
    """SHA-1 of a decision vector by block (None for no blocks)."""
    if not blocks:
        return None
    h = hashlib.sha1()
    for name in sorted(blocks):
        h.update(name.encode())
        h.update(np.ascontiguousarray(blocks[name], dtype=float).tobytes())
    return h.hexdigest()


@dataclass
class GuessStart(BlocksStart):
    """A start from a decision vector by block (:class:`~spacegaits_ocp.solve.hzd_solution.BlocksStart`)
    that also carries the design it was solved at: the design search that solves a k-free
    problem labels each further start by its ``design["k"]``
    (:func:`~spacegaits_ocp.solve.search.search_solve`), which a bare BlocksStart lacks."""

    design: dict = field(default_factory=dict)

    @classmethod
    def of(cls, blocks: dict) -> GuessStart:
        """The start of ``blocks`` (their ``k`` block, when there is one, as ``design["k"]`` [N/m])."""
        k = blocks.get("k")
        return cls(blocks, {"k": float(np.ravel(k)[0])} if k is not None else {})


def solution_digest(result_dir) -> str:
    """SHA-1 of a result directory's ``solution.json`` (what a chained case was started from)."""
    return hashlib.sha1((Path(result_dir) / "solution.json").read_bytes()).hexdigest()


def case_stamp(problem, starts: int | None = None, seed: int | None = None, guess: dict | None = None,
               mode: str | None = None, after=None) -> dict:
    """What a case is solved for: the marker keys :data:`STAMP_KEYS` (``after``: the result
    directory of the predecessor it is started from, recorded by :func:`solution_digest`)."""
    return {"problem": problem.digest(), "starts": starts, "seed": seed, "guess": guess_digest(guess),
            "mode": mode, "after": solution_digest(after) if after is not None else None}


@dataclass
class StoredCase:
    """One case of an experiment, solved in this run or read back.

    Attributes
    ----------
    summary : dict
        Its summary.json.
    result : SolveResult or None
        The solve's result when solved in this run (its solution starts other cases).
    blocks : dict or None
        The optimum's decision vector by block when kept (HZD studies).
    wall : float
        The solve's wall time when it was solved [s].
    reused : bool
        Read back from disk.
    marker : dict
        Its marker's content when read back.
    """

    summary: dict
    result: object = None
    blocks: dict | None = None
    wall: float = 0.0
    reused: bool = False
    marker: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])

    def cost(self, name: str) -> float:
        """The optimum's value of cost ``name`` [-]."""
        return float(self.summary["costs"][name])

    @property
    def k(self) -> float:
        """The optimum's leg stiffness [N/m]."""
        return float(self.summary["design"]["k"])

    def start(self):
        """A start for another case from this optimum: the solution when solved in this run, else
        the kept blocks (:class:`GuessStart`), else None."""
        if self.result is not None:
            return self.result.solution
        return GuessStart.of(self.blocks) if self.blocks else None


def read_case(out_dir, stamp: dict) -> StoredCase | None:
    """The case in ``out_dir`` when its marker matches ``stamp`` (:func:`case_stamp`), else None."""
    out_dir = Path(out_dir)
    marker = out_dir / MARKER
    if not (marker.is_file() and (out_dir / "summary.json").is_file()):
        return None
    try:
        info = json.loads(marker.read_text())
        summary = read_summary(out_dir)
    except (OSError, json.JSONDecodeError):
        return None
    if info.get("error") or any(info.get(k) != stamp.get(k) for k in STAMP_KEYS):
        return None
    blocks = {k: np.array(v) for k, v in info["blocks"].items()} if info.get("blocks") else None
    return StoredCase(summary, None, blocks, float(info.get("wall_time_s", 0.0)), True, info)


def mark_case(out_dir, stamp: dict, wall: float, also_from: int = 0, blocks: dict | None = None,
              extra: dict | None = None) -> None:
    """Write the marker of a case solved into ``out_dir`` (after its results; ``extra``: further
    keys, e.g. a sweep's winning start or an ``error``)."""
    info = {**stamp, "wall_time_s": wall, "also_from": also_from, **(extra or {})}
    if blocks:
        info["blocks"] = {k: np.asarray(v).tolist() for k, v in blocks.items()}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / (MARKER + ".tmp")
    write_json(tmp, info, indent=None if blocks else 2)
    os.replace(tmp, out_dir / MARKER)


def solve_case(problem, out_dir, starts: int | None = None, also_from=(), guess: dict | None = None,
               keep_blocks: bool = False, seed: int | None = None, plots="none", reuse: bool = True,
               solve: bool = True, progress=None) -> StoredCase:
    """Solve ``problem`` into ``out_dir``, or read it back when it is stored there.

    Parameters
    ----------
    problem : Problem
    out_dir : path
        The case directory (summary.json, trajectory.csv, plots, ``case.json``).
    starts, seed : int, optional
        The multistart and its seed (None: the file's).  ``starts = 0``: only from the given
        starts (``also_from``, ``guess``), by the local driver with the first as its warm start,
        so that a k-free problem is solved from them alone (no design search).
    also_from : sequence
        Further starts (solutions of compatible problems; not part of the stamp).
    guess : dict, optional
        A decision vector by block (another HZD case's ``blocks``): a further start, recorded in
        the stamp by its digest.
    keep_blocks : bool
        Store the optimum's decision vector in the marker (HZD continuation starts after a
        read-back).
    plots : bool or str
        The case directory's figures (:data:`~spacegaits_ocp.records.common.PLOTS`; default none).
    reuse : bool
        Read a matching stored case back (False: always solve).
    solve : bool
        False: a case that is not stored is an :class:`~spacegaits_ocp.errors.InputError`.
    progress : callable, optional
        The solve's progress lines.
    """
    out_dir = Path(out_dir)
    stamp = case_stamp(problem, starts, seed, guess)
    if reuse:
        case = read_case(out_dir, stamp)
        if case is not None:
            return case
    if not solve:
        raise InputError(str(out_dir), MARKER, "missing or stale", "a solved case (run without --no-solve)")
    starts_from = list(also_from) + ([GuessStart.of(guess)] if guess else [])
    # starts = 0: only from the given starts, by the local driver (the first as its warm start):
    # for a k-free problem that skips the design search, which begins from cold starts
    warm = starts_from.pop(0) if starts == 0 and starts_from else None
    t0 = time.perf_counter()
    result, summary = solve_and_write(problem, out_dir, plots=plots, starts=starts, seed=seed, workers=1,
                                      warm=warm, also_from=starts_from, progress=progress)
    wall = time.perf_counter() - t0
    blocks = getattr(result.solution, "blocks", None) if keep_blocks else None
    mark_case(out_dir, stamp, wall, len(starts_from) + (warm is not None), blocks)
    return StoredCase(summary, result, blocks, wall, False)


def lower_case(a: StoredCase | None, b: StoredCase | None, cost: str) -> StoredCase | None:
    """The better of two cases by the rule of :func:`spacegaits_ocp.solve.continuation.better`
    (a successful one before a failed one, then the lower ``cost``); None when both are None."""
    cands = [c for c in (a, b) if c is not None]
    return min(cands, key=lambda c: (not c.success, c.cost(cost))) if cands else None
