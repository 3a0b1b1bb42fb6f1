"""Small shared helpers for the plotting modules.

Figures are built with :class:`matplotlib.figure.Figure` and an Agg canvas, so
no pyplot global state is created or leaked; every figure is written with
:func:`save_figure` and then dropped.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

#: Colours of a written PNG's palette (:func:`save_figure`).
PNG_COLOURS = 256


@dataclass(frozen=True)
class PlotStyle:
    """Sizes shared by all project figures.

    Attributes
    ----------
    dpi : int
        Resolution of the written PNG files [dots per inch].
    panel_width : float
        Width of one panel [inch].
    panel_height : float
        Height of one panel [inch].
    line_width : float
        Default line width [pt].
    """

    dpi: int = 100
    panel_width: float = 5.0
    panel_height: float = 3.0
    line_width: float = 1.6


STYLE = PlotStyle()


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float | None = None,
               height: float | None = None, sharex: bool = False, squeeze: bool = False):
    """Create a figure with an Agg canvas and a grid of axes.

    Parameters
    ----------
    nrows, ncols : int
        Grid of panels.
    width, height : float, optional
        Figure size [inch]; default ``ncols * STYLE.panel_width`` by
        ``nrows * STYLE.panel_height``.
    sharex : bool
        Share the x axis between panels.
    squeeze : bool
        Passed to :meth:`Figure.subplots`; the default ``False`` always returns
        a 2-D array of axes, shape ``(nrows, ncols)``.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : numpy.ndarray of Axes, or a single Axes if ``squeeze`` and 1x1
    """
    w = ncols * STYLE.panel_width if width is None else width
    h = nrows * STYLE.panel_height if height is None else height
    fig = Figure(figsize=(w, h), dpi=STYLE.dpi, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=squeeze)
    return fig, axes


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG to ``path`` (parent directories are created), at
    :attr:`PlotStyle.dpi`, with a palette of at most :data:`PNG_COLOURS` colours: line plots need
    few, and the file is about a quarter of the RGBA one (the result folders in git stay small).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=STYLE.dpi)
    image = Image.open(buffer).convert("RGBA")
    image.quantize(colors=PNG_COLOURS, method=Image.Quantize.FASTOCTREE).save(path, format="PNG", optimize=True)
    return path


def format_stiffness(k: float | None) -> str:
    """Readable leg stiffness, e.g. ``"k = 4.5 kN/m"`` or ``"k = 0 N/m"``.

    Parameters
    ----------
    k : float or None
        Leg spring stiffness [N/m]; ``None`` gives ``"k = ?"``.
    """
    if k is None:
        return "k = ?"
    k = float(k)
    if abs(k) >= 1.0e3:
        return f"k = {k / 1.0e3:.4g} kN/m"
    return f"k = {k:.4g} N/m"
