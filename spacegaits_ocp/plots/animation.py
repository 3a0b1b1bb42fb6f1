"""GIF animations of a gait: the optimal stride repeated, or a simulated run on its ground.

A :class:`Scene` is a list of :class:`Frame`\\ s (line segments, markers and force arrows in
metres, one frame per sampled instant) and a ground profile; :func:`write_gif` draws it with
matplotlib's animation writer and pillow, with a camera that follows the body, and thins the
frames (then lowers the resolution) until the file fits ``max_bytes``.  The scene builders
read the tables a result or simulation directory holds:

- :func:`quadruped_scene`: a solved quadruped stride (``trajectory.csv``: body, hips, feet,
  contacts and ground reaction forces of every VLeg), repeated ``strides`` times;
- :func:`quadruped_run_scene`: a simulated run (``simulation.csv``: body pose, feet, contacts,
  forces); the hips are placed from the body pose with the offsets the stride's own table gives;
- :func:`biped_scene`: the biped's step (``trajectory.csv``, stance foot at the origin) repeated
  ``steps`` times, the legs swapping roles at each impact;
- :func:`biped_run_scene`: the closed-loop run's joint angles (``simulation.csv``) through the
  model's kinematics, each step from the previous step's swing foot.

Force arrows are drawn at ``force_scale`` metres per newton (default: the largest force of
the scene is a quarter of the leg length).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import spacegaits_ocp.plots.style  # noqa: F401  (the Agg backend, before any figure)

#: Largest GIF written [bytes] (issue 9: at most 300 KB).
MAX_BYTES = 300_000
#: Frames per second of the GIFs.
FPS = 20
#: Width of the view in leg lengths (Scene.size).
VIEW = 5.0
#: Colours of the legs (first, second).
LEG_COLOURS = ("tab:blue", "tab:red")


@dataclass
class Frame:
    """One instant of a scene.

    Attributes
    ----------
    t : float
        Time [s].
    segments : list of (xs, ys, colour, width)
        Polylines [m].
    markers : list of (x, y, colour, marker)
    arrows : list of (x, y, fx, fy, colour)
        Forces [N] at points [m].
    centre : float
        Horizontal position the camera follows [m].
    """

    t: float
    segments: list = field(default_factory=list)
    markers: list = field(default_factory=list)
    arrows: list = field(default_factory=list)
    centre: float = 0.0


@dataclass
class Scene:
    """Frames, the ground and the drawing scales.

    Attributes
    ----------
    frames : list of Frame
    ground : (numpy.ndarray, numpy.ndarray) or None
        Ground profile (xs, ys) [m]; None: the line y = 0.
    title : str
    size : float
        A body length [m] (leg rest length): sets the view's width (:data:`VIEW` sizes) and height.
    force_scale : float or None
        Arrow length per force [m/N]; None: the largest force is ``size / 4``.
    """

    frames: list
    ground: tuple | None
    title: str
    size: float
    force_scale: float | None = None


def _every(t: np.ndarray, fps: int, speed: float) -> np.ndarray:
    """Indices of samples ``t`` at ``fps`` frames per second of animation, ``speed`` x real time."""
    targets = np.arange(t[0], t[-1] + 1e-12, speed / fps)
    return np.unique(np.clip(np.searchsorted(t, targets), 0, len(t) - 1))


def _layout(table: dict) -> tuple[list, str, str]:
    """(legs, horizontal axis, body angle) of a quadruped table: ``x`` and ``theta`` for the
    sagittal model, ``z`` and ``psi`` for the coronal one (the vertical axis is ``y``)."""
    h = "x" if "x" in table else "z"
    legs = [c[len("hip_"):-2] for c in table if c.startswith("hip_") and c.endswith(f"_{h}")]
    return legs, h, "theta" if h == "x" else "psi"


def quadruped_scene(table: dict, title: str, l0: float, strides: int = 2, speed: float = 0.25) -> Scene:
    """The solved stride of ``trajectory.csv`` (``table``: column -> array), ``strides`` times,
    each shifted by the stride length; ``speed``: animation time per real time."""
    legs, h, _ = _layout(table)
    t = np.asarray(table["t"], float)
    L = float(table[h][-1] - table[h][0])
    frames = []
    for s in range(strides):
        for k in _every(t, FPS, speed):
            off = s * L
            fr = Frame(t=s * t[-1] + t[k], centre=float(table[h][k]) + off)
            hips = [(table[f"hip_{leg}_{h}"][k] + off, table[f"hip_{leg}_y"][k]) for leg in legs]
            fr.segments.append(([h[0] for h in hips], [h[1] for h in hips], "k", 4.0))
            for leg, col, (hx, hy) in zip(legs, LEG_COLOURS, hips):
                fx, fy = table[f"foot_{leg}_{h}"][k] + off, table[f"foot_{leg}_y"][k]
                on = table[f"contact_{leg}"][k] > 0.5
                fr.segments.append(([hx, fx], [hy, fy], col, 2.5 if on else 1.5))
                if on:
                    fr.markers.append((fx, fy, col, "^"))
                    fr.arrows.append((fx, fy, table[f"grf_{leg}_{h}"][k], table[f"grf_{leg}_y"][k], col))
            fr.markers.append((table[h][k] + off, table["y"][k], "k", "o"))
            frames.append(fr)
    return Scene(frames=frames, ground=None, title=title, size=l0)


def quadruped_run_scene(table: dict, reference: dict, title: str, l0: float, ground=None,
                        speed: float = 0.25, duration: float | None = None) -> Scene:
    """A simulated run (``simulation.csv`` as ``table``) with the hips placed as in the solved
    stride's ``trajectory.csv`` (``reference``): each hip's offset from the body point in body
    axes, from the reference's first row; ``duration``: only the first seconds [s]."""
    legs, h, ang = _layout(reference)
    th0 = float(reference[ang][0])
    rot = np.array([[np.cos(th0), np.sin(th0)], [-np.sin(th0), np.cos(th0)]])  # world -> body
    offsets = [rot @ np.array([reference[f"hip_{leg}_{h}"][0] - reference[h][0],
                               reference[f"hip_{leg}_y"][0] - reference["y"][0]]) for leg in legs]
    feet = [c[len("contact_"):] for c in table if c.startswith("contact_")]
    t = np.asarray(table["t"], float)
    keep = _every(t, FPS, speed)
    if duration is not None:
        keep = keep[t[keep] <= t[0] + duration]
    frames = []
    for k in keep:
        x, y, th = table[h][k], table["y"][k], table[ang][k]
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        hips = [np.array([x, y]) + R @ o for o in offsets]
        fr = Frame(t=float(t[k]), centre=float(x))
        fr.segments.append(([h[0] for h in hips], [h[1] for h in hips], "k", 4.0))
        for leg, foot, col, hip in zip(legs, feet, LEG_COLOURS, hips):
            fx, fy = table[f"foot_{leg}_{h}"][k], table[f"foot_{leg}_y"][k]
            on = table[f"contact_{foot}"][k] > 0.5
            fr.segments.append(([hip[0], fx], [hip[1], fy], col, 2.5 if on else 1.5))
            if on:
                fr.markers.append((fx, fy, col, "^"))
                fr.arrows.append((fx, fy, table[f"grf_{leg}_{h}"][k], table[f"grf_{leg}_y"][k], col))
        fr.markers.append((x, y, "k", "o"))
        frames.append(fr)
    return Scene(frames=frames, ground=ground, title=title, size=l0)


