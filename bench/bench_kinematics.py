"""Benchmarks of the closure and the workspace sweep (printed by ``make bench``)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from exo_pin.mechanism.closure import solve_closure
from exo_pin.mechanism.kinematics import closed_form
from exo_pin.mechanism.leg import load_leg
from exo_pin.mechanism.workspace import STUDY_RANGES_DEG, spring_workspace


def median_time(fn: Callable[[], object], repeats: int = 5) -> float:
    """Median wall time of ``fn()`` over ``repeats`` runs [s] (after one warm-up)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run() -> list[tuple[str, float, str]]:
    leg = load_leg()
    rng = np.random.default_rng(0)
    lo = np.radians([r[0] for r in STUDY_RANGES_DEG])
    hi = np.radians([r[1] for r in STUDY_RANGES_DEG])
    theta = rng.uniform(lo, hi, size=(200, 4))
    # A smooth path (warm starts), as along a gait.
    path = np.radians(
        np.stack(
            [
                np.linspace(-5, 5, 200),
                np.linspace(-20, 30, 200),
                np.linspace(0, 60, 200),
                np.linspace(-10, 15, 200),
            ],
            axis=1,
        )
    )
    data = leg.new_data()

    def cold() -> None:
        for th in theta:
            solve_closure(leg, th, data=data, check_limits=False)

    def warm() -> None:
        q = leg.q_reference
        for th in path:
            q = solve_closure(leg, th, q_guess=q, data=data, check_limits=False).q

    def closed_scalar() -> None:
        for th in theta:
            closed_form(th, leg.params, check=False)

    rows = [
        ("closure solve, numeric, cold start (per config)", median_time(cold) / 200 * 1e6, "µs"),
        ("closure solve, numeric, warm start along a path", median_time(warm) / 200 * 1e6, "µs"),
        ("closure, closed form, one config per call", median_time(closed_scalar) / 200 * 1e6, "µs"),
    ]
    big = rng.uniform(lo, hi, size=(100_000, 4))
    t = median_time(lambda: closed_form(big, leg.params, check=False))
    rows.append(("closure, closed form, vectorised (100k batch)", t / 1e5 * 1e9, "ns/config"))
    t = median_time(lambda: spring_workspace(leg.params, 1.0), repeats=3)
    n = spring_workspace(leg.params, 1.0).n_configurations
    rows.append(("workspace sweep, 1° grid (27.2 M configs), wall", t, "s"))
    rows.append(("workspace sweep, 1° grid, throughput", n / t / 1e6, "M configs/s"))
    t = median_time(lambda: spring_workspace(leg.params, 5.0, brute_force=True), repeats=3)
    n5 = spring_workspace(leg.params, 5.0).n_configurations
    rows.append(("workspace sweep, 5° grid, brute force 4-D", n5 / t / 1e6, "M configs/s"))
    return rows
