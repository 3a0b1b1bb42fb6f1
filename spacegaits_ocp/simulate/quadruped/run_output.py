"""The raw output of a hybrid run, with its motion sampled into rows (:class:`RunOutput`).

Rows: ``sample_rate`` per second of every continuous segment, plus its two ends (so
every event time appears twice, pre and post), from the integrator's dense output.
"""

from __future__ import annotations

import math

import numpy as np

from spacegaits_ocp.models.quadruped_reference import HILDEBRAND_FEET
from spacegaits_ocp.simulate.quadruped.state import HybridState


class RunOutput:
    """Raw output of :meth:`~spacegaits_ocp.simulate.quadruped.hybrid.QuadrupedHybridSimulator.run`.

    Attributes
    ----------
    record : bool
        The motion is sampled into :attr:`rows`.
    legs : tuple of str
    layout : the model's layout
    rows : dict
        Column name -> list of values (:meth:`table`; the columns of
        :func:`~spacegaits_ocp.simulate.quadruped.files.simulation_columns`).
    events : list of dict
        ``t``, ``kind``, ``leg``, ``phase_before``, ``phase_after``.
    strides : list of StrideRecord
    apex : list of (HybridState, int)
        The states at the apexes of the apex flights and their count.
    stop : tuple
        ``(reason, detail, slip or None, t [s])``.
    final_state : HybridState
    completed : int
        Strides completed.
    """

    def __init__(self, record: bool, legs, layout):
        self.record = record
        self.legs = legs
        self.layout = layout
        self.rows: dict[str, list] = {}
        self.events: list = []
        self.strides: list = []
        self.apex: list = []
        self.stop = None
        self.final_state = None
        self.completed = 0

    def sample(self, sim, st: HybridState, pieces, evaluate, soil_legs, t_end, z_end):
        """Append the rows of one continuous segment of the run.

        Parameters
        ----------
        sim : QuadrupedHybridSimulator
        st : HybridState
            The state at the segment's start.
        pieces : list
            ``solve_ivp`` solutions (dense output) of the segment, in order.
        evaluate : callable
            ``(t, z) -> (u (2,), F_soil (ns,), outputs)`` of the segment's phase.
        soil_legs : tuple of str
            Stance legs on a soil.
        t_end : float
            [s]; ``z_end`` the state there.
        """
        dt = 1.0 / sim.settings.sample_rate
        t0 = st.t
        k0 = math.floor(t0 / dt) + 1
        k1 = math.ceil(t_end / dt) - 1
        ts = np.r_[t0, np.arange(k0, k1 + 1) * dt, t_end] if k1 >= k0 else np.array([t0, t_end])
        Z = np.empty((pieces[0].y.shape[0], ts.size))
        bounds = [p.t[-1] for p in pieces]
        for i, t in enumerate(ts):
            k = min(int(np.searchsorted(bounds, t, side="left")), len(pieces) - 1)
            Z[:, i] = pieces[k].sol(t)
        Z[:, 0] = pieces[0].y[:, 0]
        Z[:, -1] = z_end
        ph = sim.model.phase(st.phase)
        nx = ph.nx
        names = list(ph.state_names)
        lay = self.layout
        for i, t in enumerate(ts):
            z = Z[:, i]
            u, fs, o = evaluate(float(t), z)
            xv = dict(zip(names, z[:nx]))
            row = {"t": float(t), "phase": st.phase, "phase_indicator": ph.indicator,
                   lay.horizontal: xv[lay.horizontal], lay.vertical: xv[lay.vertical], lay.angle: xv[lay.angle]}
            for n in (lay.horizontal, lay.vertical, lay.angle):
                row[f"{n}_dot"] = xv[f"{n}_dot"]
            for j, leg in enumerate(self.legs):
                row[f"tau_{leg}"] = float(u[j])
            for j, leg in enumerate(self.legs):
                row[f"leg_force_{leg}"] = float(o[4][j])
                row[f"grf_{leg}_{lay.horizontal}"] = float(o[5][2 * j])
                row[f"grf_{leg}_{lay.vertical}"] = float(o[5][2 * j + 1])
                row[f"foot_{leg}_{lay.horizontal}"] = float(o[6][2 * j])
                row[f"foot_{leg}_{lay.vertical}"] = float(o[6][2 * j + 1])
                k = soil_legs.index(leg) if leg in soil_legs else None
                row[f"soil_force_{leg}"] = float(fs[k]) if k is not None else 0.0
                row[f"soil_depth_{leg}"] = float(st.feet[leg].surface - z[nx + k]) if k is not None else 0.0
            row[f"com_{lay.horizontal}"] = float(o[7][0])
            row[f"com_{lay.vertical}"] = float(o[7][1])
            row["energy"] = float(o[9][0])
            for leg in self.legs:
                row[f"contact_{HILDEBRAND_FEET[leg]}"] = 1 if leg in ph.stance_legs else 0
            for key, v in row.items():
                self.rows.setdefault(key, []).append(v)

    def table(self) -> dict:
        return {k: np.array(v) if k != "phase" else list(v) for k, v in self.rows.items()}


__all__ = ["RunOutput"]