def _biped_frame(t: float, stance, hip, swing, torso, grf, swap: bool) -> Frame:
    c_stance, c_swing = LEG_COLOURS[::-1] if swap else LEG_COLOURS
    fr = Frame(t=t, centre=float(hip[0]))
    fr.segments += [([stance[0], hip[0]], [stance[1], hip[1]], c_stance, 2.5),
                    ([hip[0], swing[0]], [hip[1], swing[1]], c_swing, 1.5),
                    ([hip[0], torso[0]], [hip[1], torso[1]], "k", 4.0)]
    fr.markers += [(stance[0], stance[1], c_stance, "^"), (hip[0], hip[1], "k", "o")]
    if grf is not None:
        fr.arrows.append((stance[0], stance[1], grf[0], grf[1], c_stance))
    return fr


def biped_scene(traj: dict, title: str, l0: float, steps: int = 4, speed: float = 0.25) -> Scene:
    """The biped's step (``trajectory.csv``: stance foot at the origin) ``steps`` times, each
    from the previous swing foot's touchdown point, the legs swapping colours."""
    t = np.asarray(traj["t"], float)
    L = float(traj["swing_foot_x"][-1])
    frames = []
    for s in range(steps):
        off = s * L
        for k in _every(t, FPS, speed):
            frames.append(_biped_frame(
                s * t[-1] + t[k], (off, 0.0), (traj["hip_x"][k] + off, traj["hip_y"][k]),
                (traj["swing_foot_x"][k] + off, traj["swing_foot_y"][k]),
                (traj["torso_x"][k] + off, traj["torso_y"][k]), (traj["grf_x"][k], traj["grf_y"][k]), s % 2 == 1))
    return Scene(frames=frames, ground=None, title=title, size=l0)


