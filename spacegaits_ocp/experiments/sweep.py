"""Parameter studies: one solve per combination of problem-file values.

A study is a base problem and ``--set KEY=V1,V2,..`` options (``table.key``, or a
top-level key such as ``cost``); the cases are their Cartesian product, in the order
the options were given (the last one varies fastest).  Each case is an ordinary
problem (validated like a file: a bad value is an input error naming the key) solved
by the same back end as ``spacegaits solve`` into ``OUT/cases/<case>/`` (no figures unless
asked for).

Continuation (the default): the cases that share every value but the chain key's (by
default the last ``--set`` key) form a chain, ordered as that key's values were given; a
chain is solved whole, in order, in one worker
(:func:`~spacegaits_ocp.solve.continuation.problem_chain`), the chains in parallel.  Its first
case is solved from its own starts (the file's ``solver.starts`` or ``starts``), every later
one from its predecessor's solution *as stored in the predecessor's result directory*
(:func:`~spacegaits_ocp.records.read_solution`) and, when ``starts`` is given, from that many
cold starts too, the better kept.  Hence a case's result depends only on the file, the values
and the chain, never on the worker count, the completion order or where a resumed run
restarted.  ``rescue = True``: a later case whose start from its predecessor fails is also
solved from its own cold starts (the better kept; mode ``"chain+rescue"`` in its marker).
``cold = True``: every case on its own.  A case whose solve raises is recorded
with the reason; the next case of its chain is then solved as a first one.

Finished work is never lost: ``sweep.csv`` is rewritten after every finished case,
and a case whose directory already holds the result of the same problem (same base
file content, same values, same multistart, same mode and, for a chained case, the same
stored predecessor; :mod:`spacegaits_ocp.experiments.cases`) is read back instead of solved
again, so an interrupted study resumes where it stopped, each chain from its last finished
case's stored solution.  SIGINT and SIGTERM stop the workers at once (local processes are
killed; dask's futures cancelled), write ``sweep.csv`` and raise :class:`SweepInterrupted`.
"""

from __future__ import annotations

import csv
import ctypes
import itertools
import json
import logging
import math
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.experiments.cases import MARKER, case_stamp, mark_case, read_case
from spacegaits_ocp.problem import RENAMED, Problem
from spacegaits_ocp.records import read_solution, write_result
from spacegaits_ocp.solve.continuation import problem_chain

EXECUTORS = ("local", "dask")
#: The modes of a study (the ``mode`` of a case's marker): chained, chained with cold starts
#: where the predecessor's start fails, every case on its own.
CHAIN, RESCUE, COLD = "chain", "chain+rescue", "cold"
#: How often the parent looks for finished cases of the running chains [s].
POLL = 0.25


class SweepInterrupted(BaseException):
    """SIGINT or SIGTERM stopped a sweep (its workers are stopped, sweep.csv written).  A
    BaseException, as KeyboardInterrupt: a case's ``except Exception`` (a failed case, the
    sweep goes on) must not take it for a failure of the case being solved.

    Attributes
    ----------
    signum : int
    finished : int
        Cases in sweep.csv.
    """

    def __init__(self, signum: int, finished: int = 0):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum
        self.finished = finished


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


def chains(settings: list[Setting], chain: str | None = None, cold: bool = False) -> list[list[SweepCase]]:
    """The study's cases by chain: those that share every value but ``chain``'s (default: the
    last setting's key), each chain in the order of that key's values; ``cold``: one case each."""
    todo = cases(settings)
    if cold and chain is not None:
        raise InputError("command line", "--chain", chain, "no --chain with --cold")
    if cold:
        return [[c] for c in todo]
    keys = [s.key for s in settings]
    key = keys[-1] if chain is None else chain
    if key not in keys:
        raise InputError("command line", "--chain", key, "one of the --set keys: " + ", ".join(keys))
    groups: dict[tuple, list[SweepCase]] = {}
    for c in todo:  # the product keeps the chain key's order within each group
        groups.setdefault(tuple(v for k, v in c.changes.items() if k != key), []).append(c)
    return list(groups.values())


