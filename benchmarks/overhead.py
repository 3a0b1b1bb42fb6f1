"""Benchmark: what the one-start local solve of the main job spends outside IPOPT.

Run: ``python benchmarks/overhead.py [--repeat R]``.  Writes a copy of the shipped
``biped_J1_kfree`` with ``[search] method = "local"`` into a temporary directory and runs
``spacegaits solve THAT.toml --starts 1 --no-plots`` there as a new process, R times (default
3). Each run reports its whole wall time, IPOPT's wall time from the ``summary.json`` it wrote
(all the solves of the refinement), and the difference: imports, NLP and solver builds,
checks, writing the files. It also reports the wall time of ``python -c "import
spacegaits_ocp.cli"``, the import share, and the median of the runs. Target (issue 12): under
0.7 s outside IPOPT on this 2-core machine with a warm kernel cache (the compiled kernels and the
biped model's serialized Functions, :func:`~spacegaits_ocp.models.biped.build_biped`, in it).

The runs write Python's bytecode cache as an installed package does (``PYTHONDONTWRITEBYTECODE``
is dropped from their environment), and one untimed run first fills it: otherwise every run
would compile the package's modules again (about 0.1 s).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from spacegaits_ocp.shipped import problem_path

ROOT = Path(__file__).resolve().parent.parent


def environment() -> dict[str, str]:
    """The runs' environment: one BLAS thread, this checkout, bytecode written."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def run_once(workdir: Path, problem: Path) -> tuple[float, float]:
    """(whole wall time [s], IPOPT wall time [s]) of one solve command."""
    env = environment()
    out = workdir / "out"
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "spacegaits_ocp", "solve", str(problem), "--starts", "1",
                          "--no-plots", "--out", str(out)], cwd=workdir, env=env, check=False, capture_output=True,
                         text=True)
    wall = time.perf_counter() - t0
    if not (out / "summary.json").is_file():
        raise SystemExit(f"spacegaits solve {problem} wrote no summary.json (exit {run.returncode}):\n{run.stderr}")
    solver = json.loads((out / "summary.json").read_text())["solver"]
    return wall, float(solver["wall_time_s"])


def import_time(workdir: Path) -> float:
    env = environment()
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import spacegaits_ocp.cli"], cwd=workdir, env=env, check=True)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        problem = work / "biped_J1_kfree_local.toml"
        text = problem_path("biped_J1_kfree").read_text().replace('name = "biped_J1_kfree"',
                                                                 'name = "biped_J1_kfree_local"')
        # the local search: into the file's own [search] table where it has one
        local = '[search]\nmethod = "local"\n'
        problem.write_text(text.replace("[search]\n", local, 1) if "\n[search]\n" in text else text + "\n" + local)
        run_once(work, problem)  # fills the bytecode cache
        print(f"{'run':>4s} {'total s':>8s} {'IPOPT s':>8s} {'outside IPOPT s':>16s}")
        outside = []
        for i in range(args.repeat):
            wall, ipopt = run_once(work, problem)
            outside.append(wall - ipopt)
            print(f"{i:4d} {wall:8.2f} {ipopt:8.2f} {wall - ipopt:16.2f}", flush=True)
        print(f"median outside IPOPT: {statistics.median(outside):.3f} s")
        print(f"import spacegaits_ocp.cli: {import_time(work):.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
