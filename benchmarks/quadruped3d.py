"""Benchmark: the 3D quadruped's one-start solve, as ``spacegaits solve`` runs it.

Run: ``python benchmarks/quadruped3d.py [PROBLEM ...] [--sequence NAME] [--repeat R]`` (from the
repository root; default the shipped ``quadruped3d_earth_bound``).  Each run is
``spacegaits solve PROBLEM --starts 1 --no-plots`` in a new process and a temporary directory, so
the numbers are the whole pipeline: imports, the sagittal start of ``gait.guess = "sagittal"``, the
NLP build (the composed 3D interval kernels: compiled once per phase type and cached in
``$SPACEGAITS_CACHE`` or ``~/.cache/spacegaits_ocp``; run once first to time a warm cache), IPOPT,
mesh refinement, checks and result files.  Prints the whole wall time, the NLP build time, IPOPT's
iterations, wall time and function-evaluation share, the status, J1 and whether every check
passed.  ``--sequence NAME`` runs a copy of the problem with another contact sequence
(``SEQUENCES_3D``, e.g. ``trot``) from the SLIP-like default guess.  Target (issue 10): a 3D trot
under 30 s with a warm kernel cache.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from spacegaits_ocp.shipped import problem_path

ROOT = Path(__file__).resolve().parent.parent


def problem_copy(source: Path, workdir: Path, sequence: str | None) -> Path:
    """``source`` itself, or a copy in ``workdir`` with ``gait.sequence = sequence`` and the default guess."""
    if sequence is None:
        return source
    text = source.read_text()
    text = re.sub(r'^sequence\s*=.*$', f'sequence = "{sequence}"', text, count=1, flags=re.MULTILINE)
    text = re.sub(r'^guess\s*=.*$', 'guess = "default"', text, count=1, flags=re.MULTILINE)
    text = re.sub(r'^name\s*=.*$', f'name = "{source.stem}_{sequence}"', text, count=1, flags=re.MULTILINE)
    path = workdir / f"{source.stem}_{sequence}.toml"
    path.write_text(text)
    return path


def run_once(problem: Path, workdir: Path) -> dict:
    """One ``spacegaits solve`` as a new process: its wall time and its summary.json."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    out = workdir / "out"
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "spacegaits_ocp", "solve", str(problem), "--starts", "1",
                          "--no-plots", "--out", str(out)], cwd=workdir, env=env, check=False,
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    summary = out / "summary.json"
    if not summary.is_file():
        raise SystemExit(f"spacegaits solve {problem} wrote no summary.json (exit {run.returncode}):\n{run.stderr}")
    return {"wall": wall, "exit": run.returncode, **json.loads(summary.read_text())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems", nargs="*", default=["quadruped3d_earth_bound"])
    parser.add_argument("--sequence", default=None, help="another 3D contact sequence, from the default guess")
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args(argv)
    print(f"{'problem':34s} {'wall s':>7s} {'build s':>7s} {'iters':>6s} {'IPOPT s':>8s} {'f-eval %':>8s}  "
          "status, J1, checks")
    for name in args.problems:
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as tmp:
                problem = problem_copy(problem_path(name), Path(tmp), args.sequence)
                s = run_once(problem, Path(tmp))
            solver = s["solver"]
            checks = "all passed" if all(c.get("passed") for c in s["checks"].values()) else \
                "failed: " + ", ".join(k for k, c in s["checks"].items() if not c.get("passed"))
            print(f"{problem.stem:34s} {s['wall']:7.1f} {solver['build_time_s']:7.1f} {solver['iterations']:6d} "
                  f"{solver['wall_time_s']:8.1f} {100 * solver['function_eval_share']:7.0f}%  "
                  f"{solver['status']}, J1 = {s['costs']['J1']:.6g}, {checks}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
