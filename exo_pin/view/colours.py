"""The colour map of the CS spring force and its legend (a PNG drawn with matplotlib)."""

from __future__ import annotations

import io

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import positive
from ..errors import ParameterError

__all__ = [
    "BACKGROUND_BOTTOM_RGB",
    "BACKGROUND_TOP_RGB",
    "COMPRESSION_RGB",
    "FORCE_LEVELS",
    "TENSION_RGB",
    "ZERO_FORCE_RGB",
    "force_colour",
    "force_level",
    "legend_png",
    "level_centres_N",
]

TENSION_RGB = (0.55, 0.20, 0.75)
"""CS colour at the largest tension (purple: apart from the blue front and orange rear links)."""
ZERO_FORCE_RGB = (0.62, 0.62, 0.62)
"""CS colour at zero force (grey)."""
COMPRESSION_RGB = (0.20, 0.70, 0.30)
"""CS colour at the largest compression (the URDF's ``cs`` green)."""
FORCE_LEVELS = 17
"""Colour levels of the CS force: 8 of tension, one around zero, 8 of compression."""

BACKGROUND_TOP_RGB = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM_RGB = (0.90, 0.91, 0.93)


def force_colour(force_N: ArrayLike, limit_N: float) -> NDArray[np.float64]:
    """The CS colour of a spring force: purple (tension) — grey (0) — green (compression).

    Linear in ``F / limit_N`` on each side, clipped at ``±limit_N``; symmetric: ``F`` and
    ``−F`` lie at the same distance from grey.

    Args:
        force_N: spring force(s) [N], positive = compression (pushing ``A5`` away from ``A6``).
        limit_N: the force at either end of the map [N], > 0.

    Returns:
        RGB in ``[0, 1]``, shape ``(..., 3)``.
    """
    limit = positive("limit_N", limit_N)
    s = np.clip(np.asarray(force_N, dtype=float) / limit, -1.0, 1.0)[..., None]
    zero, comp, tens = (np.array(c) for c in (ZERO_FORCE_RGB, COMPRESSION_RGB, TENSION_RGB))
    return np.where(s >= 0, zero + s * (comp - zero), zero - s * (tens - zero))


def force_level(force_N: ArrayLike, limit_N: float, levels: int = FORCE_LEVELS) -> NDArray[np.intp]:
    """The colour level of a force: ``0`` = most tension … ``levels − 1`` = most compression.

    The levels split ``[−limit_N, limit_N]`` into ``levels`` equal bins (``levels`` odd, so
    that one bin is centred on zero); forces beyond the limit take the end levels.
    """
    if levels < 3 or levels % 2 == 0:
        raise ParameterError(f"levels must be an odd integer >= 3, however it is {levels}")
    limit = positive("limit_N", limit_N)
    s = np.clip(np.asarray(force_N, dtype=float) / limit, -1.0, 1.0)
    return np.minimum(np.floor((s + 1.0) / 2.0 * levels), levels - 1).astype(int)


def level_centres_N(limit_N: float, levels: int = FORCE_LEVELS) -> NDArray[np.float64]:
    """The force at the middle of each colour level [N] (the colour each level is drawn in)."""
    edges = np.linspace(-limit_N, limit_N, levels + 1)
    return 0.5 * (edges[:-1] + edges[1:])


LEGEND_PX = (320, 480)


def legend_png(limit_N: float, caption: str) -> bytes:
    """A PNG of the force colour bar (one box per level) with its range in N."""
    import textwrap

    from ..figures import agg_figure

    dpi = 100
    fig = agg_figure((LEGEND_PX[0] / dpi, LEGEND_PX[1] / dpi), dpi=dpi, facecolor="white")
    ax = fig.add_axes((0.10, 0.20, 0.15, 0.66))
    edges = np.linspace(-limit_N, limit_N, FORCE_LEVELS + 1)
    for k, c in enumerate(level_centres_N(limit_N)):
        ax.axhspan(edges[k], edges[k + 1], color=force_colour(c, limit_N), lw=0)
    ax.set_xlim(0, 1)
    ax.set_ylim(-limit_N, limit_N)
    ax.set_xticks([])
    ax.yaxis.tick_right()
    ticks = np.linspace(-limit_N, limit_N, 5)
    ax.set_yticks(ticks, [f"{v:+.3g}" if abs(v) > 1e-9 else "0" for v in ticks], fontsize=13)
    fig.text(0.06, 0.955, "CS spring force [N]", fontsize=15, va="top")
    fig.text(0.50, 0.85, "compression\n(pushes A5\naway from A6)", fontsize=12, va="top")
    fig.text(0.50, 0.21, "tension", fontsize=12, va="bottom")
    if caption:
        fig.text(0.06, 0.03, "\n".join(textwrap.wrap(caption, 40)[:3]), fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
