"""Benchmark: sweep throughput, cold and chained, with 1 and 2 workers and on a local dask cluster.

Run: ``python benchmarks/sweep.py [PROBLEM] [--set KEY=V1,V2 ...] [--modes cold1,cold2,chain1,chain2,dask2]``
(default: ``quadruped_earth_bound_fixed`` with ``gait.speed=0.8,1.2`` and
``design.k=3000:6000:4``, 8 cases in 2 chains along k).  Each mode solves the whole study in a
fresh directory (nothing read back) and prints its wall time, cases per minute, how many cases
passed (IPOPT success and every check) and the mean IPOPT iterations per case (every solve of
the case: in a chain, the start from the predecessor and, with ``--starts``, the cold ones).
Targets (issue 8, this 2-core machine): cold, 2 workers at least 1.7 times the throughput of 1;
chained cases converge in fewer iterations than cold ones.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from spacegaits_ocp.experiments.sweep import parse_setting, run_sweep
from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import resolve_problem

#: mode -> (cold, workers, executor)
MODES = {"cold1": (True, 1, "local"), "cold2": (True, 2, "local"), "chain1": (False, 1, "local"),
         "chain2": (False, 2, "local"), "dask2": (False, 2, "dask")}
DEFAULT_SETTINGS = ("gait.speed=0.8,1.2", "design.k=3000:6000:4")


def run_mode(base, settings, mode: str, starts: int | None) -> dict:
    """One mode of the study in a fresh directory: wall [s], cases, passed, mean iterations."""
    cold, workers, executor = MODES[mode]
    with tempfile.TemporaryDirectory(prefix=f"sweep_{mode}_") as tmp:
        t0 = time.perf_counter()
        res = run_sweep(base, settings, Path(tmp), workers=workers, starts=starts, executor=executor, cold=cold)
        wall = time.perf_counter() - t0
    rows = res.rows
    its = [r.get("iterations_total") or r.get("iterations") for r in rows]
    its = [i for i in its if isinstance(i, (int, float))]
    return {"mode": mode, "wall": wall, "cases": len(rows), "passed": sum(bool(r.get("success")) for r in rows),
            "iterations": float(np.mean(its)) if its else float("nan")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problem", nargs="?", default="quadruped_earth_bound_fixed")
    parser.add_argument("--set", dest="settings", action="append", metavar="KEY=V1,V2",
                        help=f"sweep settings (default: {' '.join(DEFAULT_SETTINGS)})")
    parser.add_argument("--modes", default=",".join(MODES), help="modes to run, comma separated: " + ", ".join(MODES))
    parser.add_argument("--starts", type=int, default=None, help="multistart of each case (default: the file's)")
    args = parser.parse_args(argv)
    base = load(resolve_problem(args.problem))
    settings = [parse_setting(s, base) for s in (args.settings or DEFAULT_SETTINGS)]
    modes = [m for m in args.modes.split(",") if m]
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        parser.error(f"unknown mode(s) {', '.join(unknown)}: use {', '.join(MODES)}")
    print(f"{base.name}: " + ", ".join(f"{s.key} x {len(s.values)}" for s in settings) + f", cpu {os.cpu_count()}")
    print(f"{'mode':>7s} {'wall s':>7s} {'cases/min':>9s} {'passed':>7s} {'iter/case':>9s}")
    out = {}
    for m in modes:
        r = run_mode(base, settings, m, args.starts)
        out[m] = r
        print(f"{m:>7s} {r['wall']:7.1f} {r['cases'] / r['wall'] * 60:9.2f} {r['passed']:>3d}/{r['cases']:<3d} "
              f"{r['iterations']:9.1f}", flush=True)
    if "cold1" in out and "cold2" in out:
        print(f"cold throughput, 2 workers / 1: {out['cold1']['wall'] / out['cold2']['wall']:.2f} (target >= 1.7)")
    if "cold1" in out and "chain1" in out:
        print(f"iterations per case, chained / cold: {out['chain1']['iterations'] / out['cold1']['iterations']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
