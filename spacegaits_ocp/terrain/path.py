"""Terrain geometry: 2D paths of segments and 3D areas of cells (seed 001, sections 3.2-3.3).

A 2D path is a chain of straight segments of equal length along the surface
(default 40 mm, twice a 20 mm foot diameter), segment ``i`` with its own
absolute inclination ``alpha_i`` [rad] (counter-clockwise from the world
horizontal: positive climbs in +x) and its own ground (:class:`Ground`: rigid
or a :class:`~spacegaits_ocp.models.contact.Soil`).  The inclination is the
global inclination at the segment (constant or varying along the path) plus
the rock spikes: a rock of amplitude ``a`` adds ``+a`` on one segment and
``-a`` on the next (seed 3.3), a bump of height ``s sin a``.

A simulator works in the slope axes of its model (``x`` along a line of
inclination ``phi``, ``y`` normal to it): :meth:`TerrainPath.profile` rotates
the path into those axes and anchors it under the robot.  A foot lying on two
segments takes the one holding most of the foot; with the foot's centre as the
contact point that is the segment containing the centre.

A 3D area (:class:`TerrainArea`) is a grid of ``length x width`` cells with an
inclination along x (pitch) and across (roll) per cell, and a ground per cell;
:meth:`TerrainArea.lateral_heights` gives the heights under two feet at
lateral offsets, the coronal (roll) model's case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from spacegaits_ocp.models.contact import Soil

#: Default segment length along the path [m] (twice a 20 mm foot, seed 3.2).
DEFAULT_SEGMENT_LENGTH = 0.04


@dataclass(frozen=True)
class Ground:
    """The ground of a segment: rigid, or a compliant soil.

    Attributes
    ----------
    name : str
    soil : Soil or None
        ``None``: rigid ground (the model's pinned foot).  Else the soil's
        normal law parameters (K, B, n, lambda_c, lambda_r, memory ...).
    law : str
        Normal contact law on a soil: ``"hunt-crossley"`` or ``"shape-deformation"``.
    friction : float
        Coulomb coefficient mu [-] (a soil's own ``mu`` when it has one).
    """

    name: str
    soil: Soil | None = None
    law: str = "shape-deformation"
    friction: float = 0.8

    @property
    def rigid(self) -> bool:
        return self.soil is None

    @property
    def mu(self) -> float:
        return float(self.friction if self.soil is None else self.soil.mu)


def rigid_ground(mu: float = 0.8, name: str = "rigid") -> Ground:
    """A rigid ground with Coulomb coefficient ``mu``."""
    return Ground(name=name, soil=None, friction=float(mu))


@dataclass
class GroundProfile:
    """A path in a simulator's slope axes.

    Attributes
    ----------
    xs, ys : numpy.ndarray
        (n+1,) vertices [m] in slope axes, ``xs`` increasing.
    local_angles : numpy.ndarray
        (n,) inclination of each segment relative to the slope axes [rad].
    ground_index : numpy.ndarray
        (n,) index into ``grounds`` per segment.
    grounds : list of Ground
    bounded : bool
        False for the unbounded flat ground (no ends).
    """

    xs: np.ndarray
    ys: np.ndarray
    local_angles: np.ndarray
    ground_index: np.ndarray
    grounds: list
    bounded: bool = True

    def inside(self, x: float) -> bool:
        return (not self.bounded) or (self.xs[0] <= x <= self.xs[-1])

    def segment(self, x: float) -> int:
        """Index of the segment under x (clipped to the ends)."""
        if not self.bounded:
            return 0
        return int(np.clip(np.searchsorted(self.xs, x, side="right") - 1, 0, self.local_angles.size - 1))

    def height(self, x: float) -> float:
        """Ground height [m] normal to the slope axes at x (end heights held beyond the ends)."""
        if not self.bounded:
            return 0.0
        return float(np.interp(x, self.xs, self.ys))

    def ground_at(self, x: float) -> Ground:
        return self.grounds[int(self.ground_index[self.segment(x)])]

    def angle_at(self, x: float) -> float:
        """Local inclination [rad] relative to the slope axes at x."""
        return 0.0 if not self.bounded else float(self.local_angles[self.segment(x)])

    @property
    def rigid(self) -> bool:
        """Every segment is rigid."""
        return all(g.rigid for g in self.grounds)


def flat_profile(mu: float) -> GroundProfile:
    """Unbounded flat rigid ground along the slope axes (the optimiser's ground)."""
    return GroundProfile(np.array([-np.inf, np.inf]), np.zeros(2), np.zeros(1), np.zeros(1, int),
                         [rigid_ground(mu)], bounded=False)


@dataclass
class TerrainPath:
    """A 2D path of segments.

    Attributes
    ----------
    name : str
    segment_length : float
        Length of every segment along the surface [m].
    angles : numpy.ndarray
        (n,) absolute inclination of each segment [rad] (global + rocks).
    global_angles : numpy.ndarray
        (n,) the global inclination alone [rad].
    ground_index : numpy.ndarray
        (n,) index into ``grounds``.
    grounds : list of Ground
    start : float
        Position of the path's start relative to the robot's first stance foot,
        along the path [m] (negative: the robot starts inside the path).
    body : str or None
        Celestial body of the terrain (sets gravity), if given.
    gravity : float or None
        Gravitational acceleration [m/s^2] of the terrain, if given.
    rocks : list of (int, float)
        (segment index, amplitude [rad]) of each rock spike.
    description : str
    """

    name: str
    segment_length: float
    angles: np.ndarray
    global_angles: np.ndarray
    ground_index: np.ndarray
    grounds: list
    start: float = -1.0
    body: str | None = None
    gravity: float | None = None
    rocks: list = field(default_factory=list)
    description: str = ""

    @property
    def n_segments(self) -> int:
        return int(self.angles.size)

    @property
    def length(self) -> float:
        return self.n_segments * self.segment_length

    def vertices(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Y) world vertices [m], shape (n+1,), the first at the origin."""
        X = np.r_[0.0, np.cumsum(self.segment_length * np.cos(self.angles))]
        Y = np.r_[0.0, np.cumsum(self.segment_length * np.sin(self.angles))]
        return X, Y

    def profile(self, phi: float, anchor_x: float = 0.0) -> GroundProfile:
        """The path in slope axes of inclination ``phi`` [rad].

        The path's point at arc length ``-start`` (the robot's start) is put at
        ``x = anchor_x`` with height 0 (where the robot's first stance foot stands).
        """
        X, Y = self.vertices()
        c, s = math.cos(phi), math.sin(phi)
        xs = X * c + Y * s
        ys = -X * s + Y * c
        if np.any(np.diff(xs) <= 0):
            raise ValueError("the path turns back in the slope axes (a segment steeper than 90 degrees "
                             "relative to the slope)")
        arc = np.r_[0.0, np.cumsum(np.full(self.n_segments, self.segment_length))]
        x_a = float(np.interp(-self.start, arc, xs))
        y_a = float(np.interp(x_a, xs, ys))
        return GroundProfile(xs - x_a + anchor_x, ys - y_a, self.angles - phi, self.ground_index.copy(),
                             list(self.grounds))

    def mean_inclination(self) -> float:
        return float(np.mean(self.global_angles))


@dataclass
class TerrainArea:
    """A 3D area of ``length x width`` cells (seed Fig. 4b).

    Attributes
    ----------
    name : str
    cell_length, cell_width : float
        [m] along x and across (z).
    pitch : numpy.ndarray
        (nx, nz) inclination of each cell along x [rad].
    roll : numpy.ndarray
        (nx, nz) inclination of each cell across x [rad] (positive: rises towards +z).
    ground_index : numpy.ndarray
        (nx, nz) index into ``grounds``.
    grounds : list of Ground
    start : float
        x of the area's first row relative to the robot's start [m].
    body, gravity, description : as :class:`TerrainPath`.
    """

    name: str
    cell_length: float
    cell_width: float
    pitch: np.ndarray
    roll: np.ndarray
    ground_index: np.ndarray
    grounds: list
    start: float = -1.0
    body: str | None = None
    gravity: float | None = None
    description: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.pitch.shape)

    def heights(self) -> np.ndarray:
        """(nx+1, nz+1) vertex heights [m]: pitch slopes accumulated along x at z = 0's
        column, roll slopes accumulated across each row (cell (i, k) uses its own angles)."""
        nx, nz = self.shape
        H = np.zeros((nx + 1, nz + 1))
        # along x at the first column, then across each row from it
        H[1:, 0] = np.cumsum(self.cell_length * np.tan(self.pitch[:, 0]))
        for i in range(nx + 1):
            row = self.roll[min(i, nx - 1)]
            H[i, 1:] = H[i, 0] + np.cumsum(self.cell_width * np.tan(row))
        return H

    def height(self, x: float, z: float) -> float:
        """Height [m] at (x, z) by bilinear interpolation of :meth:`heights`
        (x from the area's start, z from its centre line)."""
        H = self.heights()
        nx, nz = self.shape
        xi = np.clip((x - self.start) / self.cell_length, 0.0, nx)
        zi = np.clip(z / self.cell_width + 0.5 * nz, 0.0, nz)
        i0, k0 = min(int(xi), nx - 1), min(int(zi), nz - 1)
        fx, fz = xi - i0, zi - k0
        return float((1 - fx) * (1 - fz) * H[i0, k0] + fx * (1 - fz) * H[i0 + 1, k0]
                     + (1 - fx) * fz * H[i0, k0 + 1] + fx * fz * H[i0 + 1, k0 + 1])

    def cell(self, x: float, z: float) -> tuple[int, int]:
        nx, nz = self.shape
        i = int(np.clip(np.floor((x - self.start) / self.cell_length), 0, nx - 1))
        k = int(np.clip(np.floor(z / self.cell_width + 0.5 * nz), 0, nz - 1))
        return i, k

    def lateral_heights(self, x: float, offset: float) -> tuple[float, float]:
        """Heights [m] under two feet at lateral positions -offset (left) and +offset (right):
        the coronal model's ``ground_left``, ``ground_right``."""
        return self.height(x, -offset), self.height(x, offset)

    def ground_at(self, x: float, z: float) -> Ground:
        i, k = self.cell(x, z)
        return self.grounds[int(self.ground_index[i, k])]


__all__ = ["DEFAULT_SEGMENT_LENGTH", "Ground", "GroundProfile", "TerrainArea", "TerrainPath", "flat_profile",
           "rigid_ground"]
