"""Checks of a written 3D quadruped result directory, shared by the records test (a mapped
sagittal stride, default suite) and the solve tests (the shipped problems, slow)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from spacegaits_ocp.records.quadruped import load_result


def read_trajectory(out: Path) -> dict:
    """``trajectory.csv`` of ``out`` as columns: ``phase`` as objects, the rest as floats."""
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.reader(fh))
    return {c: np.array([r[i] for r in rows[1:]], dtype=object if c == "phase" else float)
            for i, c in enumerate(rows[0])}


def assert_bound_figures_and_record(out: Path, summary: dict) -> None:
    """The two figures listed last in ``summary``'s files, and the record read back from ``out``: a
    3D bound of half width 0.125 m whose phases chain through the model's transitions (the last one
    shifted back by the stride length)."""
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["footfall.png", "stride_perspective.png"] and sorted(summary["files"][-2:]) == pngs
    for png in pngs:
        assert (out / png).stat().st_size > 3000
    rec = load_result(out)
    assert rec.model == "quadruped_3d" and rec.sequence == ["LH_RH", "flight", "LF_RF", "flight"]
    assert rec.model_parameters().w == pytest.approx(0.125) and rec.durations.sum() == pytest.approx(rec.stride_time)
    model = rec.virtual_leg_model()
    n = len(rec.phases)
    for j, ph in enumerate(rec.phases):
        nxt = rec.phases[(j + 1) % n]
        x_post = np.array(model.transition(ph.name, nxt.name).map(x=ph.X[:, -1], p=ph.p)["x_post"]).ravel()
        if j == n - 1:
            x_post[0] -= rec.stride_length
        np.testing.assert_allclose(x_post, nxt.X[:, 0], atol=1e-7)
    assert np.shape(rec.touchdown_angles["LF"]) == (2,) and np.shape(rec.liftoff_angles["LH"]) == (2,)
