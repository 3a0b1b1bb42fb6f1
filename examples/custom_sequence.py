"""A quadruped bound through a custom contact sequence, from Python.

Shows how ``gait.sequence`` takes a list of phase names instead of a named sequence: the
shipped fixed-design Earth bound (``quadruped_earth_bound_fixed``: k = 4200 N/m, 1 m/s,
0.32 m apex) is changed with :meth:`~spacegaits_ocp.problem.Problem.with_changes` to a bound
whose front leg lands before the rear leg lifts off (``rear_stance``, ``double_stance``,
``front_stance``, ``flight``: a double-stance phase instead of the first flight).  The list
is checked against the model's transitions (an impossible order, e.g. ``flight`` straight to
``flight``, is an InputError naming ``gait.sequence``).  The stride is solved and written by
:func:`spacegaits_ocp.records.solve_and_write`; the script prints the duration of each phase
(``result.solution.result.durations``) and the Hildebrand class of the stride
(``summary["hildebrand"]``, from :mod:`spacegaits_ocp.analysis.hildebrand`).

The optimiser is free to shrink a phase to ``gait.duration_min`` (5 ms): on this robot at
1 m/s it does so with the double stance, and the stride is then a running bound like the
shipped one.  On 6 intervals per phase (the shipped file: 8) about 5 s on a quiet machine.

Run from the repository root::

    python examples/custom_sequence.py [OUT_DIR]      # default results/examples/custom_sequence
"""

from __future__ import annotations

import sys
from pathlib import Path

from spacegaits_ocp import records
from spacegaits_ocp.problem import load
from spacegaits_ocp.shipped import problem_path
from spacegaits_ocp.solve.result import SolveResult

#: The custom stride: the front leg lands while the rear leg is still on the ground.
SEQUENCE = ["rear_stance", "double_stance", "front_stance", "flight"]


def main(out_dir, intervals: int = 6, sequence=SEQUENCE, plots: bool = False) -> tuple[SolveResult, dict]:
    """Solve the Earth bound over ``sequence`` on ``intervals`` intervals per phase, print the
    phase durations and the Hildebrand class, write ``out_dir``; returns (result, summary)."""
    base = load(problem_path("quadruped_earth_bound_fixed"))
    problem = base.with_changes({"gait.sequence": list(sequence), "transcription.intervals": intervals},
                                name="earth_bound_double_stance")
    result, summary = records.solve_and_write(problem, out_dir, plots=plots, progress=None)
    stride = result.solution.result
    print(f"{problem.name}: {'success' if result.success else 'FAILED: ' + result.reason}; "
          f"{problem.cost} = {result.cost:.6g}, speed {stride.speed:.3f} m/s")
    print(f"{'phase':>14}  {'duration [s]':>12}")
    for name, duration in zip(stride.sequence, stride.durations):
        print(f"{name:>14}  {duration:12.4f}")
    print(f"{'stride':>14}  {stride.stride_time:12.4f}")
    h = summary["hildebrand"]
    duty = ", ".join(f"{foot} {value:.3f}" for foot, value in h["duty_factor"].items())
    print(f"Hildebrand: {h['label']} (duty factors {duty}; phase relationship {h['phase_relationship']:.3f})")
    return result, summary


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/examples/custom_sequence"), plots=True)
