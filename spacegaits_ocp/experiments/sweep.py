"""Parameter studies: one solve per combination of problem-file values.

A study is a base problem and ``--set KEY=V1,V2,..`` options (``table.key``, or a
top-level key such as ``cost``); the cases are their Cartesian product, in the order
the options were given (the last one varies fastest).  Each case is an ordinary
problem (validated like a file: a bad value is an input error naming the key) solved
by the same back end as ``spacegaits solve`` into ``OUT/cases/<case>/`` (no figures unless
asked for).

Finished work is never lost: ``sweep.csv`` is rewritten after every finished case,
and a case whose directory already holds the result of the same problem (same base
file content, same values, same multistart; :mod:`spacegaits_ocp.experiments.cases`) is read
back instead of solved again, so an interrupted study resumes where it stopped.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.cases import case_stamp, mark_case, read_case
from spacegaits_ocp.problem import RENAMED, Problem
from spacegaits_ocp.records import solve_and_write

EXECUTORS = ("local", "dask")


@dataclass(frozen=True)
class Setting:
    """One ``--set`` option: a problem key and the values it takes.

    Attributes
    ----------
    key : str
        ``table.key`` (or a top-level key).
    values : tuple
        Values, converted to the key's type.
    """

    key: str
    values: tuple


@dataclass(frozen=True)
class SweepCase:
    """One combination of values.

    Attributes
    ----------
    index : int
        Position in the study (0-based).
    changes : dict
        ``{"table.key": value}`` applied to the base problem.
    """

    index: int
    changes: dict

    @property
    def name(self) -> str:
        parts = [f"{k.rpartition('.')[2]}={_fmt(v)}" for k, v in self.changes.items()]
        return f"case_{self.index:03d}_" + "_".join(parts).replace("/", "-").replace(" ", "")


@dataclass
class SweepResult:
    """A finished (or partly finished) study.

    Attributes
    ----------
    rows : list of dict
        One row of ``sweep.csv`` per finished case, in case order.
    out_dir : pathlib.Path
    reused : int
        Cases read back from an earlier run instead of solved.
    failed : int
        Cases whose solve or checks failed (their row says why).
    """

    rows: list = field(default_factory=list)
    out_dir: Path | None = None
    reused: int = 0
    failed: int = 0


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _lookup(problem: Problem, key: str, source: str):
    table, _, sub = key.rpartition(".")
    values = problem.values
    if table not in values or sub not in values[table]:
        if key in RENAMED:
            raise InputError(source, "--set", key, f"renamed: use {RENAMED[key]}")
        known = [f"{t}.{k}" if t else k for t, keys in values.items() for k in keys if k != "name"]
        raise InputError(source, "--set", key, "a key of the problem file: " + ", ".join(known))
    return values[table][sub]


def _convert(text: str, current, key: str, source: str):
    text = text.strip()
    try:
        if isinstance(current, bool):
            if text.lower() not in ("true", "false"):
                raise ValueError
            return text.lower() == "true"
        if isinstance(current, int):
            return int(text)
        if isinstance(current, float) or current is None:
            return float(text)
        return text
    except ValueError:
        kind = type(current).__name__ if current is not None else "float"
        raise InputError(source, f"--set {key}", text, f"values of type {kind}") from None


def parse_setting(option: str, problem: Problem, source: str = "command line") -> Setting:
    """``KEY=V1,V2,..`` or, for numbers, ``KEY=START:STOP:COUNT`` (COUNT values from START
    to STOP inclusive, evenly spaced)."""
    key, eq, spec = option.partition("=")
    key = key.strip()
    if not eq or not key or not spec.strip():
        raise InputError(source, "--set", option, "KEY=V1,V2,.. or KEY=START:STOP:COUNT")
    current = _lookup(problem, key, source)
    if ":" in spec and not isinstance(current, (str, bool)):
        parts = spec.split(":")
        if len(parts) != 3:
            raise InputError(source, f"--set {key}", spec, "START:STOP:COUNT")
        start, stop = (_convert(p, 0.0, key, source) for p in parts[:2])
        try:
            count = int(parts[2])
        except ValueError:
            count = 0
        if count < 1:
            raise InputError(source, f"--set {key}", parts[2], "COUNT: an integer >= 1")
        grid = np.linspace(start, stop, count)
        values = tuple(round(v) for v in grid) if isinstance(current, int) else tuple(float(v) for v in grid)
    else:
        values = tuple(_convert(v, current, key, source) for v in spec.split(","))
    return Setting(key, values)


def cases(settings: list[Setting]) -> list[SweepCase]:
    """The Cartesian product of the settings, the last varying fastest."""
    keys = [s.key for s in settings]
    return [SweepCase(i, dict(zip(keys, combo)))
            for i, combo in enumerate(itertools.product(*(s.values for s in settings)))]


def case_problem(base: Problem, case: SweepCase) -> Problem:
    """The base problem with the case's values (validated: bad values raise InputError)."""
    return base.with_changes(case.changes, name=f"{base.name}__{case.name}")


