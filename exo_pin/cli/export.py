"""``exo-pin export``: the leg as MJCF for MuJoCo."""

from __future__ import annotations

import argparse


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export",
        help="export the mechanism to MJCF (MuJoCo), loops as <equality><connect>",
        description="Write the leg (or --urdf with its loop declaration) as MJCF: one body per "
        "joint, nested as in the model, with its placement, axis and inertia, gravity, and one "
        "site-to-site <connect> per declared loop. An existing FILE is kept unless --force.",
    )
    p.add_argument("--mjcf", required=True, metavar="FILE", help="the MJCF file to write")
    p.add_argument("--urdf", default=None, metavar="FILE", help="a URDF (default: the leg)")
    p.add_argument(
        "--loops",
        default=None,
        metavar="FILE",
        help="its loop declaration (default: <urdf stem>.loops.json beside it)",
    )
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import ParameterError
    from ..export.mjcf import ExportError, write_mjcf
    from ..mechanism.leg import load_leg
    from ..mechanism.model import load_mechanism

    if args.loops and not args.urdf:
        raise ParameterError("--loops needs --urdf (the default leg comes with its own loops)")
    target = Path(args.mjcf)
    if target.exists() and not args.force:
        raise ExportError(f"{target} exists; pass --force to overwrite it")
    mech = load_mechanism(args.urdf, args.loops) if args.urdf else load_leg()
    path = write_mjcf(mech, target, overwrite=args.force)
    loops = ", ".join(lp.name for lp in mech.loops)
    print(
        f"wrote {path}: {mech.model.njoints - 1} bodies and joints, "
        f"{len(mech.loops)} connect constraints ({loops})"
    )
    try:
        import mujoco
    except ImportError:
        print("  mujoco is not installed: the file was not compiled (it is in the dev extra)")
        return 0
    try:
        mj_model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ExportError(f"wrote {path}, but MuJoCo cannot compile it: {exc}") from None
    print(
        f"  MuJoCo {mujoco.__version__} compiles it: {mj_model.nbody - 1} bodies, "
        f"{mj_model.njnt} joints, {mj_model.neq} equalities, "
        f"total mass {mujoco.mj_getTotalmass(mj_model):.6g} kg"
    )
    return 0