def row_of(case: SweepCase, summary: dict, wall: float, marker: dict | None = None) -> dict:
    """One row of sweep.csv: the case's values, then verdict, costs, design, gait, solver
    (``start``: which start won, ``iterations_total``: of every solve of the case, from its
    marker)."""
    row = {"case": case.index, **case.changes,
           "success": summary.get("success"), "status": summary.get("status"),
           "reason": summary.get("reason", "")}
    for group in ("costs", "design", "gait"):
        for k, v in (summary.get(group) or {}).items():
            if not isinstance(v, (dict, list)):
                row[f"{group}.{k}" if group != "costs" else k] = v
    solver = summary.get("solver") or {}
    row["iterations"] = solver.get("iterations")
    row["start"] = (marker or {}).get("start")
    row["iterations_total"] = (marker or {}).get("iterations_total")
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


def _die_with_parent(parent: int) -> None:
    """Make this worker process die with the sweep's process ``parent``: Linux's
    ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, elsewhere a thread that polls ``os.getppid``."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
        else:
            if os.getppid() != parent:  # the parent died before the prctl
                os._exit(1)
            return

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker_init(parent: int) -> None:
    """A local worker: dies with the sweep, leaves SIGINT / SIGTERM to it (the parent kills it)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)


def _stamp(problem: Problem, starts, seed, mode: str, after: Path | None) -> dict:
    return case_stamp(problem, starts, seed, mode=mode, after=after)


