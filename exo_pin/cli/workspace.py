"""``exo-pin workspace``: the spring-deformation workspace (the study's Fig. 8)."""

from __future__ import annotations

import argparse


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="sweep the spring deformation workspace (Fig. 8)")
    p.add_argument("--step-deg", type=float, default=1.0, help="grid step [deg] (default 1)")
    p.add_argument("--params", default=None, help="parameter TOML (default: the committed leg)")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    from ..mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from ..mechanism.workspace import spring_workspace
    from ..report.plots import plot_workspace

    params = load_params(args.params or DEFAULT_PARAMS_PATH)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = spring_workspace(params, args.step_deg)
    dt = time.perf_counter() - t0
    summary = result.summary()
    summary["params_file"] = str(args.params or DEFAULT_PARAMS_PATH)
    summary["sweep_time_s"] = dt
    json_path = out / "workspace.json"
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    png = plot_workspace(result, out / "workspace.png")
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
    return 0
