"""Benchmark: hybrid forward simulation of the optimal Earth bound (issue 5 target: a
65-stride rigid-ground run under 20 s).

Run: ``python benchmarks/simulate.py [RESULT_DIR]`` from the repository root.  Without a
result directory the fixed-design Earth bound is solved in-process first (not timed).
Prints the wall time (and for the runs the CPU time: on a shared machine the wall time
grows with the load) of the stride-feedback design (linearisation: ~30 one-stride runs),
of the 65-stride run without and with recording (simulation.csv samples), of the return
map (~22 one-stride runs), the rate in strides per second, and the outcome.
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from spacegaits_ocp.models.quadruped_reference import (
    reference_from_record,
    reference_from_solve,
)
from spacegaits_ocp.simulate.quadruped.hybrid import QuadrupedHybridSimulator
from spacegaits_ocp.simulate.quadruped.run import design_stride_feedback
from spacegaits_ocp.simulate.quadruped.settings import SimulationSettings


def main(argv: list[str]) -> int:
    if argv:
        from spacegaits_ocp.records.quadruped import load_result

        ref = reference_from_record(load_result(argv[0]))
        what = argv[0]
    else:
        from spacegaits_ocp.transcription.quadruped.nlp import solve_bound
        from spacegaits_ocp.transcription.quadruped.settings import QuadrupedGaitSettings

        res = solve_bound(QuadrupedGaitSettings(phases="bound", design="fixed"))
        ref = reference_from_solve(res)
        what = f"in-process Earth bound ({res.status})"
    print(f"gait: {what}; stride {ref.stride_time:.4f} s, {ref.stride_length:.4f} m")
    settings = SimulationSettings(strides=65)
    t0 = time.perf_counter()
    fb = design_stride_feedback(ref, settings)
    t_design = time.perf_counter() - t0
    print(f"stride feedback design: {t_design:6.2f} s "
          f"(open-loop |lambda|max {fb.open_loop_moduli[0]:.4g}, closed-loop {fb.closed_loop_moduli[0]:.4g})")
    sim = QuadrupedHybridSimulator(ref, settings)
    sim.feedback = fb
    sim.run(strides=1, record=False)  # warm-up: builds the phase Functions
    rows = []
    for record in (False, True):
        t0, c0 = time.perf_counter(), time.process_time()
        out = sim.run(strides=65, record=record)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        rows.append(dt)
        print(f"65 strides, record={record!s:5s}: {dt:6.2f} s wall, {dc:6.2f} s CPU "
              f"({out.completed / dt:5.1f} strides/s), stopped: {out.stop[0]} after {out.completed} strides")
    t0 = time.perf_counter()
    out = sim.run(record=False, stop_at_apex=1)
    rm = sim.return_map(out.apex[0][0])
    t_rm = time.perf_counter() - t0
    print(f"return map: {t_rm:6.2f} s, |lambda| max {rm.moduli[0]:.4g}")
    target = 20.0
    print(f"target: 65 rigid strides under {target:g} s -> {'met' if max(rows) < target else 'NOT met'} "
          f"({max(rows):.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
