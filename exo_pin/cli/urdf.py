"""``exo-pin urdf``: export the leg's URDF and loop declaration, generated from its parameters."""

from __future__ import annotations

import argparse


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "urdf", help="write the URDF and loop declaration generated from the parameters"
    )
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write the two files to")
    p.add_argument("--force", action="store_true", help="replace existing files")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import OutputExistsError
    from ..mechanism.params import DEFAULT_PARAMS_PATH
    from ..mechanism.urdfgen import LOOPS_NAME, URDF_NAME, write_leg_files

    params_path = Path(args.params) if args.params else DEFAULT_PARAMS_PATH
    for name in (URDF_NAME, LOOPS_NAME):
        if (Path(args.out) / name).exists() and not args.force:
            raise OutputExistsError(Path(args.out) / name, how="--force")
    for path in write_leg_files(args.out, params_path, overwrite=args.force):
        print(f"wrote {path}")
    return 0
