"""Hildebrand gait classification of a motion CSV, from Python.

Shows the API behind ``spacegaits classify``: :func:`~spacegaits_ocp.analysis.hildebrand.read_motion_csv`
reads a CSV of foot contacts (columns ``t`` [s], optional ``y`` = CoM height [m], and one 0/1
``contact_<foot>`` column per foot of one foot set: ``hind, fore`` | ``left, right`` |
``LH, LF, RH, RF``), :func:`~spacegaits_ocp.analysis.hildebrand.tile_periodic` repeats one
period of a periodic gait, and :func:`~spacegaits_ocp.analysis.hildebrand.classify` returns a
:class:`~spacegaits_ocp.analysis.hildebrand.HildebrandResult` with the duty factor of each foot,
the phase relationship (fractions of a stride) and the gait class.

Two motions are classified:

1. a four-footed walk written by this script (``walk.csv``): each foot on the ground 70 % of
   a 1 s stride, the footfalls in the order LH, LF, RH, RF a quarter stride apart (a
   lateral-sequence walk by construction);
2. optionally a solved sagittal quadruped stride (the ``trajectory.csv`` of ``spacegaits
   solve``, e.g. the one written by ``examples/custom_sequence.py``).  Its contact columns name
   the virtual legs ``rear`` and ``front``; Hildebrand's feet are ``hind`` and ``fore``, so the
   columns are renamed, and the one stored period is tiled four times.

Runs in well under a second.  From the repository root::

    python examples/classify_motion.py [OUT_DIR] [TRAJECTORY_CSV]   # default results/examples/classify_motion
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

from spacegaits_ocp.analysis.hildebrand import HildebrandResult, classify, read_motion_csv, tile_periodic

#: The written walk: stride time [s], duty factor and footfall of each foot (fraction of a stride).
STRIDE_TIME = 1.0
DUTY_FACTOR = 0.7
FOOTFALLS = {"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}
#: Renaming of a quadruped trajectory.csv's contact columns to Hildebrand's sagittal feet.
SAGITTAL_FEET = {"contact_rear": "hind", "contact_front": "fore"}


def write_walk_csv(path: Path, strides: int = 5, samples_per_stride: int = 200) -> Path:
    """A CSV of a four-footed walk (``t`` and ``contact_LH`` .. ``contact_RF``); returns ``path``."""
    t = np.arange(strides * samples_per_stride + 1) * (STRIDE_TIME / samples_per_stride)
    flags = {foot: (((t / STRIDE_TIME - offset) % 1.0) < DUTY_FACTOR).astype(int) for foot, offset in FOOTFALLS.items()}
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t"] + [f"contact_{foot}" for foot in FOOTFALLS])
        for i, ti in enumerate(t):
            w.writerow([f"{ti:.6g}"] + [flags[foot][i] for foot in FOOTFALLS])
    return path


def contacts_of_trajectory(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Times [s] and the hind / fore contact flags of a sagittal quadruped ``trajectory.csv``."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t"]) for r in rows])
    contacts = {foot: np.array([int(float(r[col])) for r in rows]) for col, foot in SAGITTAL_FEET.items()}
    return t, contacts


def report(name: str, result: HildebrandResult) -> None:
    """Print the duty factors, the phase relationship and the class."""
    duty = ", ".join(f"{foot} {value:.3f}" for foot, value in result.duty_factor.items())
    pr = result.phase_relationship
    print(f"{name}: {result.label}")
    print(f"  duty factors: {duty}")
    print(f"  phase relationship: {'undetermined' if pr is None else f'{pr:.3f}'} of a stride"
          + (f" (RF after RH {result.phase_relationship_right:.3f})" if result.foot_set == "quadruped" else ""))
    for note in result.notes:
        print(f"  note: {note}")


def main(out_dir, trajectory=None) -> dict[str, HildebrandResult]:
    """Write and classify the walk (and classify ``trajectory``, a quadruped trajectory.csv, when
    given); returns the results by name."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    walk = read_motion_csv(write_walk_csv(out / "walk.csv"))
    results = {"walk.csv": classify(walk.t, walk.contacts, walk.y, source=walk.source)}
    if trajectory is not None:
        t, contacts = contacts_of_trajectory(trajectory)
        tiled = tile_periodic(t, contacts, repeats=4)
        results[str(trajectory)] = classify(tiled.t, tiled.contacts, source=str(trajectory))
    for name, result in results.items():
        report(name, result)
    return results


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/examples/classify_motion"),
         sys.argv[2] if len(sys.argv) > 2 else None)
