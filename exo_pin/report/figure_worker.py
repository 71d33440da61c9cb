"""Figures drawn by a second Python process while this one draws the others.

A run's figures cost more than its numbers: importing matplotlib takes about 0.3 s and each
figure 0.1–0.2 s, against milliseconds for the torques. A :class:`FigureWorker` starts
``python -P -m exo_pin.report.figure_server`` when the run begins, so matplotlib is imported in
parallel with the run's own imports and computation; :meth:`FigureWorker.write` then hands it
some of the figures (module-level drawing functions and picklable arguments, through a file),
which it draws on both cores (:func:`~exo_pin.report.figure_server.draw_jobs`), and draws the
rest itself.

The worker only ever saves time. Whatever it fails to deliver (it could not start, it died,
its drawing raised, it took over :data:`TIMEOUT_S`) is drawn again in this process, so the
outcome, its errors included, is the same as without it. Every file still goes through the
run's :class:`~exo_pin.output_folder.OutputFolder` (atomic, manifested). Set
``EXO_PIN_FIGURE_WORKER=0`` to draw everything in this process.
"""

from __future__ import annotations

import contextlib
import functools
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..output_folder import OutputFolder

__all__ = ["ENV_SWITCH", "JOBS_FILE", "RESULTS_FILE", "TIMEOUT_S", "FigureJob", "FigureWorker"]

ENV_SWITCH = "EXO_PIN_FIGURE_WORKER"
TIMEOUT_S = 60.0
"""How long the run waits for the worker after drawing its own figures [s]."""
JOBS_FILE, RESULTS_FILE = "jobs.pickle", "results.pickle"
"""The worker's input and output in its folder (see :mod:`exo_pin.report.figure_server`)."""
#: The ``__init__.py`` of the exo_pin this module belongs to (the server must import the same).
PACKAGE_INIT = Path(__file__).resolve().parents[1] / "__init__.py"


@dataclass(frozen=True)
class FigureJob:
    """One PNG of a run: ``draw(*args, path, **kwargs)`` writes it at ``path``.

    Attributes:
        name: the file's name in the output folder.
        draw: a module-level function (the worker finds it by name).
        args, kwargs: its arguments before and after the path (picklable).
        cost: its drawing time relative to the other jobs' (the worker starts with the
            costliest, so that its processes finish together).
    """

    name: str
    draw: Callable[..., object]
    args: tuple[Any, ...] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    cost: float = 1.0

    def run(self, path: Path) -> None:
        self.draw(*self.args, path, **self.kwargs)


class FigureWorker:
    """A context that runs the worker process from entry to exit (see the module text).

    Args:
        enabled: start a worker at all (default: unless ``EXO_PIN_FIGURE_WORKER=0``).
    """

    def __init__(self, enabled: bool | None = None) -> None:
        if enabled is None:
            enabled = os.environ.get(ENV_SWITCH, "1").strip() not in ("0", "no", "false")
        self.enabled = enabled
        self._proc: subprocess.Popen[bytes] | None = None
        self._dir: Path | None = None
        self._results: dict[str, str] | None = None

    def __enter__(self) -> FigureWorker:
        if self.enabled:
            self._start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:
            if proc.poll() is None or proc.returncode != 0:
                _kill_group(proc)  # the worker and any drawing process it forked
            with contextlib.suppress(Exception):
                proc.wait(timeout=10)
            if proc.stdin is not None:
                with contextlib.suppress(OSError):
                    proc.stdin.close()
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None

    @property
    def running(self) -> bool:
        """Whether this context started a worker process."""
        return self._proc is not None

    def _start(self) -> None:
        if not sys.executable:  # an embedded interpreter: no Python to start
            return
        # The worker must import the very modules this process has: this process's path, in
        # its order, and not the working folder (-P), which may hold another exo_pin; the
        # server also refuses to run if its exo_pin is not this one.
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p or os.getcwd() for p in sys.path)}
        command = [sys.executable, "-P", "-m", "exo_pin.report.figure_server"]
        try:
            self._dir = Path(tempfile.mkdtemp(prefix="exo-pin-figures-"))
            self._proc = subprocess.Popen(
                [*command, str(self._dir), str(PACKAGE_INIT)],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,  # its failures are redrawn here, and met here
                env=env,
                # its own process group, which this process ends whole on its way out (a
                # Ctrl-C reaches this process, which then does so)
                process_group=0 if os.name == "posix" else None,
            )
        except OSError:
            self._proc = None  # no worker: everything is drawn here

    def write(self, folder: OutputFolder, jobs: Sequence[FigureJob], remote: int) -> list[Path]:
        """Write every job's PNG into ``folder``; the last ``remote`` ones by the worker.

        Returns:
            The paths written, in the order of ``jobs``.
        """
        remote = min(remote, len(jobs)) if self._proc is not None else 0
        local, away = list(jobs[: len(jobs) - remote]), list(jobs[len(jobs) - remote :])
        if away and not self._send(away):
            local, away = list(jobs), []
        paths = {job.name: folder.write_with(job.name, job.run) for job in local}
        for job in away:
            paths[job.name] = folder.write_with(job.name, functools.partial(self._fetch, job))
        return [paths[job.name] for job in jobs]

    def _send(self, jobs: list[FigureJob]) -> bool:
        assert self._proc is not None and self._dir is not None and self._proc.stdin is not None
        try:
            order = sorted(jobs, key=lambda j: -j.cost)  # the costliest first (stable)
            # each job pickled apart: a drawing lane unpickles (imports) only what it draws
            named = [(j.name, pickle.dumps((j.draw, j.args, dict(j.kwargs)))) for j in order]
            with (self._dir / f"{JOBS_FILE}.tmp").open("wb") as fh:
                pickle.dump(named, fh)
            os.replace(self._dir / f"{JOBS_FILE}.tmp", self._dir / JOBS_FILE)
            self._proc.stdin.write(b"go\n")
            self._proc.stdin.close()
        except (OSError, pickle.PicklingError, AttributeError, TypeError):
            return False
        return True

    def _fetch(self, job: FigureJob, tmp: Path) -> None:
        """Copy the worker's PNG of ``job`` to ``tmp``, or draw it here if it has none."""
        if self._results is None:
            self._results = self._collect()
        assert self._dir is not None
        made = self._dir / job.name
        if self._results.get(job.name) == "ok" and made.is_file():
            shutil.copyfile(made, tmp)
        else:
            job.run(tmp)

    def _collect(self) -> dict[str, str]:
        assert self._proc is not None and self._dir is not None
        try:
            self._proc.wait(timeout=TIMEOUT_S)
            with (self._dir / RESULTS_FILE).open("rb") as fh:
                results = pickle.load(fh)
        except (subprocess.TimeoutExpired, OSError, EOFError, pickle.UnpicklingError):
            return {}
        return results if isinstance(results, dict) else {}


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    """End the worker and every process of its group (its drawing lanes)."""
    if os.name == "posix":
        with contextlib.suppress(OSError):
            os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(OSError):
        proc.kill()