def row_of(case: SweepCase, summary: dict, wall: float) -> dict:
    """One row of sweep.csv: the case's values, then verdict, costs, design, gait, solver."""
    row = {"case": case.index, **case.changes,
           "success": summary.get("success"), "status": summary.get("status"),
           "reason": summary.get("reason", "")}
    for group in ("costs", "design", "gait"):
        for k, v in (summary.get(group) or {}).items():
            if not isinstance(v, (dict, list)):
                row[f"{group}.{k}" if group != "costs" else k] = v
    solver = summary.get("solver") or {}
    row["iterations"] = solver.get("iterations")
    row["wall_time_s"] = round(wall, 3)
    hb = summary.get("hildebrand") or {}
    row["gait_class"] = hb.get("gait")
    row["mean_duty_factor"] = mean_duty_factor(hb)
    row["phase_relationship"] = hb.get("phase_relationship")
    return row


def mean_duty_factor(hildebrand: dict) -> float | None:
    """Mean over the feet of summary.json's ``hildebrand.duty_factor`` (a number or per foot)."""
    df = hildebrand.get("duty_factor")
    if isinstance(df, dict):
        vals = [v for v in df.values() if isinstance(v, (int, float))]
        return float(np.mean(vals)) if vals else None
    return float(df) if isinstance(df, (int, float)) else None


def _solve_case(base: Problem, case: SweepCase, case_dir: str, starts, seed, plots) -> tuple[dict, float]:
    """Solve one case in this process; returns its summary and wall time [s]."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    prob = case_problem(base, case)
    t0 = time.perf_counter()
    _, summary = solve_and_write(prob, Path(case_dir), plots=plots, starts=starts, workers=1, seed=seed,
                                 progress=None)
    return summary, time.perf_counter() - t0


def write_csv(rows: list[dict], path: Path) -> None:
    """sweep.csv with the union of the rows' columns, in first-seen order."""
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) and math.isfinite(v) else v)
                        for k, v in r.items()})


def run_sweep(base: Problem, settings: list[Setting], out_dir: Path, workers: int = 1,
              starts: int | None = None, seed: int | None = None, plots: bool | str = False,
              executor: str = "local", scheduler: str | None = None, progress=None) -> SweepResult:
    """Solve every case (in ``workers`` processes, or on a dask cluster) and write sweep.csv.

    Parameters
    ----------
    base : Problem
    settings : list of Setting
    out_dir : pathlib.Path
        Receives ``sweep.csv``, ``cases/<case>/`` and the plots.
    workers : int
        Local processes (``executor = "local"``).
    starts, seed : int, optional
        Override the problem's multistart for every case.
    plots : bool or str
        Per-case figures (:data:`~spacegaits_ocp.records.common.PLOTS`; default none; the
        command writes the study's own plots).
    executor : str
        ``"local"`` or ``"dask"`` (``scheduler``: address of a running dask scheduler;
        without it a local dask cluster of ``workers`` processes).
    progress : callable, optional
        Receives one line per finished case.
    """
    if executor not in EXECUTORS:
        raise InputError("command line", "--executor", executor, "one of " + ", ".join(EXECUTORS))
    todo = cases(settings)
    # every case validated (a bad value raises here) before any is solved
    stamps = {c.index: case_stamp(case_problem(base, c), starts, seed) for c in todo}
    out_dir = Path(out_dir)
    (out_dir / "cases").mkdir(parents=True, exist_ok=True)
    result = SweepResult(out_dir=out_dir)
    done: dict[int, dict] = {}

    def finish(case: SweepCase, summary: dict, wall: float, reused: bool) -> None:
        if not reused:
            mark_case(out_dir / "cases" / case.name, stamps[case.index], wall)
        row = row_of(case, summary, wall)
        done[case.index] = row
        result.reused += reused
        result.failed += not summary.get("success", False)
        write_csv([done[i] for i in sorted(done)], out_dir / "sweep.csv")
        if progress:
            costs = ", ".join(f"{k} = {summary['costs'][k]:.5g}" for k in summary.get("costs", {}))
            verdict = "success" if summary.get("success") else f"FAILED ({summary.get('reason', '')})"
            progress(f"[{len(done)}/{len(todo)}] {case.name}: {verdict}; {costs}"
                     + (" (earlier result)" if reused else f"; {wall:.1f} s"))

    pending = []
    for c in todo:
        old = read_case(out_dir / "cases" / c.name, stamps[c.index])
        if old is not None:
            finish(c, old.summary, old.wall, True)
        else:
            pending.append(c)

    args = [(base, c, str(out_dir / "cases" / c.name), starts, seed, plots) for c in pending]
    if executor == "dask":
        _run_dask(args, pending, finish, scheduler, workers)
    elif workers > 1 and len(pending) > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(pending))) as pool:
            futures = {pool.submit(_solve_case, *a): c for a, c in zip(args, pending)}
            for fut in as_completed(futures):
                summary, wall = fut.result()
                finish(futures[fut], summary, wall, False)
    else:
        for a, c in zip(args, pending):
            summary, wall = _solve_case(*a)
            finish(c, summary, wall, False)
    result.rows = [done[i] for i in sorted(done)]
    return result


def _run_dask(args, pending, finish, scheduler: str | None, workers: int) -> None:
    try:
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise InputError("command line", "--executor", "dask",
                         "an installed dask.distributed (pip install -e '.[dask]'), or --executor local") from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)
        client = Client(cluster)
    try:
        futures = {client.submit(_solve_case, *a, pure=False): c for a, c in zip(args, pending)}
        by_key = {f.key: c for f, c in futures.items()}
        for fut in dask_completed(list(futures)):
            summary, wall = fut.result()
            finish(by_key[fut.key], summary, wall, False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
