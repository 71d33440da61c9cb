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


_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_add_urdf]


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
