"""Run a sweep on Dask distributed: chunks of designs, gaits scattered once, results per chunk.

By default a ``LocalCluster`` of worker processes on 127.0.0.1 (one thread each) is started;
``scheduler="tcp://HOST:PORT"`` uses an existing cluster unchanged; ``serial=True`` runs in this
process without Dask (the reference the distributed runs are tested against). Each finished
chunk is written to ``OUT/chunks/chunk-NNNNNN.parquet`` by this process (workers need no shared
disk), so an interrupted run leaves every finished chunk; ``resume=True`` computes only the
missing ones. ``OUT/chunks/manifest.json`` records what the chunks belong to (a hash of the
designs, the parameter file and the gait samples) and the chunk size, so a resumed run splits
the designs exactly as the first one did and the final ``OUT/sweep.parquet`` is the same file.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ExoPinError, OutputConflictError
from ..mechanism.params import LegParams
from ..output_folder import OutputFolder
from .best import BestDesigns, SweepBaseline
from .evaluate import evaluate_chunk, evaluate_design
from .gaits import SweepGait
from .options import SweepOptions
from .outputs import (
    best_designs,
    concat_chunks,
    plot_pareto,
    rows_table,
    summary_columns,
    write_table,
)
from .space import DesignSpace

__all__ = ["NAMES", "SweepResult", "chunk_table", "run_sweep"]

NAMES = ("sweep.parquet", "best.json", "pareto.png")
"""The final files of a sweep in its output folder (besides ``chunks/``)."""

TARGET_CHUNK_S = 1.0
"""The time one chunk should take on one worker [s]."""


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        out: the output folder.
        n_designs, n_gaits, n_chunks: the sizes.
        chunk_size: designs per chunk.
        computed_chunks: chunks computed by this run (the others were on disk).
        compute_s: wall time of the computing phase [s] (on Dask: from scattering the gaits to
            the last chunk written, without the cluster's start).
        best: the best designs (``best.json`` is its ``record()``).
    """

    out: Path
    n_designs: int
    n_gaits: int
    n_chunks: int
    chunk_size: int
    computed_chunks: int
    compute_s: float
    best: BestDesigns

    @property
    def designs_per_s(self) -> float:
        """Designs per second of the computing phase (all gaits each)."""
        done = min(self.n_designs, self.computed_chunks * self.chunk_size)
        return done / self.compute_s if self.compute_s > 0 else float("nan")


def _fingerprint(space: DesignSpace, base: LegParams, gaits: Sequence[SweepGait]) -> str:
    h = hashlib.sha256()
    h.update(json.dumps([space.names, asdict(base)], sort_keys=True).encode())
    h.update(np.ascontiguousarray(space.values).tobytes())
    for g in gaits:
        h.update(g.name.encode())
        for arr in (g.time_s, g.q_act, g.v_act, g.a_act):
            h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def _progress(done: int, total: int, t0: float, stream: Any) -> None:
    width = 30
    fill = int(width * done / max(total, 1))
    rate = done / max(time.perf_counter() - t0, 1e-9)
    stream.write(f"\rsweep [{'#' * fill}{'.' * (width - fill)}] {done}/{total} chunks "
                 f"({rate:.2f} chunks/s)")  # fmt: skip
    if done == total:
        stream.write("\n")
    stream.flush()


def timed_chunk_size(evaluate_one: Callable[[], object], n_designs: int) -> int:
    """Designs per chunk so that one takes about :data:`TARGET_CHUNK_S` here, from the time
    ``evaluate_one()`` (one design on every gait) takes."""
    t0 = time.perf_counter()
    evaluate_one()
    per = max(time.perf_counter() - t0, 1e-4)
    return int(max(1, min(n_designs, round(TARGET_CHUNK_S / per))))