def biped_run_scene(rows: dict, kinematics, title: str, l0: float, speed: float = 0.25,
                    duration: float | None = None) -> Scene:
    """The closed-loop run (``simulation.csv`` as ``rows``: ``step``, ``t``, q1..q5, dq1..dq5)
    through ``kinematics(x) -> dict`` of ``stance_foot``, ``hip``, ``swing_foot``, ``torso``
    (2,) [m] in the step's frame (stance foot at the origin); each step starts at the previous
    one's swing foot."""
    t = np.asarray(rows["t"], float)
    step = np.asarray(rows["step"], int)
    X = np.vstack([rows[f"q{i}"] for i in range(1, 6)] + [rows[f"dq{i}"] for i in range(1, 6)])
    keep = _every(t, FPS, speed)
    if duration is not None:
        keep = keep[t[keep] <= t[0] + duration]
    starts = {}  # step -> its stance foot's x [m]
    x0 = 0.0
    for s in np.unique(step):
        starts[int(s)] = x0
        last = np.flatnonzero(step == s)[-1]
        x0 += float(kinematics(X[:, last])["swing_foot"][0])
    frames = []
    for k in keep:
        kin = kinematics(X[:, k])
        off = np.array([starts[int(step[k])], 0.0])
        frames.append(_biped_frame(float(t[k]), off + kin["stance_foot"], off + kin["hip"],
                                   off + kin["swing_foot"], off + kin["torso"], None, int(step[k]) % 2 == 1))
    return Scene(frames=frames, ground=None, title=title, size=l0)


def write_gif(scene: Scene, path: str | Path, max_bytes: int = MAX_BYTES, dpi: int = 80) -> Path:
    """Draw ``scene`` into the GIF ``path`` (FPS frames per second); while the file is larger
    than ``max_bytes``, every other frame is dropped (down to 40 frames), then the resolution
    lowered.  Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = list(scene.frames)
    forces = [np.hypot(a[2], a[3]) for f in frames for a in f.arrows]
    scale = scene.force_scale or (0.25 * scene.size / max(forces) if forces and max(forces) > 0 else 0.0)
    for _ in range(8):
        _draw(scene, frames, scale, path, dpi)
        if path.stat().st_size <= max_bytes:
            return path
        if len(frames) > 80:
            frames = frames[::2]
        else:
            dpi = int(dpi * 0.8)
    raise ValueError(f"{path}: {path.stat().st_size} bytes at {dpi} dpi and {len(frames)} frames, "
                     f"above {max_bytes}")


def _draw(scene: Scene, frames: list, scale: float, path: Path, dpi: int) -> None:
    width = VIEW * scene.size
    ys = [y for f in frames for s in f.segments for y in s[1]]
    lo, hi = min(min(ys), 0.0) - 0.15 * scene.size, max(ys) + 0.35 * scene.size
    fig = Figure(figsize=(6.0, max(2.4, 6.0 * (hi - lo) / width / 0.84)), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.04, top=0.86)
    xs_all = [x for f in frames for s in f.segments for x in s[0]]
    if scene.ground is not None:
        gx, gy = (np.asarray(v, float) for v in scene.ground)
    else:
        gx = np.array([min(xs_all) - width, max(xs_all) + width])
        gy = np.zeros(2)

    def draw(i: int):
        f = frames[i]
        ax.clear()
        ax.fill_between(gx, gy, lo - 1.0, color="0.85", lw=0)
        ax.plot(gx, gy, "-", color="saddlebrown", lw=1.5)
        for xs, ys_, colour, w in f.segments:
            ax.plot(xs, ys_, "-", color=colour, lw=w, solid_capstyle="round")
        for x, y, colour, m in f.markers:
            ax.plot(x, y, m, color=colour, ms=5)
        for x, y, fx, fy, colour in f.arrows:
            if scale > 0 and np.hypot(fx, fy) > 0:
                ax.annotate("", xy=(x + scale * fx, y + scale * fy), xytext=(x, y),
                            arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.2})
        ax.set_xlim(f.centre - 0.5 * width, f.centre + 0.5 * width)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"{scene.title}\nt = {f.t:.2f} s", fontsize=8)

    anim = FuncAnimation(fig, draw, frames=len(frames))
    anim.save(str(path), writer=PillowWriter(fps=FPS), dpi=dpi)


__all__ = ["FPS", "MAX_BYTES", "Frame", "Scene", "biped_run_scene", "biped_scene", "quadruped_run_scene",
           "quadruped_scene", "write_gif"]
