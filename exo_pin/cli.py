"""The ``exo-pin`` command: parse arguments, call the library, print, write files.

Each subcommand is one ``_add_<name>`` function that declares its arguments and one
``_run_<name>`` function that does the work. Heavy imports happen inside the ``_run_``
functions so that ``exo-pin --help`` is instant.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from .errors import ExoPinError

__all__ = ["main"]


def _add_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="regenerate the URDF and loop declaration from parameters")
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument("--out-dir", default=None, help="where to write (default: beside --params)")
    p.set_defaults(func=_run_urdf)


def _run_urdf(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .params import DEFAULT_PARAMS_PATH
    from .urdfgen import write_leg_files

    params_path = Path(args.params) if args.params else DEFAULT_PARAMS_PATH
    out_dir = Path(args.out_dir) if args.out_dir else params_path.parent
    written = write_leg_files(params_path, out_dir)
    for path in written:
        print(f"wrote {path}")
    return 0


def _add_workspace(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="sweep the spring deformation workspace (Fig. 8)")
    p.add_argument("--step-deg", type=float, default=1.0, help="grid step [deg] (default 1)")
    p.add_argument("--params", default=None, help="parameter TOML (default: the committed leg)")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=_run_workspace)


def _run_workspace(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    from .params import DEFAULT_PARAMS_PATH, load_params
    from .plots import plot_workspace
    from .workspace import spring_workspace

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


_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_add_urdf, _add_workspace]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``exo-pin`` with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="exo-pin",
        description="Driving torques and spring design of a passive parallel-topology "
        "lower-limb exoskeleton (Pinocchio + CasADi).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exo-pin`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ExoPinError as exc:
        print(f"exo-pin {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
