"""``exo-pin urdf``: write the leg's URDF and loop declaration generated from its parameters."""

from __future__ import annotations

import argparse

from ._outputs import add_output_options


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "urdf", help="write the URDF and loop declaration generated from the parameters"
    )
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder to write the two files to")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..mechanism.closure import worst_loop_residual
    from ..mechanism.leg import load_leg
    from ..mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from ..mechanism.urdfgen import LOOPS_NAME, URDF_NAME, leg_loops_json, leg_urdf
    from ..selfcheck import loop_residual_check
    from ._outputs import enforce_checks, output_folder

    params_path = Path(args.params) if args.params else DEFAULT_PARAMS_PATH
    params = load_params(params_path)
    urdf_text = leg_urdf(params, source=params_path.name)
    loops_text = leg_loops_json(params)
    with output_folder(args, args.out) as folder:
        folder.check_free(URDF_NAME, content=urdf_text.encode())
        folder.check_free(LOOPS_NAME, content=loops_text.encode())
        mech = load_leg(params)  # the same text, loaded: its loops close at the reference
        residual = worst_loop_residual(mech, mech.q_reference)
        enforce_checks([loop_residual_check(residual, 1)], args)
        written = [
            folder.write_text(URDF_NAME, urdf_text),
            folder.write_text(LOOPS_NAME, loops_text),
        ]
    for path in written:
        print(f"wrote {path}")
    return 0
