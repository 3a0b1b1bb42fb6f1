"""Benchmark: one Earth bound of the sagittal quadruped, N = 20 intervals per phase.

Run: ``python benchmarks/quadruped.py [--intervals N] [--design free|fixed] [--repeat R]``
(from the repository root).  Table 3 robot, bound (rear stance, flight, front stance,
flight) at 1 m/s with a 0.32 m apex, seed cost; by default the design is fixed at the
seed's sweep values (k = 4200 N/m, l0 = 0.30 m, d = 0.25 m).  The NLP and its IPOPT
options are those of :class:`QuadrupedGaitOCP` (``build_solver``), solved from the default
guess.  Prints the NLP build time (model Functions, compiled interval kernels -- gcc runs
once per phase structure, cached in ``$SPACEGAITS_CACHE`` or ``~/.cache/spacegaits_ocp`` --,
NLP graph, IPOPT solver), IPOPT iterations, IPOPT wall and CPU time and its
function-evaluation share.  Target (issue 4): solve under 5 s on this machine.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spacegaits_ocp.models.quadruped_sagittal import sagittal_model
from spacegaits_ocp.transcription.kernels import cache_dir
from spacegaits_ocp.transcription.quadruped.nlp import QuadrupedGaitOCP
from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=20)
    parser.add_argument("--design", choices=("fixed", "free"), default="fixed")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--expand", action="store_true",
                        help="expand the NLP to SX (slower build; the SX interval Functions, not compiled)")
    parser.add_argument("--warm-from", type=int, default=None, metavar="N0",
                        help="first solve on N0 intervals per phase, then warm-start the N-interval NLP from it "
                        "(the refinement path of spacegaits solve); times of the N-interval solve")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    sagittal_model()
    t_model = time.perf_counter() - t0
    print(f"model Functions built in {t_model:.2f} s (cached per process)")
    compile_mode = "never" if args.expand else "auto"
    print(f"{'N':>3s} {'design':>6s} {'build s':>8s} {'iters':>6s} {'solve s':>8s} {'cpu s':>6s} {'f-eval s':>9s} "
          f"{'f-eval %':>9s}  status / cost")
    for _ in range(args.repeat):
        settings = QuadrupedGaitSettings(phases="bound", design=args.design, intervals=args.intervals,
                                         compile=compile_mode)
        w0, solver = None, "default"
        if args.warm_from:
            coarse = QuadrupedGaitOCP(QuadrupedGaitSettings(phases="bound", design=args.design,
                                                            intervals=args.warm_from, compile=compile_mode))
            r0 = coarse.solve()
            print(f"  N0 = {args.warm_from}: {r0.status}, {r0.iterations} iterations, {r0.solve_time:.2f} s")
        libraries = set(Path(cache_dir()).glob("*.so")) if cache_dir().is_dir() else set()
        t0 = time.perf_counter()
        ocp = QuadrupedGaitOCP(settings)
        if args.expand:
            ocp.build_time += ocp.nlp.build_solver(ocp.ipopt_options(), expand=True)
            ocp._solver_built = True
        else:
            ocp.build_solver()
        if args.warm_from:
            if args.expand:
                ocp.build_time += ocp.nlp.build_solver(ocp.ipopt_options(warm=True), expand=True, name="warm")
            else:
                ocp.build_warm_solver()
            w0, solver = ocp.guess_from_result(r0), "warm"
        build = time.perf_counter() - t0
        new = (set(Path(cache_dir()).glob("*.so")) if cache_dir().is_dir() else set()) - libraries
        if new:
            print(f"  (build compiled {len(new)} interval kernel(s) into {cache_dir()}; later runs load them)")
        c0 = time.process_time()
        res = ocp.solve(w0, solver=solver)
        cpu = time.process_time() - c0
        fe = res.nlp.time_function_eval
        share = 100.0 * fe / res.solve_time if res.solve_time else 0.0
        print(f"{args.intervals:3d} {args.design:>6s} {build:8.2f} {res.iterations:6d} {res.solve_time:8.2f} {cpu:6.2f} "
              f"{fe:9.2f} {share:9.1f}  {res.status}, seed cost {res.cost:.5g}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
