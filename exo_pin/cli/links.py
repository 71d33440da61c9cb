"""``exo-pin links``: loads, stresses and deflection along the rear chain, and the flexible check.

Uses the same samples as ``exo-pin torques`` with the same options.
"""

from __future__ import annotations

import argparse

from ._args import number_arg


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "links",
        help="N, V, M, stress and deflection along l4, l5 and the CS; flexible-link check",
    )
    p.add_argument(
        "--gait",
        default=None,
        help="gait file (.mot/.sto/.gcd/.csv); default: "
        "the normative curves shipped with gaitutils",
    )
    p.add_argument(
        "--side",
        default=None,
        choices=("r", "l"),
        help="which leg (default r); with --wearer: the device on this leg only (default both)",
    )
    p.add_argument(
        "--wearer",
        default=None,
        metavar="SETUP.xml",
        help="the device on the wearer: an OpenSim ID setup (model, motion, ground reactions); "
        "writes DIR/<side>/ per device leg",
    )
    p.add_argument(
        "--mount", default=None, metavar="FILE", help="with --wearer: mount TOML (default: shipped)"
    )
    p.add_argument(
        "--load-kg",
        type=number_arg("kg"),
        default=None,
        help="with --wearer: carried load [kg] (default: the mount's, 20 kg)",
    )
    p.add_argument(
        "--stiffness",
        type=number_arg("N/mm"),
        default=None,
        help="CS stiffness [N/mm] (default: the parameter file's)",
    )
    p.add_argument("--preload", type=number_arg("N"), default=None, help="CS preload F0 [N]")
    p.add_argument(
        "--compression-only",
        action="store_true",
        help="the spring cannot pull: F = max(0, F0 + k·(L_ref − L))",
    )
    p.add_argument("--samples", type=int, default=None, help="samples per cycle (default 100)")
    p.add_argument(
        "--params",
        default=None,
        help="parameter TOML with a [links] table (default: urdf/exo_leg.toml)",
    )
    p.add_argument(
        "--no-stroke-check",
        action="store_true",
        help="compute even where the CS leaves its stroke (reported)",
    )
    p.add_argument("--stations", type=int, default=21, help="stations per link (>= 21)")
    p.add_argument(
        "--modes",
        type=int,
        default=3,
        choices=(1, 2, 3),
        help="bending modes per flexible link (default 3)",
    )
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=dispatch)


def dispatch(args: argparse.Namespace) -> int:
    """The wearer variant with ``--wearer``, else the swing-leg torque study."""
    from ..errors import ParameterError

    if args.wearer is None:
        if args.mount is not None or args.load_kg is not None:
            raise ParameterError("--mount and --load-kg need --wearer SETUP.xml")
        args.side = args.side or "r"
        return run(args)
    if args.gait is not None or args.samples is not None:
        raise ParameterError(
            "--wearer takes the motion from its ID setup: drop --gait and --samples"
        )
    from .links_wearer import run as run_wearer

    args.wearer_side = args.side
    return run_wearer(args)


def run(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    from ..dynamics.spring import SpringLaw
    from ..links.sections import load_section
    from ..links.study import CSV_COLUMNS, csv_rows, format_summary, run_links_study
    from ..mechanism.leg import load_leg
    from ..report.links_plots import plot_deflection, plot_envelope
    from ..study.torques import DEFAULT_SAMPLES, load_gait_input, run_torque_study

    t0 = time.perf_counter()
    out = Path(args.out)
    print(
        f"[1/4] reading and fitting the gait: {args.gait or 'default (gaitutils normal.gcd)'}",
        flush=True,
    )
    gait = load_gait_input(args.gait, side=args.side)
    mech = load_leg(args.params)
    section = load_section(args.params)
    params = mech.params
    k = params.k_N_per_mm if args.stiffness is None else args.stiffness
    f0 = params.F0_N if args.preload is None else args.preload
    spring = SpringLaw.from_user(
        k, f0, mech.reference_length_m, compression_only=args.compression_only
    )
    n = DEFAULT_SAMPLES if args.samples is None else args.samples
    print(f"[2/4] torques at {n} samples, then the loads along the links", flush=True)
    torques = run_torque_study(
        gait, spring, n_samples=n, mech=mech, check_stroke=not args.no_stroke_check
    )
    study = run_links_study(torques, section, n_stations=args.stations, n_modes=args.modes)
    out.mkdir(parents=True, exist_ok=True)
    print("[3/4] writing links.csv and links.json", flush=True)
    table, names = csv_rows(study)
    csv_path = out / "links.csv"
    with csv_path.open("w") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        for row, name in zip(table, names, strict=True):
            vals = [f"{v:.15g}" for v in row]
            fh.write(",".join([vals[0], name, *vals[1:]]) + "\n")
    summary = dict(study.summary)
    summary["gait"] = {"source": gait.source, "side": args.side}
    summary["spring"] = {
        "k_N_per_mm": spring.k_N_per_mm,
        "F0_N": spring.F0_N,
        "compression_only": spring.compression_only,
    }
    summary["wearer"] = "not available yet (the wearer model does not exist)"
    json_path = out / "links.json"
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    print("[4/4] drawing the figures", flush=True)
    pngs = [
        plot_envelope(study, out / "links_envelope_l4.png", "l4"),
        plot_envelope(study, out / "links_envelope_l5.png", "l5"),
        plot_deflection(study, out / "links_deflection.png"),
    ]
    print()
    print(format_summary(summary))
    print()
    for path in (csv_path, json_path, *pngs):
        print(f"wrote {path}")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0
