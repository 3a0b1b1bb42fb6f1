"""Benchmark: one Earth bound of the sagittal quadruped, N = 20 intervals per phase.

Run: ``python benchmarks/quadruped.py [--intervals N] [--design free|fixed] [--repeat R]``
(from the repository root).  Table 3 robot, bound (rear stance, flight, front stance,
flight) at 1 m/s with a 0.32 m apex, seed cost; by default the design is fixed at the
seed's sweep values (k = 4200 N/m, l0 = 0.30 m, d = 0.25 m).  Prints the NLP build
time (model Functions, NLP graph, IPOPT solver), IPOPT iterations, IPOPT wall time and
its function-evaluation share.  Target (issue 4): solve under 5 s on this machine.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spacegaits_ocp.models.quadruped_sagittal import sagittal_model  # noqa: E402
from spacegaits_ocp.transcription.quadruped_gait import QuadrupedGaitOCP, QuadrupedGaitSettings  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=20)
    parser.add_argument("--design", choices=("fixed", "free"), default="fixed")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--expand", action="store_true", help="expand the NLP to SX (slower build, faster evaluations)")
    parser.add_argument("--warm-from", type=int, default=None, metavar="N0",
                        help="first solve on N0 intervals per phase, then warm-start the N-interval NLP from it "
                        "(the refinement path of spacegaits solve); times of the N-interval solve")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    sagittal_model()
    t_model = time.perf_counter() - t0
    print(f"model Functions built in {t_model:.2f} s (cached per process)")
    print(f"{'N':>3s} {'design':>6s} {'build s':>8s} {'iters':>6s} {'solve s':>8s} {'f-eval s':>9s} "
          f"{'f-eval %':>9s}  status / cost")
    for _ in range(args.repeat):
        settings = QuadrupedGaitSettings(phases="bound", design=args.design, intervals=args.intervals)
        w0, solver = None, "default"
        if args.warm_from:
            coarse = QuadrupedGaitOCP(QuadrupedGaitSettings(phases="bound", design=args.design,
                                                            intervals=args.warm_from))
            r0 = coarse.solve()
            print(f"  N0 = {args.warm_from}: {r0.status}, {r0.iterations} iterations, {r0.solve_time:.2f} s")
        t0 = time.perf_counter()
        ocp = QuadrupedGaitOCP(settings)
        ocp.build_time += ocp.nlp.build_solver({"max_iter": 1000}, expand=args.expand)
        ocp._solver_built = True
        if args.warm_from:
            ocp.build_time += ocp.nlp.build_solver({"max_iter": 1000, "mu_init": 1e-4, "bound_push": 1e-6,
                                                    "bound_frac": 1e-6}, expand=args.expand, name="warm")
            w0, solver = ocp.guess_from_result(r0), "warm"
        build = time.perf_counter() - t0
        res = ocp.solve(w0, solver=solver)
        fe = res.nlp.time_function_eval
        share = 100.0 * fe / res.solve_time if res.solve_time else 0.0
        print(f"{args.intervals:3d} {args.design:>6s} {build:8.2f} {res.iterations:6d} {res.solve_time:8.2f} "
              f"{fe:9.2f} {share:9.1f}  {res.status}, seed cost {res.cost:.5g}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
