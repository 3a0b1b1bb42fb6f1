"""PNG plots of one solved step of the compliant biped (spec ``biped.md``, seed 000).

Input is the solver's ``trajectory.csv`` (one step, ``t`` from 0 just after an
impact to ``T`` just before the next; stance foot at the origin) and its
``summary.json`` dict.  The plots follow the seed's figures:

* ``stick_figure.png`` -- snapshots of the step (ground, legs, torso, CoM path),
* ``joints.png``       -- q1..q5 and dq1..dq5 over t,
* ``leg_forces.png``   -- Fig. 4: motor, spring and total axial leg force over t/T,
* ``com.png``          -- Fig. 3 top: CoM height minus its impact height over t/T,
* ``grf.png``          -- Fig. 3 bottom: GRF / (M g) over t/T,

and :func:`plot_comparison` draws a Table-II style bar chart (k = 0 vs k free).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D

from spacegaits_ocp.errors import InputError
from spacegaits_ocp.plots.style import STYLE, format_stiffness, new_figure, save_figure

#: Columns of the solver's ``trajectory.csv`` (exact names).
TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "t", "phase",
    "q1", "q2", "q3", "q4", "q5",
    "dq1", "dq2", "dq3", "dq4", "dq5",
    "u1", "u2", "u3", "u4",
    "spring_stance", "spring_swing", "leg_force_stance", "leg_force_swing",
    "grf_x", "grf_y",
    "swing_foot_x", "swing_foot_y", "hip_x", "hip_y", "torso_x", "torso_y", "com_x", "com_y",
    "power1", "power2", "power3", "power4",
)

#: Columns kept as strings by :func:`read_trajectory_csv`; all others are floats.
STRING_COLUMNS: frozenset[str] = frozenset({"phase"})

#: File names written by :func:`write_biped_plots`, in order.
BIPED_PLOT_FILES: tuple[str, ...] = (
    "stick_figure.png", "joints.png", "leg_forces.png", "com.png", "grf.png",
)

#: Names of the three costs of the spec, in Table II order.
COST_NAMES: tuple[str, ...] = ("J1", "J2", "J3")

_TRAJ_SOURCE = "trajectory"
_SUMMARY_SOURCE = "summary.json"


# --------------------------------------------------------------------------- input


def read_trajectory_csv(path: str | Path,
                        required: Iterable[str] = TRAJECTORY_COLUMNS) -> dict[str, np.ndarray]:
    """Read a trajectory table into column arrays.

    Parameters
    ----------
    path : str or Path
        CSV file with a header row.
    required : iterable of str
        Columns that must be present (default: all of :data:`TRAJECTORY_COLUMNS`).
        Extra columns are kept.

    Returns
    -------
    dict[str, numpy.ndarray]
        One array per column, shape ``(n_rows,)``; ``phase`` (any column of
        :data:`STRING_COLUMNS`) as a string array, every other column float.

    Raises
    ------
    InputError
        Missing file, missing column, a non-numeric value, fewer than two rows,
        or a time column that is not non-decreasing with ``t[-1] > t[0]``.
    """
    path = Path(path)
    source = str(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            rows = [row for row in reader if row]
    except FileNotFoundError:
        raise InputError(source, "file", source, "an existing trajectory CSV file") from None
    if header is None:
        raise InputError(source, "header", None, "a header row with the column names")
    header = [h.strip() for h in header]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(source, missing[0], None,
                         f"a column named {missing[0]!r} (missing: {', '.join(missing)})")
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise InputError(source, dup, "duplicate column", "each column name once")
    if len(rows) < 2:
        raise InputError(source, "rows", len(rows), "at least two data rows")

    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = []
        for i, row in enumerate(rows):
            if j >= len(row):
                raise InputError(source, f"{name} (row {i + 2})", None,
                                 f"{len(header)} cells per row")
            cells.append(row[j].strip())
        if name in STRING_COLUMNS:
            out[name] = np.array(cells, dtype=str)
            continue
        values = np.empty(len(cells))
        for i, cell in enumerate(cells):
            try:
                values[i] = float(cell)
            except ValueError:
                raise InputError(source, f"{name} (row {i + 2})", cell, "a number") from None
        out[name] = values
    if "t" in out:
        _check_time(out["t"], source)
    return out


def _check_time(t: np.ndarray, source: str) -> None:
    if not np.all(np.isfinite(t)):
        raise InputError(source, "t", "non-finite value", "finite times [s]")
    if np.any(np.diff(t) < 0.0) or not t[-1] > t[0]:
        raise InputError(source, "t", f"[{t[0]:g} .. {t[-1]:g}]",
                         "non-decreasing times [s] with t[-1] > t[0]")


def _require(traj: Mapping[str, np.ndarray], columns: Iterable[str]) -> None:
    for c in columns:
        if c not in traj:
            raise InputError(_TRAJ_SOURCE, c, None, f"a trajectory column named {c!r}")


def _col(traj: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    return np.asarray(traj[name], dtype=float)


def _normalised_time(traj: Mapping[str, np.ndarray]) -> np.ndarray:
    """t/T in [0, 1] with T = t[-1] - t[0] (the step time of the table)."""
    _require(traj, ["t"])
    t = _col(traj, "t")
    _check_time(t, _TRAJ_SOURCE)
    return (t - t[0]) / (t[-1] - t[0])


def _summary_number(summary: Mapping, section: str, key: str, unit: str,
                    positive: bool = True) -> float:
    sec = summary.get(section)
    value = sec.get(key) if isinstance(sec, Mapping) else None
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not math.isfinite(x) or (positive and x <= 0.0):
        raise InputError(_SUMMARY_SOURCE, f"{section}.{key}", value,
                         f"a {'positive ' if positive else ''}number [{unit}]")
    return x


def _title(summary: Mapping, what: str) -> str:
    """``"<what> -- <problem>, cost J1, k = 4.5 kN/m"`` from the summary."""
    problem = summary.get("problem", "?")
    cost = summary.get("cost", "?")
    design = summary.get("design")
    k = design.get("k") if isinstance(design, Mapping) else None
    try:
        k = None if k is None else float(k)
    except (TypeError, ValueError):
        k = None
    return f"{what} - {problem}, cost {cost}, {format_stiffness(k)}"


# --------------------------------------------------------------------------- geometry check


@dataclass(frozen=True)
class KinematicResidual:
    """Largest distance between the table's positions and those computed from q.

    Attributes
    ----------
    hip : float
        max |p_hip(table) - p_hip(q)| over the rows [m].
    torso : float
        Same for the torso point mass [m].
    swing_foot : float
        Same for the swing foot [m].
    """

    hip: float
    torso: float
    swing_foot: float

    @property
    def max(self) -> float:
        """Largest of the three [m]."""
        return max(self.hip, self.torso, self.swing_foot)


def kinematic_residual(traj: Mapping[str, np.ndarray], summary: Mapping) -> KinematicResidual:
    """Compare the position columns with the spec's geometry evaluated at q.

    Uses ``p_hip = (l0 + q3) (sin q5, cos q5)``, torso at
    ``p_hip + L_T (sin phi_T, cos phi_T)`` with ``phi_T = q5 - q1``, swing foot
    ``p_hip - (l0 + q4) (sin theta_w, cos theta_w)`` with ``theta_w = q2 + phi_T``;
    ``l0 = model_parameters.leg_length``, ``L_T = model_parameters.torso_length``.
    A large value means the table's columns are mislabelled or inconsistent.
    """
    _require(traj, ["q1", "q2", "q3", "q4", "q5", "hip_x", "hip_y", "torso_x", "torso_y",
                    "swing_foot_x", "swing_foot_y"])
    l0 = _summary_number(summary, "model_parameters", "leg_length", "m")
    lt = _summary_number(summary, "model_parameters", "torso_length", "m")
    q1, q2, q3, q4, q5 = (_col(traj, f"q{i}") for i in range(1, 6))
    phi_t = q5 - q1
    theta_w = q2 + phi_t
    hip = (l0 + q3)[:, None] * np.stack([np.sin(q5), np.cos(q5)], axis=1)
    torso = hip + lt * np.stack([np.sin(phi_t), np.cos(phi_t)], axis=1)
    foot = hip - (l0 + q4)[:, None] * np.stack([np.sin(theta_w), np.cos(theta_w)], axis=1)

    def err(prefix: str, ref: np.ndarray) -> float:
        tab = np.stack([_col(traj, f"{prefix}_x"), _col(traj, f"{prefix}_y")], axis=1)
        return float(np.max(np.linalg.norm(tab - ref, axis=1)))

    return KinematicResidual(hip=err("hip", hip), torso=err("torso", torso),
                             swing_foot=err("swing_foot", foot))


# --------------------------------------------------------------------------- single plots


def pose_indices(t: np.ndarray, n_poses: int) -> np.ndarray:
    """Row indices nearest to ``n_poses`` evenly spaced times from t[0] to t[-1].

    Parameters
    ----------
    t : numpy.ndarray, shape (n,)
        Non-decreasing times [s].
    n_poses : int
        Number of snapshots (>= 2).

    Returns
    -------
    numpy.ndarray of int, shape (n_poses,)
        Starts with 0, ends with n - 1.
    """
    t = np.asarray(t, dtype=float)
    targets = np.linspace(t[0], t[-1], n_poses)
    idx = np.array([int(np.argmin(np.abs(t - x))) for x in targets])
    idx[0], idx[-1] = 0, len(t) - 1
    return idx


def plot_stick_figure(traj: Mapping[str, np.ndarray], summary: Mapping, path: str | Path,
                      n_poses: int = 8) -> Path:
    """Stick-figure snapshots of the step, stance foot at the origin, equal axes.

    Stance leg solid, swing leg dashed, torso thick; later poses darker.  The
    CoM and hip paths are drawn over the whole step.

    Parameters
    ----------
    traj : dict of column arrays (see :func:`read_trajectory_csv`)
    summary : dict (``summary.json``)
    path : output PNG
    n_poses : int
        Number of snapshots (>= 2).

    Returns
    -------
    pathlib.Path
    """
    if n_poses < 2:
        raise InputError("plot_stick_figure", "n_poses", n_poses, "an integer >= 2")
    cols = ["t", "hip_x", "hip_y", "torso_x", "torso_y", "swing_foot_x", "swing_foot_y",
            "com_x", "com_y"]
    _require(traj, cols)
    t = _col(traj, "t")
    _check_time(t, _TRAJ_SOURCE)
    hip = np.stack([_col(traj, "hip_x"), _col(traj, "hip_y")], axis=1)
    torso = np.stack([_col(traj, "torso_x"), _col(traj, "torso_y")], axis=1)
    foot = np.stack([_col(traj, "swing_foot_x"), _col(traj, "swing_foot_y")], axis=1)
    com = np.stack([_col(traj, "com_x"), _col(traj, "com_y")], axis=1)

    fig, ax = new_figure(1, 1, width=8.0, height=5.5, squeeze=True)
    norm = Normalize(vmin=t[0], vmax=t[-1])
    cmap = _shade_cmap()
    for i in pose_indices(t, n_poses):
        c = cmap(norm(t[i]))
        ax.plot([0.0, hip[i, 0]], [0.0, hip[i, 1]], "-", color=c, lw=2.0)
        ax.plot([hip[i, 0], foot[i, 0]], [hip[i, 1], foot[i, 1]], "--", color=c, lw=1.6)
        ax.plot([hip[i, 0], torso[i, 0]], [hip[i, 1], torso[i, 1]], "-", color=c, lw=3.2)
        ax.plot(hip[i, 0], hip[i, 1], "o", color=c, ms=6)
        ax.plot(torso[i, 0], torso[i, 1], "s", color=c, ms=5)
        ax.plot(foot[i, 0], foot[i, 1], "v", color=c, ms=5)
    ax.plot(com[:, 0], com[:, 1], "-", color="tab:orange", lw=1.4)
    ax.plot(hip[:, 0], hip[:, 1], ":", color="tab:blue", lw=1.0)
    ax.plot(foot[:, 0], foot[:, 1], ":", color="tab:red", lw=1.0)
    ax.plot(0.0, 0.0, "^", color="k", ms=9)

    xs = np.concatenate([[0.0], hip[:, 0], torso[:, 0], foot[:, 0]])
    ys = np.concatenate([[0.0], hip[:, 1], torso[:, 1], foot[:, 1]])
    pad = 0.15
    ax.axhline(0.0, color="saddlebrown", lw=2.0, zorder=0)
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(min(ys.min(), 0.0) - pad, ys.max() + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    handles = [
        Line2D([], [], color="0.3", lw=2.0, label="stance leg"),
        Line2D([], [], color="0.3", lw=1.6, ls="--", label="swing leg"),
        Line2D([], [], color="0.3", lw=3.2, label="torso"),
        Line2D([], [], color="tab:orange", lw=1.4, label="CoM path"),
        Line2D([], [], color="tab:blue", lw=1.0, ls=":", label="hip path"),
        Line2D([], [], color="tab:red", lw=1.0, ls=":", label="swing foot path"),
    ]
    fig.legend(handles=handles, loc="outside lower center", fontsize=8, ncol=6)
    sm = ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label="t [s]", shrink=0.8)
    ax.set_title(_title(summary, f"Step, {n_poses} poses"), fontsize=10)
    return _save(fig, path)


def _shade_cmap():
    """Light grey (early) to black (late)."""
    from matplotlib.colors import LinearSegmentedColormap  # matplotlib: imported where a plot is drawn

    return LinearSegmentedColormap.from_list("early_light_late_dark", ["#c8c8c8", "#000000"])


def plot_joints(traj: Mapping[str, np.ndarray], summary: Mapping, path: str | Path) -> Path:
    """q1..q5 and dq1..dq5 over t (angles and deflections in separate panels).

    Returns
    -------
    pathlib.Path
    """
    cols = ["t"] + [f"q{i}" for i in range(1, 6)] + [f"dq{i}" for i in range(1, 6)]
    _require(traj, cols)
    t = _col(traj, "t")
    _check_time(t, _TRAJ_SOURCE)
    fig, axes = new_figure(2, 2, sharex=True)
    labels = {1: "q1 stance leg rel. torso", 2: "q2 swing leg rel. torso",
              5: "q5 = theta stance leg abs.", 3: "q3 stance deflection",
              4: "q4 swing deflection"}
    panels = [
        (axes[0, 0], "q", (1, 2, 5), "angle [rad]"),
        (axes[0, 1], "q", (3, 4), "leg deflection [m]"),
        (axes[1, 0], "dq", (1, 2, 5), "angular rate [rad/s]"),
        (axes[1, 1], "dq", (3, 4), "deflection rate [m/s]"),
    ]
    for ax, prefix, idx, ylabel in panels:
        for i in idx:
            name = f"{prefix}{i}"
            label = labels[i] if prefix == "q" else f"d{labels[i]}".replace("= theta", "= dtheta")
            ax.plot(t, _col(traj, name), lw=STYLE.line_width, label=label)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(_title(summary, "Joint coordinates"), fontsize=10)
    return _save(fig, path)


def plot_leg_forces(traj: Mapping[str, np.ndarray], summary: Mapping, path: str | Path) -> Path:
    """Seed Fig. 4: motor, spring and total axial leg force over t/T.

    Top panel: stance leg (``u3``, ``spring_stance``, ``leg_force_stance``);
    bottom panel: swing leg (``u4``, ``spring_swing``, ``leg_force_swing``).
    Positive forces extend the leg.

    Returns
    -------
    pathlib.Path
    """
    cols = ["u3", "u4", "spring_stance", "spring_swing", "leg_force_stance", "leg_force_swing"]
    _require(traj, cols)
    s = _normalised_time(traj)
    fig, axes = new_figure(2, 1, width=6.5, height=6.0, sharex=True)
    for ax, leg, motor in ((axes[0, 0], "stance", "u3"), (axes[1, 0], "swing", "u4")):
        ax.plot(s, _col(traj, motor), color="0.55", lw=STYLE.line_width,
                label=f"motor input {motor}")
        ax.plot(s, _col(traj, f"spring_{leg}"), color="tab:blue", lw=STYLE.line_width,
                ls=":", label="spring -k q" + ("3" if leg == "stance" else "4"))
        ax.plot(s, _col(traj, f"leg_force_{leg}"), color="k", lw=STYLE.line_width,
                ls="--", label="total (motor + spring)")
        ax.axhline(0.0, color="0.7", lw=0.8)
        ax.set_ylabel(f"{leg} leg axial force [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[1, 0].set_xlabel("normalised time t/T [-]")
    axes[1, 0].set_xlim(0.0, 1.0)
    fig.suptitle(_title(summary, "Leg actuation"), fontsize=10)
    return _save(fig, path)


def plot_com(traj: Mapping[str, np.ndarray], summary: Mapping, path: str | Path) -> Path:
    """Seed Fig. 3 top: CoM height minus its height at impact, over t/T.

    Returns
    -------
    pathlib.Path
    """
    _require(traj, ["com_y"])
    s = _normalised_time(traj)
    dy = _col(traj, "com_y") - float(_col(traj, "com_y")[0])
    fig, ax = new_figure(1, 1, width=6.0, height=3.8, squeeze=True)
    ax.plot(s, 100.0 * dy, color="k", lw=STYLE.line_width)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel("normalised time t/T [-]")
    ax.set_ylabel("CoM height - impact height [cm]")
    ax.grid(True, alpha=0.3)
    ax.set_title(_title(summary, "CoM vertical displacement"), fontsize=10)
    return _save(fig, path)


def plot_grf(traj: Mapping[str, np.ndarray], summary: Mapping, path: str | Path) -> Path:
    """Seed Fig. 3 bottom: stance GRF normalised by the total weight M g, over t/T.

    Left: horizontal F_x / (M g); right: vertical F_y / (M g).  M and g are
    ``model_parameters.total_mass`` [kg] and ``model_parameters.gravity`` [m/s^2].

    Returns
    -------
    pathlib.Path
    """
    _require(traj, ["grf_x", "grf_y"])
    s = _normalised_time(traj)
    weight = (_summary_number(summary, "model_parameters", "total_mass", "kg")
              * _summary_number(summary, "model_parameters", "gravity", "m/s^2"))
    fig, axes = new_figure(1, 2, width=10.0, height=3.8)
    for ax, comp, label in ((axes[0, 0], "grf_x", "horizontal GRF F_x / (M g) [-]"),
                            (axes[0, 1], "grf_y", "vertical GRF F_y / (M g) [-]")):
        ax.plot(s, _col(traj, comp) / weight, color="k", lw=STYLE.line_width)
        ax.axhline(0.0, color="0.7", lw=0.8)
        if comp == "grf_y":
            ax.axhline(1.0, color="0.7", lw=0.8, ls="--")
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel("normalised time t/T [-]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    fig.suptitle(_title(summary, f"Ground reaction force (M g = {weight:.4g} N)"), fontsize=10)
    return _save(fig, path)


def _save(fig, path: str | Path) -> Path:
    try:
        return save_figure(fig, path)
    finally:
        fig.clear()


# --------------------------------------------------------------------------- all at once


def write_biped_plots(traj: Mapping[str, np.ndarray], summary: Mapping,
                      out_dir: str | Path, names: Sequence[str] = BIPED_PLOT_FILES) -> list[Path]:
    """Write step plots (by default all five of :data:`BIPED_PLOT_FILES`) into ``out_dir``.

    Parameters
    ----------
    traj : dict of column arrays (see :func:`read_trajectory_csv`)
    summary : dict (``summary.json``)
    out_dir : directory, created if needed
    names : sequence of str
        The files to write, each one of :data:`BIPED_PLOT_FILES`.

    Returns
    -------
    list of pathlib.Path
        The files written, in :data:`BIPED_PLOT_FILES` order.
    """
    unknown = sorted(set(names) - set(BIPED_PLOT_FILES))
    if unknown:
        raise ValueError(f"unknown biped plots {unknown}; allowed: {', '.join(BIPED_PLOT_FILES)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    writers = (plot_stick_figure, plot_joints, plot_leg_forces, plot_com, plot_grf)
    return [w(traj, summary, out_dir / name) for w, name in zip(writers, BIPED_PLOT_FILES) if name in names]


# --------------------------------------------------------------------------- Table II


_COMPARISON_SOURCE = "comparison rows"
_STIFFNESS_CASES = ("zero", "free")


def _comparison_table(rows: Sequence[Mapping]) -> dict[tuple[str, str], dict[str, float]]:
    table: dict[tuple[str, str], dict[str, float]] = {}
    for n, row in enumerate(rows):
        where = f"row {n}"
        cost = row.get("cost")
        if cost not in COST_NAMES:
            raise InputError(_COMPARISON_SOURCE, f"{where}.cost", cost, " / ".join(COST_NAMES))
        stiff = row.get("stiffness")
        if stiff not in _STIFFNESS_CASES:
            raise InputError(_COMPARISON_SOURCE, f"{where}.stiffness", stiff,
                             '"zero" or "free"')
        if (cost, stiff) in table:
            raise InputError(_COMPARISON_SOURCE, f"{where}", f"{cost}/{stiff}",
                             "one row per (cost, stiffness) pair")
        values = {}
        for key in (*COST_NAMES, "k"):
            v = row.get(key)
            try:
                x = float(v)
            except (TypeError, ValueError):
                x = math.nan
            if not math.isfinite(x) or x < 0.0:
                raise InputError(_COMPARISON_SOURCE, f"{where}.{key}", v,
                                 "a finite number >= 0" + (" [N/m]" if key == "k" else ""))
            values[key] = x
        table[(cost, stiff)] = values
    if not table:
        raise InputError(_COMPARISON_SOURCE, "rows", [], "at least one row")
    return table


def _group_label(table: Mapping[tuple[str, str], Mapping[str, float]], cost: str) -> str:
    label = f"optimised for {cost}"
    if (cost, "free") in table:
        label += f"\nfree: {format_stiffness(table[(cost, 'free')]['k'])}"
    return label


def plot_comparison(rows: Sequence[Mapping], path: str | Path) -> Path:
    """Table-II style comparison: J1, J2, J3 at k = 0 vs k free.

    One panel per evaluated measure (J1, J2, J3); in each, one group of bars
    per optimised cost, a grey bar for k = 0 and a black one for k free (its k in
    the group label).  The free/zero ratio is written above each complete
    pair.  Table II of the paper is the diagonal (measure = optimised cost),
    drawn with a thick edge.  The y axis is logarithmic when every value is > 0.

    Parameters
    ----------
    rows : sequence of dict
        Keys ``cost`` ("J1"/"J2"/"J3", the optimised cost), ``stiffness``
        ("zero" or "free"), ``J1``, ``J2``, ``J3`` (the three measures of that
        gait) and ``k`` [N/m]; at most one row per (cost, stiffness).
    path : output PNG

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        Unknown cost or stiffness, a missing or negative value, a duplicate row.
    """
    table = _comparison_table(rows)
    groups = [c for c in COST_NAMES if any((c, s) in table for s in _STIFFNESS_CASES)]
    fig, axes = new_figure(1, len(COST_NAMES), width=13.0, height=4.6)
    width = 0.38
    colours = {"zero": "0.7", "free": "0.15"}
    for ax, measure in zip(axes[0], COST_NAMES):
        values = [table[key][measure] for key in table]
        log = all(v > 0.0 for v in values)
        for g, cost in enumerate(groups):
            for j, stiff in enumerate(_STIFFNESS_CASES):
                if (cost, stiff) not in table:
                    continue
                row = table[(cost, stiff)]
                x = g + (j - 0.5) * width
                ax.bar(x, row[measure], width=width, color=colours[stiff],
                       edgecolor="tab:red" if cost == measure else "k",
                       linewidth=2.0 if cost == measure else 0.6)
                ax.annotate(f"{row[measure]:.4g}", (x, row[measure]), ha="center",
                            va="bottom", fontsize=7, xytext=(0, 1), textcoords="offset points")
            if (cost, "zero") in table and (cost, "free") in table:
                zero = table[(cost, "zero")][measure]
                free = table[(cost, "free")][measure]
                if zero > 0.0:
                    top = max(zero, free)
                    ax.annotate(f"ratio {free / zero:.3g}", (g, top), ha="center",
                                va="bottom", fontsize=7, xytext=(0, 10),
                                textcoords="offset points", color="tab:red")
        if log:
            ax.set_yscale("log")
            ax.margins(y=0.25)
        else:
            ax.set_ylim(0.0, 1.25 * max(values) if max(values) > 0 else 1.0)
        ax.set_xticks(range(len(groups)), [_group_label(table, c) for c in groups], fontsize=8)
        ax.set_ylabel(f"{measure} [-] (per weight and distance)")
        ax.set_title(f"measure {measure}", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    handles = [Line2D([], [], color=colours["zero"], lw=8, label="k = 0"),
               Line2D([], [], color=colours["free"], lw=8, label="k free (optimised)"),
               Line2D([], [], color="tab:red", lw=2, label="Table II (measure = cost)")]
    fig.legend(handles=handles, fontsize=8, loc="outside lower center", ncol=3)
    fig.suptitle("Optimal costs at k = 0 vs k free (Table II style)", fontsize=11)
    return _save(fig, path)
