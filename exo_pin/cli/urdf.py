"""``exo-pin urdf``: regenerate the leg's URDF and loop declaration from its parameters."""

from __future__ import annotations

import argparse


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="regenerate the URDF and loop declaration from parameters")
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument("--out-dir", default=None, help="where to write (default: beside --params)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..mechanism.params import DEFAULT_PARAMS_PATH
    from ..mechanism.urdfgen import write_leg_files

    params_path = Path(args.params) if args.params else DEFAULT_PARAMS_PATH
    out_dir = Path(args.out_dir) if args.out_dir else params_path.parent
    written = write_leg_files(params_path, out_dir)
    for path in written:
        print(f"wrote {path}")
    return 0