def _solve_chain(base: Problem, chain: list[SweepCase], out_dir: str, starts, seed, plots, mode: str,
                 after: str | None, notify=None) -> None:
    """Solve a chain's cases in order in this process, each into its case directory with its
    marker (``after``: the stored predecessor of the first one, or None; ``notify()``: called
    after each marker).  A case that raises gets a marker with the ``error``; the next one is
    then solved as a first case."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    problems = [case_problem(base, c) for c in chain]
    dirs = [Path(out_dir) / "cases" / c.name for c in chain]
    first, prev = 0, (Path(after) if after else None)
    while first < len(chain):
        first = _solve_part(problems, dirs, first, prev, starts, seed, plots, mode, notify)
        prev = None


def _solve_part(problems, dirs, first: int, prev: Path | None, starts, seed, plots, mode: str, notify) -> int:
    """Cases ``first, ..`` of a chain (the first from the stored ``prev`` when given) by
    :func:`~spacegaits_ocp.solve.continuation.problem_chain`; returns how far it came: the end,
    or one past the case that raised."""
    solved = []
    clock = [time.perf_counter()]

    def before(j: int) -> Path | None:
        return dirs[j - 1] if j > first else prev

    def done(i: int, step) -> None:
        j = first + i
        write_result(step.result, dirs[j], plots=plots)
        mark_case(dirs[j], _stamp(problems[j], starts, seed, mode, before(j)), time.perf_counter() - clock[0],
                  also_from=int(before(j) is not None),
                  extra={"start": step.source, "iterations_total": step.iterations})
        solved.append(j)
        clock[0] = time.perf_counter()
        if notify is not None:
            notify()

    def start_of(i: int, step, problem):
        return read_solution(dirs[first + i], problem, source=str(dirs[first + i]), key="solution.json")

    try:
        start = read_solution(prev, problems[first], source=str(prev), key="solution.json") \
            if prev is not None else None
        problem_chain(problems[first:], cold_first=starts, cold_rest=starts if starts is not None else 0,
                      progress=None, start=start, start_of=start_of, done=done, rescue=mode == RESCUE,
                      seed=seed, workers=1)
        return len(problems)
    except Exception as err:  # noqa: BLE001 -- any failure of a case is recorded; the sweep goes on
        j = first + len(solved)
        mark_case(dirs[j], _stamp(problems[j], starts, seed, mode, None), time.perf_counter() - clock[0],
                  extra={"error": f"{type(err).__name__}: {err}".splitlines()[0]})
        if notify is not None:
            notify()
        return j + 1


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
              executor: str = "local", scheduler: str | None = None, progress=None,
              chain: str | None = None, cold: bool = False, rescue: bool = False) -> SweepResult:
    """Solve every case (its chains in ``workers`` processes, or on a dask cluster) and write
    sweep.csv.

    Parameters
    ----------
    base : Problem
    settings : list of Setting
    out_dir : pathlib.Path
        Receives ``sweep.csv``, ``cases/<case>/`` and the plots.
    workers : int
        Local processes (``executor = "local"``; 1: the chains one after the other in this
        process).
    starts, seed : int, optional
        Override the problem's multistart for every case (a chain's later cases: also from
        ``starts`` cold starts; without it from the predecessor alone).
    plots : bool or str
        Per-case figures (:data:`~spacegaits_ocp.records.common.PLOTS`; default none; the
        command writes the study's own plots).
    executor : str
        ``"local"`` or ``"dask"`` (``scheduler``: address of a running dask scheduler;
        without it a local dask cluster of ``workers`` processes).
    progress : callable, optional
        Receives one line per finished case.
    chain : str, optional
        The key along which the cases form chains (default: the last setting's).
    cold : bool
        Every case on its own (no continuation).
    rescue : bool
        A chained case whose start from its predecessor fails is also solved from its own cold
        starts (:func:`~spacegaits_ocp.solve.continuation.problem_chain`); not with ``cold``.

    Raises
    ------
    SweepInterrupted
        On SIGINT or SIGTERM, after the workers are stopped and sweep.csv is written.
    """
    if executor not in EXECUTORS:
        raise InputError("command line", "--executor", executor, "one of " + ", ".join(EXECUTORS))
    groups = chains(settings, chain, cold)
    if cold and rescue:
        raise InputError("command line", "--cold", "with rescue", "rescue only for chained cases")
    mode = COLD if cold else (RESCUE if rescue else CHAIN)
    total = sum(len(g) for g in groups)
    # every case validated (a bad value raises here) before any is solved
    problems = {c.index: case_problem(base, c) for g in groups for c in g}
    out_dir = Path(out_dir)
    (out_dir / "cases").mkdir(parents=True, exist_ok=True)
    result = SweepResult(out_dir=out_dir)
    done: dict[int, dict] = {}
    clock = {"t0": time.perf_counter(), "solved": 0}

    def record(case: SweepCase, row: dict, line: str, reused: bool, ok: bool) -> None:
        done[case.index] = row
        result.reused += reused
        result.failed += not ok
        clock["solved"] += not reused
        write_csv([done[i] for i in sorted(done)], out_dir / "sweep.csv")
        if progress:
            rate = clock["solved"] / max(time.perf_counter() - clock["t0"], 1e-9) * 60.0
            tail = f" | failures {result.failed}"
            if clock["solved"]:
                tail += f", {rate:.3g} cases/min, about {_duration((total - len(done)) / rate * 60.0)} left"
            progress(f"[{len(done)}/{total}] {case.name}: {line}{tail}")

    def finish(case: SweepCase, stored, reused: bool) -> None:
        summary = stored.summary
        row = row_of(case, summary, stored.wall, stored.marker)
        costs = ", ".join(f"{k} = {summary['costs'][k]:.5g}" for k in summary.get("costs", {}))
        verdict = "success" if summary.get("success") else f"FAILED ({summary.get('reason', '')})"
        line = (f"{verdict}; {costs}; start {row['start']}, {row['iterations_total']} iterations"
                + (" (earlier result)" if reused else f"; {stored.wall:.1f} s"))
        record(case, row, line, reused, bool(summary.get("success", False)))

    def fail(case: SweepCase, reason: str) -> None:
        row = {"case": case.index, **case.changes, "success": False, "status": "error", "reason": reason}
        record(case, row, f"FAILED ({reason})", False, False)

    def case_dir(case: SweepCase) -> Path:
        return out_dir / "cases" / case.name

    @dataclass
    class Job:
        """A chain's cases still to solve; ``after``: the stored predecessor of ``cases[next]``."""

        cases: list
        after: Path | None
        next: int = 0
        first_after: Path | None = None

    def watch(job: Job) -> None:
        """Report the job's cases whose markers its worker has written since the last look."""
        while job.next < len(job.cases):
            c = job.cases[job.next]
            try:
                info = json.loads((case_dir(c) / MARKER).read_text())
            except (OSError, json.JSONDecodeError):
                return
            if info.get("error"):
                fail(c, info["error"])
                job.after = None
            else:
                stored = read_case(case_dir(c), _stamp(problems[c.index], starts, seed, mode, job.after))
                if stored is None:
                    return
                finish(c, stored, False)
                job.after = case_dir(c)
            job.next += 1

    def end(job: Job, err: BaseException | None) -> None:
        """The job's worker returned (or died: ``err``)."""
        watch(job)
        for c in job.cases[job.next:]:
            fail(c, f"not solved: {type(err).__name__}: {err}" if err else "not solved (no marker)")
        job.next = len(job.cases)

    jobs: list[Job] = []
    for group in groups:
        after = None
        k = 0
        while k < len(group):
            old = read_case(case_dir(group[k]), _stamp(problems[group[k].index], starts, seed, mode, after))
            if old is None:
                break
            finish(group[k], old, True)
            after = case_dir(group[k])
            k += 1
        if k < len(group):
            for c in group[k:]:  # stale: a marker that appears from now on is this run's
                (case_dir(c) / MARKER).unlink(missing_ok=True)
            jobs.append(Job(group[k:], after, first_after=after))

    clock["t0"] = time.perf_counter()
    args = [(base, job.cases, str(out_dir), starts, seed, plots, mode,
             None if job.first_after is None else str(job.first_after)) for job in jobs]
    previous = _catch_signals()
    try:
        if not jobs:
            pass
        elif executor == "dask":
            _run_dask(args, jobs, watch, end, scheduler, workers)
        elif workers > 1 and len(jobs) > 1:
            _run_pool(args, jobs, watch, end, workers)
        else:
            for a, job in zip(args, jobs):
                try:
                    _solve_chain(*a, notify=lambda job=job: watch(job))
                except Exception as err:  # noqa: BLE001 -- recorded as the chain's unsolved cases
                    end(job, err)
                else:
                    end(job, None)
    except SweepInterrupted as stop:
        write_csv([done[i] for i in sorted(done)], out_dir / "sweep.csv") if done else None
        raise SweepInterrupted(stop.signum, len(done)) from None
    finally:
        _restore_signals(previous)
    result.rows = [done[i] for i in sorted(done)]
    return result


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _catch_signals() -> dict:
    """SIGINT and SIGTERM raise :class:`SweepInterrupted` (in the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        return {}

    def stop(signum, frame):
        raise SweepInterrupted(signum)

    return {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}


def _restore_signals(previous: dict) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler)


def _run_pool(args, jobs, watch, end, workers: int) -> None:
    """The chains in a local process pool; on any exception (SIGINT, SIGTERM) its workers are
    killed: shutdown(cancel_futures=True) leaves a running solve running."""
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), initializer=_worker_init,
                               initargs=(os.getpid(),))
    try:
        futures = {pool.submit(_solve_chain, *a): job for a, job in zip(args, jobs)}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=POLL, return_when=FIRST_COMPLETED)
            for job in jobs:
                watch(job)
            for fut in finished:
                end(futures[fut], fut.exception())
    except BaseException:
        _kill_workers(pool)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _kill_workers(pool: ProcessPoolExecutor) -> None:
    """SIGKILL the pool's worker processes and reap them (the executor has no public API)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for p in procs:
        if p.is_alive():
            p.kill()
    for p in procs:
        p.join(timeout=5)


def _run_dask(args, jobs, watch, end, scheduler: str | None, workers: int) -> None:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("command line", "--executor", "dask",
                         "an installed dask.distributed (pip install -e '.[dask]'), or --executor local") from None
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        # silence_logs: the workers' warnings (a heartbeat that fails while a stopped sweep closes
        # its cluster) stay out of the terminal; their errors do not
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, silence_logs=logging.ERROR)
        client = Client(cluster)
    futures = {}
    try:
        futures = {client.submit(_solve_chain, *a, pure=False): job for a, job in zip(args, jobs)}
        pending = set(futures)
        while pending:
            time.sleep(POLL)
            for job in jobs:
                watch(job)
            for fut in [f for f in pending if f.done()]:
                pending.discard(fut)
                end(futures[fut], fut.exception() if fut.status == "error" else None)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
