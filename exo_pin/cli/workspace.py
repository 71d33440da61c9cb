"""``exo-pin workspace``: the spring-deformation workspace (the study's Fig. 8)."""

from __future__ import annotations

import argparse
from typing import Any

from ._outputs import add_output_options

BYTES_PER_POINT = 400
"""Peak memory of the closed-form sweep per grid point (θ1 × θ2 × θ3) [bytes], measured ~330."""


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="sweep the spring deformation workspace (Fig. 8)")
    p.add_argument("--step-deg", type=float, default=1.0, help="grid step [deg] (default 1)")
    p.add_argument("--params", default=None, help="parameter TOML (default: the committed leg)")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import time

    from ..errors import ParameterError
    from ..mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from ..mechanism.workspace import STUDY_RANGES_DEG, spring_workspace
    from ..mechanism.workspace_summary import WorkspaceSummary, workspace_checks
    from ..report.plots import plot_workspace
    from ._outputs import enforce_checks, output_folder

    narrowest = min(hi - lo for lo, hi in STUDY_RANGES_DEG)
    step = args.step_deg
    if not 0 < step <= narrowest / 2:
        raise ParameterError(
            f"--step-deg {step:g} deg is outside its range: above 0 and at most "
            f"{narrowest / 2:g} deg (half the narrowest angle range, {narrowest:g} deg, so "
            "that every angle has at least three grid values)"
        )
    points = 1
    for lo, hi in STUDY_RANGES_DEG[:3]:
        points *= int((hi - lo) / step + 1e-9) + 1
    need = points * BYTES_PER_POINT
    budget = _memory_budget_bytes()
    if need > budget:
        raise ParameterError(
            f"--step-deg {step:g}: the grid holds {points:,} poses (θ1 × θ2 × θ3) and would "
            f"need about {need / 1e9:.3g} GB of memory, more than the {budget / 1e9:.3g} GB "
            "available here: use a coarser step (1 deg needs 0.27 GB)"
        )
    params = load_params(args.params or DEFAULT_PARAMS_PATH)
    with output_folder(args, args.out, "--out") as folder:
        folder.check_free("workspace.json", "workspace.png")
        t0 = time.perf_counter()
        result = spring_workspace(params, step)
        dt = time.perf_counter() - t0
        checks, skipped = workspace_checks(result, args.params)
        if skipped is not None:
            print(f"self-check skipped: {skipped}")
        enforce_checks(checks, args)
        summary = WorkspaceSummary.of(result, str(args.params or DEFAULT_PARAMS_PATH), dt, checks)
        json_path = folder.write_text(
            "workspace.json", json.dumps(summary.record(), indent=2) + "\n"
        )
        png = folder.write_with("workspace.png", lambda tmp: plot_workspace(result, tmp))
    _print(args, result, dt, json_path, png)
    return 0


def _memory_budget_bytes() -> int:
    """Half the memory available now (Linux), else 4 GB."""
    import os

    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2)
    except (ValueError, OSError, AttributeError):
        return 4 * 10**9


def _print(args: argparse.Namespace, result: Any, dt: float, json_path: Any, png: Any) -> None:
    """The printed report of the sweep."""
    print(
        f"spring deformation workspace, step {args.step_deg:g} deg, "
        f"{result.n_configurations:,} configurations in {dt:.2f} s"
    )
    print(
        f"  L_ref = {result.reference_length_m * 1000:.2f} mm; x = L_ref - L, positive = compressed"
    )
    print(
        f"  x_min = {result.x_min_m * 1000:8.2f} mm at (θ1, θ2, θ3, θ4) = {result.argmin_deg} deg"
    )
    print(
        f"  x_max = {result.x_max_m * 1000:8.2f} mm at (θ1, θ2, θ3, θ4) = {result.argmax_deg} deg"
    )
    print(f"  knee loop cannot close: {result.infeasible_fraction:.2%} of the grid")
    print(
        f"  CS outside its stroke:  {result.out_of_stroke_fraction:.2%} of the grid "
        f"(inside it x is in [{result.x_min_in_stroke_m * 1000:.2f}, "
        f"{result.x_max_in_stroke_m * 1000:.2f}] mm)"
    )
    print(f"wrote {json_path}")
    print(f"wrote {png}")