def _is_chunk_folder(folder: Path) -> bool:
    """Whether ``folder`` is a sweep's chunk folder (it holds a chunk manifest)."""
    try:
        doc = json.loads((folder / "manifest.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(doc, dict) and "fingerprint" in doc


def _prepare(
    out: Path,
    fingerprint: str,
    n_designs: int,
    resume: bool,
    chunk_size: Callable[[], int],
    output: OutputFolder,
) -> int:
    folder = out / "chunks"
    manifest = folder / "manifest.json"
    if folder.exists() and not output.force and not _is_chunk_folder(folder):
        raise OutputConflictError(
            f"{folder}: exists and is not a sweep's chunk folder (no chunk manifest): move it, "
            f"choose another {output.flag}, or pass {output.force_flag} to replace it"
        )
    if resume and manifest.is_file():
        doc = json.loads(manifest.read_text())
        if doc.get("fingerprint") != fingerprint or doc.get("n_designs") != n_designs:
            raise ExoPinError(
                f"{manifest}: resuming needs the same designs, parameter file and gaits as the "
                "interrupted run (its fingerprint differs); start over instead of resuming"
            )
        return int(doc["chunk_size"])
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    size = chunk_size()
    manifest.write_text(
        json.dumps({"fingerprint": fingerprint, "n_designs": n_designs, "chunk_size": size})
    )
    return size


def run_sweep(
    space: DesignSpace,
    base: LegParams,
    gaits: Sequence[SweepGait],
    out: str | Path,
    options: SweepOptions | None = None,
    *,
    folder: OutputFolder | None = None,
) -> SweepResult:
    """Evaluate every design on every gait and write the outputs (see the module docstring).

    ``options`` is how it runs (:class:`~exo_pin.sweep.options.SweepOptions`; by default on
    one local Dask worker). The final ``sweep.parquet``, ``best.json`` and ``pareto.png`` go
    through ``folder`` (an entered :class:`~exo_pin.output_folder.OutputFolder` on ``out``; by
    default one is opened here, replacing files exo-pin did not write only when
    ``options.force``).

    Raises:
        ExoPinError: no designs or gaits, a resume that does not match the chunks on disk, or a
            scheduler that cannot be reached.
        OutputConflictError: an output (or a ``chunks`` folder) is the user's, not forced.
    """
    if len(space) == 0 or not gaits:
        raise ExoPinError("a sweep needs at least one design and one gait")
    options = SweepOptions() if options is None else options
    options.check()
    out = Path(out)
    if folder is None:
        with OutputFolder(out, "sweep", force=options.force) as opened:
            return run_sweep(space, base, gaits, out, options, folder=opened)
    folder.check_free(*NAMES)  # before the work
    chunks = compute_chunks(
        space, out, _fingerprint(space, base, gaits), chunk_table, base, list(gaits),
        lambda: evaluate_design(0, space.design(0), base, gaits), folder, options,
    )  # fmt: skip
    paths = chunks.paths
    final = folder.write_with("sweep.parquet", lambda tmp: concat_chunks(paths, tmp, space.names))
    table = summary_columns(final, space.names)
    baseline_values = {n: float(getattr(base, n)) for n in space.names}
    rows = evaluate_design(-1, baseline_values, base, gaits)
    baseline = SweepBaseline(
        parameters=baseline_values,
        feasible=bool(rows[0]["feasible"]),
        reason=rows[0]["reason"],
        k_N_per_mm=float(rows[0]["k_N_per_mm"]),
        F0_N=float(rows[0]["F0_N"]),
        objective_mean_Nm=float(rows[0]["objective_mean_Nm"]),
        objective_worst_Nm=float(rows[0]["objective_worst_Nm"]),
    )
    best = best_designs(table, space.names, baseline)
    folder.write_text("best.json", json.dumps(best.record(), indent=2) + "\n")
    folder.write_with("pareto.png", lambda tmp: plot_pareto(table, space.names, tmp))
    return chunks.result(out, len(space), len(gaits), best)


@dataclass(frozen=True)
class ChunkRun:
    """The chunks of a sweep on disk: their paths, size, and what this run computed."""

    paths: list[Path]
    size: int
    computed: int
    compute_s: float

    def result(self, out: Path, n_designs: int, n_gaits: int, best: BestDesigns) -> SweepResult:
        return SweepResult(
            out, n_designs, n_gaits, len(self.paths), self.size, self.computed, self.compute_s, best
        )


def compute_chunks(
    space: DesignSpace,
    out: Path,
    fingerprint: str,
    task: Callable[..., Any],
    base: Any,
    gaits: list[Any],
    evaluate_one: Callable[[], object],
    folder: OutputFolder,
    options: SweepOptions,
) -> ChunkRun:
    """Split the designs into chunks and compute the missing ones into ``OUT/chunks/``.

    ``task(designs, base, gaits, names)`` computes one chunk's table: in this process when
    ``options.serial``, else on Dask with ``base`` and ``gaits`` scattered once. The chunk size
    is ``options.chunk_size``, or the one recorded by the run being resumed, or timed with
    ``evaluate_one`` (:func:`timed_chunk_size`).
    """
    chunk_size, progress = options.chunk_size, options.progress

    def pick_size() -> int:
        return chunk_size if chunk_size else timed_chunk_size(evaluate_one, len(space))

    size = _prepare(out, fingerprint, len(space), options.resume, pick_size, folder)
    n_chunks = -(-len(space) // size)
    paths = [out / "chunks" / f"chunk-{c:06d}.parquet" for c in range(n_chunks)]
    todo = [c for c in range(n_chunks) if not paths[c].is_file()]

    def designs(c: int) -> list[tuple[int, dict[str, float]]]:
        return [(i, space.design(i)) for i in range(c * size, min(len(space), (c + 1) * size))]

    stream = sys.stderr
    t0 = time.perf_counter()
    done = n_chunks - len(todo)
    if progress:
        _progress(done, n_chunks, t0, stream)
    if options.serial or not todo:
        for c in todo:
            write_table(paths[c], task(designs(c), base, gaits, space.names))
            done += 1
            if progress:
                _progress(done, n_chunks, t0, stream)
        return ChunkRun(paths, size, len(todo), time.perf_counter() - t0)

    def tick(k: int) -> None:
        if progress:
            _progress(done + k, n_chunks, t0, stream)

    compute_s = _run_dask(
        todo, designs, base, gaits, paths, space.names, options.scheduler, options.workers,
        tick, task,
    )  # fmt: skip
    return ChunkRun(paths, size, len(todo), compute_s)


def chunk_table(
    designs: Sequence[tuple[int, dict[str, float]]],
    base: LegParams,
    gaits: Sequence[SweepGait],
    names: Sequence[str],
) -> Any:
    """A chunk's rows as a pyarrow table (the task a worker runs)."""
    return rows_table(evaluate_chunk(designs, base, gaits), names)


def _warm_up() -> None:
    """Import the evaluation (Pinocchio, the route) on a worker."""
    import exo_pin.sweep.evaluate  # noqa: F401


def _run_dask(
    todo: list[int],
    designs: Callable[[int], list[tuple[int, dict[str, float]]]],
    base: Any,
    gaits: Sequence[Any],
    paths: list[Path],
    names: Sequence[str],
    scheduler: str | None,
    workers: int | None,
    tick: Callable[[int], object],
    task: Callable[..., Any] = chunk_table,
) -> float:
    """Submit the chunks, write each as it finishes; returns the computing time [s] (from the
    scatter of the gaits to the last chunk written, without starting the cluster).

    ``task(designs, base, gaits, names)`` computes a chunk's table (:func:`chunk_table`, or the
    wearer sweep's); ``base`` and ``gaits`` are scattered once to every worker."""
    import dask
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout="20s")
        else:
            # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 by default, which makes the many
            # small NumPy temporaries of the batched route ~15 % slower: keep glibc's default.
            with dask.config.set(
                {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
            ):
                cluster = LocalCluster(
                    n_workers=workers or 1, threads_per_worker=1, processes=True,
                    host="127.0.0.1", dashboard_address=None, silence_logs=logging.CRITICAL,
                    preload=["exo_pin.sweep.quiet_worker"],  # Ctrl-C: no worker tracebacks
                )  # fmt: skip
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        raise ExoPinError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
    written = 0
    try:
        client.run(_warm_up)  # imports on every worker, outside the timed phase
        t0 = time.perf_counter()
        shared = client.scatter({"gaits": list(gaits), "base": base}, broadcast=True)
        futures = {
            client.submit(task, designs(c), shared["base"], shared["gaits"], names,
                          pure=False, key=f"exo-pin-chunk-{c}-{id(paths)}"): c
            for c in todo
        }  # fmt: skip
        for fut in as_completed(futures):
            write_table(paths[futures[fut]], fut.result())
            written += 1
            tick(written)
        elapsed = time.perf_counter() - t0
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return elapsed
