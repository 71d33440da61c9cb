"""The figure worker's process: ``python -P -m exo_pin.report.figure_server FOLDER ORIGIN``.

Started by :class:`~exo_pin.report.figure_worker.FigureWorker` when a run begins. It imports
matplotlib at once (the run computes meanwhile), then waits for one line on its standard input:
``go`` means ``FOLDER/jobs.pickle`` holds a list of ``(name, draw, args, kwargs)``, largest
first; it calls ``draw(*args, FOLDER/name, **kwargs)`` for each and writes
``FOLDER/results.pickle``: name → ``"ok"`` or the error's text (the run then draws that figure
itself and meets the error). End of input without ``go`` means the run needs nothing: the
process exits. It imports nothing of exo-pin but what the pickled jobs name, so it is ready soon.
``ORIGIN`` is the run's ``exo_pin/__init__.py``: a server that imported another exo_pin exits at
once (code 3), and the run draws everything itself.

Where it can fork (POSIX), it draws on up to :data:`LANES` processes that share its imports:
each lane takes the next job no other lane has claimed (an exclusive file in ``FOLDER/claims``)
and reports what it drew; a lane that dies reports nothing, so the run draws its figures again.
"""

from __future__ import annotations

import os
import pickle
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

JOBS_FILE, RESULTS_FILE = "jobs.pickle", "results.pickle"  # as in figure_worker (tested)
#: The ``__init__.py`` of the exo_pin this module belongs to (the one imported here).
PACKAGE_INIT = Path(__file__).resolve().parents[1] / "__init__.py"
LANES = 2
"""The most processes drawing at once (the run itself waits meanwhile)."""

Job = tuple[str, Callable[..., object], tuple[Any, ...], dict[str, Any]]


def _import_matplotlib() -> None:
    """Import matplotlib without the property lists of its ``set()`` docstrings.

    Every Artist subclass builds one when it is defined (``matplotlib.artist.kwdoc`` reads the
    docstring of each of its setters): 0.7 of the 2.3 billion instructions of importing
    ``matplotlib.figure``. This process reads no docstring, so here ``kwdoc`` gives an empty
    text; what it draws is unchanged (the tests compare its figures with the run's, byte for
    byte).
    """
    import matplotlib.artist

    matplotlib.artist.kwdoc = _no_kwdoc
    import matplotlib.backends.backend_agg
    import matplotlib.figure


def _no_kwdoc(artist: object) -> str:
    return ""


def _warm_up() -> None:
    """Import matplotlib and draw a text once (fonts loaded) while the run computes."""
    _import_matplotlib()
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ..figures import agg_figure, png_bytes

    fig = agg_figure((1.0, 1.0), dpi=10)
    fig.text(0.5, 0.5, "θ [N·m]")
    canvas = fig.canvas
    assert isinstance(canvas, FigureCanvasAgg)
    canvas.draw()
    png_bytes(np.asarray(canvas.buffer_rgba()), 10)


def lanes_for(n_jobs: int) -> int:
    """How many processes draw ``n_jobs`` figures: one per job, at most :data:`LANES` and the
    cores this process may use; one where it cannot fork."""
    if not hasattr(os, "fork"):
        return 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(LANES, n_jobs, cores or 1))


def _claim(claims: Path, name: str) -> bool:
    try:
        os.close(os.open(claims / name, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def _draw(folder: Path, jobs: Sequence[Job], claims: Path | None) -> dict[str, str]:
    """Draw every job not claimed by another lane (every job without ``claims``)."""
    results: dict[str, str] = {}
    for name, draw, args, kwargs in jobs:
        if claims is not None and not _claim(claims, name):
            continue
        try:
            draw(*args, folder / name, **kwargs)
            results[name] = "ok"
        except Exception as exc:  # reported; the run draws it again and meets the error itself
            results[name] = f"{type(exc).__name__}: {exc}"
    return results


def _dump(results: dict[str, str], path: Path) -> None:
    with path.with_name(f"{path.name}.tmp").open("wb") as fh:
        pickle.dump(results, fh)
    os.replace(path.with_name(f"{path.name}.tmp"), path)


def draw_jobs(folder: Path, jobs: Sequence[Job]) -> dict[str, str]:
    """Draw ``jobs`` into ``folder`` on :func:`lanes_for` processes; name → "ok" or its error.

    A job whose lane died (or raised outside its drawing) is missing from the answer.
    """
    lanes = lanes_for(len(jobs))
    if lanes == 1:
        return _draw(folder, jobs, None)
    claims = folder / "claims"
    claims.mkdir()
    children = []
    for lane in range(1, lanes):
        pid = os.fork()
        if pid == 0:  # a lane: draw, report, leave without the parent's teardown
            code = 0
            try:
                _dump(_draw(folder, jobs, claims), folder / f"lane{lane}.pickle")
            except BaseException:
                code = 1
            os._exit(code)
        children.append((pid, folder / f"lane{lane}.pickle"))
    results = _draw(folder, jobs, claims)
    for pid, report in children:
        os.waitpid(pid, 0)
        try:
            with report.open("rb") as fh:
                results.update(pickle.load(fh))
        except (OSError, EOFError, pickle.UnpicklingError):
            pass  # that lane died: its figures are drawn again by the run
    return results


def serve(folder: Path) -> int:
    """Warm up, wait for ``go``, draw the jobs of ``folder``, write their results."""
    _warm_up()
    if sys.stdin.readline().strip() != "go":
        return 0  # the run ended, or drew everything itself
    with (folder / JOBS_FILE).open("rb") as fh:
        jobs = pickle.load(fh)
    _dump(draw_jobs(folder, jobs), folder / RESULTS_FILE)
    return 0


def same_package(origin: str) -> bool:
    """Whether the exo_pin imported here is the run's (``origin``: its ``__init__.py``)."""
    return PACKAGE_INIT == Path(origin).resolve()


if __name__ == "__main__":
    try:
        code = serve(Path(sys.argv[1])) if same_package(sys.argv[2]) else 3
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group; the run reports it
        code = 130
    # The run waits for this exit: skip the interpreter's teardown of matplotlib (~0.1 s).
    # Nothing is left to flush: the results are written and closed, stdout and stderr unused.
    os._exit(code)
