"""Benchmark: RNEA samples per second, Pinocchio's Python loop against the CasADi mirror.

Over 1000 seeded samples of (q, v, a), median of 5 repeats, on the leg (when
``exo_pin.mechanism.model.load_leg`` works) and on the UR5 of example-robot-data (when installed):

- ``pin.rnea`` in a Python loop,
- the mirror's SX ``Function`` in a Python loop,
- the mirror mapped over the 1000 samples (``Function.map``, serial and 2 threads),
- the mapped mirror compiled to C (gcc -O3, cached; skipped with a note if it falls back).

Run ``python bench/bench_symbolic.py`` or call :func:`run`. No test asserts these numbers.
"""

from __future__ import annotations

import importlib.metadata
import statistics
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from exo_pin.symbolic.mirror import (
    CompilationFallbackWarning,
    batch,
    build_symbolic,
    compile_function,
)

N_SAMPLES = 1000
REPEATS = 5

Row = tuple[str, float, str]


def _median_rate(fun: Callable[[], object], n: int, repeats: int = REPEATS) -> float:
    """Median over ``repeats`` runs of ``n / duration`` [samples/s]."""
    fun()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fun()
        times.append(time.perf_counter() - start)
    return n / statistics.median(times)


def _models() -> list[tuple[str, pin.Model]]:
    """The leg and the UR5, whichever are available."""
    out: list[tuple[str, pin.Model]] = []
    try:
        from exo_pin.mechanism.leg import load_leg

        out.append(("leg", load_leg().model))
    except (ImportError, OSError, ValueError, RuntimeError) as exc:  # leg not ready: say so
        warnings.warn(f"bench_symbolic: the leg is not available: {exc}", stacklevel=2)
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        urdf = Path(
            str(
                dist.locate_file(
                    "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
                )
            )
        )
        if urdf.is_file():
            out.append(("ur5", pin.buildModelFromUrdf(str(urdf))))
    except importlib.metadata.PackageNotFoundError:
        pass
    return out


def _bench_model(label: str, model: pin.Model, n: int) -> list[Row]:
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, size=(n, model.nq))
    v = rng.normal(size=(n, model.nv))
    a = rng.normal(size=(n, model.nv))
    qt, vt, at = q.T.copy(), v.T.copy(), a.T.copy()  # samples as columns for the mapped ones
    data = model.createData()
    start = time.perf_counter()
    sym = build_symbolic(model)
    build_s = time.perf_counter() - start
    serial = batch(sym.rnea, n)
    threaded = batch(sym.rnea, n, "thread", 2)

    def pin_loop() -> np.ndarray:
        return np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(n)])

    def sx_loop() -> list[object]:
        return [sym.rnea(q[k], v[k], a[k]) for k in range(n)]

    rows: list[Row] = [
        (f"{label} ({model.nv} dof): mirror build time", build_s, "s"),
        (f"{label}: rnea, Pinocchio Python loop", _median_rate(pin_loop, n), "samples/s"),
        (
            f"{label}: rnea, mirror SX Function in a Python loop",
            _median_rate(sx_loop, n),
            "samples/s",
        ),
        (
            f"{label}: rnea, mirror mapped (serial)",
            _median_rate(lambda: serial(qt, vt, at), n),
            "samples/s",
        ),
        (
            f"{label}: rnea, mirror mapped (2 threads)",
            _median_rate(lambda: threaded(qt, vt, at), n),
            "samples/s",
        ),
    ]
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CompilationFallbackWarning)
        result = compile_function(serial)
    compile_s = time.perf_counter() - start
    if result.compiled:
        fun = result.function
        rows.append(
            (
                f"{label}: rnea, mirror compiled + mapped",
                _median_rate(lambda: fun(qt, vt, at), n),
                "samples/s",
            )
        )
        cached = "loaded from cache" if result.from_cache else "generated + gcc -O3"
        rows.append((f"{label}: compile time ({cached})", compile_s, "s"))
    else:
        rows.append((f"{label}: rnea, mirror compiled + mapped", float("nan"), result.reason))
    tau_mirror = np.array(result.function(qt, vt, at)).T
    rows.append(
        (
            f"{label}: max |tau mirror - pin.rnea|",
            float(np.max(np.abs(tau_mirror - pin_loop()))),
            "N·m or N",
        )
    )
    return rows


def run(n: int = N_SAMPLES) -> list[Row]:
    """Run the benchmark.

    Args:
        n: number of samples per evaluation.

    Returns:
        Rows ``(name, value, unit)``.
    """
    rows: list[Row] = []
    for label, model in _models():
        rows += _bench_model(label, model, n)
    return rows


if __name__ == "__main__":
    for name, value, unit in run():
        print(f"{name:60s} {value:14.6g}  {unit}")
