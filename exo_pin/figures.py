"""Figures on their own Agg canvas, laid out on a fixed grid of margins given in inches.

matplotlib's constrained layout measures every tick label's tight box before drawing, which
costs about as much again as drawing the figure. The figures of a run are simple grids of axes
whose labels have known room, so :func:`grid_figure` places the axes with margins in inches
(``subplots_adjust`` wants fractions of the figure, converted here); the tests check that no
text of a drawn figure leaves the canvas or runs into the next panel.

:func:`save_png` encodes the PNG itself (:func:`png_bytes`: RGB when the canvas is opaque, no
row filters, fast deflate): matplotlib's PNG writer (Pillow) spends about as long choosing a
filter for every row and compressing as matplotlib spends drawing the figure. The pixels are
the same.

matplotlib is imported inside the functions: importing this module costs nothing, and no pyplot
state or global backend switch is touched (notebooks keep their backend).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["Margins", "agg_figure", "constrained_figure", "grid_figure", "png_bytes", "save_png"]

PNG_LEVEL = 1
"""The deflate level of :func:`png_bytes` (1: as small as Pillow's default on these figures,
four times faster)."""


@dataclass(frozen=True)
class Margins:
    """The room around and between the axes of a grid figure [inch].

    Attributes:
        left: for the y tick labels and the y label of the first column.
        right: past the last column.
        bottom: for the x tick labels and the x label of the last row.
        top: for the first row's titles and the figure's title.
        hspace: between rows (their titles, and tick labels when the x axis is not shared).
        wspace: between columns (the y tick labels and y label of the next column).
    """

    left: float = 0.95
    right: float = 0.2
    bottom: float = 0.6
    top: float = 0.65
    hspace: float = 0.35
    wspace: float = 0.85


def agg_figure(figsize: tuple[float, float], **kwargs: Any) -> Figure:
    """A matplotlib figure on its own Agg canvas (no pyplot, no global backend switch)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def constrained_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas laid out by constrained layout (colour bars, legends)."""
    return agg_figure(figsize, layout="constrained")


def save_png(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (its suffix picks the format) at ``dpi``; returns the path.

    A ``.png`` of a figure on an Agg canvas is drawn here at ``dpi`` (as ``savefig`` draws it)
    and encoded by :func:`png_bytes`; any other file goes through ``savefig``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = Path(path)
    if path.suffix.lower() != ".png" or not isinstance(fig.canvas, FigureCanvasAgg):
        fig.savefig(path, dpi=dpi)
        return path
    before = fig.dpi
    fig.dpi = dpi
    try:
        fig.canvas.draw()
        data = png_bytes(np.asarray(fig.canvas.buffer_rgba()), dpi)
    finally:
        fig.dpi = before
    path.write_bytes(data)
    return path


def png_bytes(rgba: NDArray[np.uint8], dpi: float, level: int = PNG_LEVEL) -> bytes:
    """A PNG file of the ``(height, width, 4)`` image ``rgba``, tagged with ``dpi``.

    RGB where every pixel is opaque (RGBA otherwise), 8 bits, each row unfiltered, deflated at
    ``level``; a ``pHYs`` chunk gives the resolution and a ``tEXt`` one names matplotlib as
    ``savefig`` does.
    """
    import matplotlib

    height, width, _ = rgba.shape
    opaque = bool(rgba[..., 3].min() == 255)
    pixels = rgba.reshape(height, 4 * width)
    if opaque:  # R, G, B of each pixel (a gather by columns: a strided copy is 2× slower)
        pixels = pixels[:, np.arange(4 * width).reshape(width, 4)[:, :3].reshape(-1)]
    rows = np.zeros((height, 1 + pixels.shape[1]), np.uint8)  # byte 0 of a row: filter "none"
    rows[:, 1:] = pixels
    per_m = round(dpi / 0.0254)
    software = f"Software\0Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    header = struct.pack(">IIBBBBB", width, height, 8, 2 if opaque else 6, 0, 0, 0)
    return b"".join(
        (
            b"\x89PNG\r\n\x1a\n",
            _chunk(b"IHDR", header),
            _chunk(b"pHYs", struct.pack(">IIB", per_m, per_m, 1)),
            _chunk(b"tEXt", software.encode("latin-1")),
            _chunk(b"IDAT", zlib.compress(rows.tobytes(), level)),
            _chunk(b"IEND", b""),
        )
    )


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def grid_figure(
    figsize: tuple[float, float],
    nrows: int,
    ncols: int = 1,
    *,
    margins: Margins | None = None,
    sharex: bool = False,
) -> tuple[Figure, list[Axes]]:
    """A figure of ``nrows × ncols`` axes placed with ``margins`` [inch]; axes row by row.

    Raises:
        ValueError: the margins leave no room for the axes in a figure of this size.
    """
    m = margins or Margins()
    width, height = figsize
    axes_w = (width - m.left - m.right - (ncols - 1) * m.wspace) / ncols
    axes_h = (height - m.bottom - m.top - (nrows - 1) * m.hspace) / nrows
    if axes_w <= 0 or axes_h <= 0:
        raise ValueError(f"a {width}×{height} in figure has no room for {nrows}×{ncols} axes")
    fig = agg_figure(figsize)
    grid = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    fig.subplots_adjust(
        left=m.left / width,
        right=1 - m.right / width,
        bottom=m.bottom / height,
        top=1 - m.top / height,
        wspace=m.wspace / axes_w,
        hspace=m.hspace / axes_h,
    )
    return fig, [ax for row in grid for ax in row]
