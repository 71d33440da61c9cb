"""Drawing functions for the figure-worker tests (module level, so the worker can import them)."""

from __future__ import annotations

import os
import time
from pathlib import Path


def square(side_in: float, path: Path) -> None:
    """A figure with one labelled axes: the same bytes in any process."""
    from exo_pin.figures import grid_figure

    fig, (ax,) = grid_figure((side_in, side_in), 1, 1)
    ax.plot([0.0, 1.0], [0.0, side_in])
    ax.set_xlabel("x [m]")
    fig.savefig(path, dpi=50)


def only_in(pid: int, side_in: float, path: Path) -> None:
    """Draws in process ``pid`` only; elsewhere it fails as a worker's drawing may."""
    if os.getpid() != pid:
        raise RuntimeError("not drawn in this process")
    square(side_in, path)


def dies_elsewhere(pid: int, side_in: float, path: Path) -> None:
    """Draws in process ``pid``; any other process it ends at once, as a crash would."""
    if os.getpid() != pid:
        os._exit(9)
    square(side_in, path)


def hangs_elsewhere(pid: int, side_in: float, path: Path) -> None:
    """Draws in process ``pid``; any other process it keeps waiting, as a hung worker would."""
    if os.getpid() != pid:
        time.sleep(600)
    square(side_in, path)


def always_fails(path: Path) -> None:
    raise ValueError("this figure cannot be drawn")


def meet(marks: str, n: int, side_in: float, path: Path) -> None:
    """Draws :func:`square` once ``n`` processes have each started one such job (marks: a
    folder where each leaves its pid); fails after a minute alone: proof of ``n`` lanes."""
    folder = Path(marks)
    (folder / str(os.getpid())).touch()
    deadline = time.monotonic() + 60.0
    while len(list(folder.iterdir())) < n:
        if time.monotonic() > deadline:
            raise RuntimeError(f"no {n} processes drew at once")
        time.sleep(0.01)
    square(side_in, path)
