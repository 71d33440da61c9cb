"""``exo-pin links``: loads, stresses and deflection along the rear chain, and the flexible check.

On a gait (:func:`run`) it uses the same samples as ``exo-pin torques`` with the same options.
With ``--wearer SETUP.xml`` (:func:`run_wearer`) the device is on the wearer: it writes, per
device leg, ``DIR/<side>/links.csv``, ``links.json`` and the envelope and deflection PNGs (the
same files).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from ._args import number_arg
from ._clock import elapsed_s
from ._outputs import add_output_options
from ._wearer_args import add_device_args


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
    add_device_args(p, "with --wearer: ")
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
    add_output_options(p)
    p.set_defaults(func=dispatch)


def dispatch(args: argparse.Namespace) -> int:
    """The wearer variant with ``--wearer``, else the swing-leg torque study."""
    from ._modes import refuse_other_mode

    if args.wearer is None:
        wearer = ("mount", "load_kg", "device", "masses", "no_fit")
        refuse_other_mode(args, wearer, "on a gait", "used only with --wearer SETUP.xml")
        args.side = args.side or "r"
        return run(args)
    refuse_other_mode(
        args, ("gait", "samples"), "--wearer SETUP.xml", "the motion comes from the ID setup"
    )
    args.wearer_side = args.side
    return run_wearer(args)


NAMES = (
    "links.csv",
    "links.json",
    "links_envelope_l4.png",
    "links_envelope_l5.png",
    "links_deflection.png",
)


def run(args: argparse.Namespace) -> int:
    import json

    from ..dynamics.spring import SpringLaw
    from ..gait.gait_input import load_gait_input
    from ..links.sections import load_section
    from ..links.study import csv_rows, format_summary, run_links_study
    from ..mechanism.leg import load_leg
    from ..report.links_plots import plot_deflection, plot_envelope
    from ..study.torques import DEFAULT_SAMPLES, MIN_SAMPLES, run_torque_study
    from ._outputs import enforce_checks, in_range, output_folder

    n = DEFAULT_SAMPLES if args.samples is None else args.samples
    in_range(n, "--samples", MIN_SAMPLES, 100_000, "samples per cycle")
    with output_folder(args, args.out) as folder:
        folder.check_free(*NAMES)  # fail before the work, not after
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
        print(f"[2/4] torques at {n} samples, then the loads along the links", flush=True)
        torques = run_torque_study(
            gait, spring, n_samples=n, mech=mech, check_stroke=not args.no_stroke_check
        )
        study = run_links_study(torques, section, n_stations=args.stations, n_modes=args.modes)
        summary = study.summary
        print()
        print(format_summary(summary))
        print()
        enforce_checks(summary.self_checks, args)
        print("[3/4] writing links.csv and links.json", flush=True)
        csv_path = folder.write_text("links.csv", _csv_text(*csv_rows(study)))
        record = json.dumps(summary.record(), indent=2) + "\n"
        json_path = folder.write_text("links.json", record)
        print("[4/4] drawing the figures", flush=True)
        pngs = [
            folder.write_with("links_envelope_l4.png", lambda tmp: plot_envelope(study, tmp, "l4")),
            folder.write_with("links_envelope_l5.png", lambda tmp: plot_envelope(study, tmp, "l5")),
            folder.write_with("links_deflection.png", lambda tmp: plot_deflection(study, tmp)),
        ]
    for path in (csv_path, json_path, *pngs):
        print(f"wrote {path}")
    print(f"done in {elapsed_s():.1f} s")
    return 0


def _csv_text(table: Any, names: Sequence[str]) -> str:
    """links.csv: one row per sample and station, the link's name in the second column."""
    import io

    from ..links.study import CSV_COLUMNS

    buffer = io.StringIO()
    buffer.write(",".join(CSV_COLUMNS) + "\n")
    for row, name in zip(table, names, strict=True):
        vals = [f"{v:.15g}" for v in row]
        buffer.write(",".join([vals[0], name, *vals[1:]]) + "\n")
    return buffer.getvalue()


def run_wearer(args: argparse.Namespace) -> int:
    """``exo-pin links --wearer SETUP.xml``: the rear chain's loads, the device on the wearer."""
    import json
    from pathlib import Path

    from ..links.sections import load_section
    from ..report.links_plots import plot_envelope
    from ..selfcheck import loop_residual_check
    from ..wearer.device import build_wearer
    from ..wearer.links import (
        links_run,
        plot_wearer_deflection,
        run_wearer_links,
        stride_period,
        summarise_wearer_links,
        wearer_csv_rows,
    )
    from ..wearer.links_summary import format_wearer_links
    from ..wearer.study import leg_laws, run_condition
    from ..wearer.trial import load_trial
    from ._outputs import enforce_checks, output_folder
    from ._wearer_args import device_options, fit_device

    opts = device_options(args, args.wearer_side)
    mount, load, spring = opts.mount, opts.load_kg, opts.spring
    section = load_section(opts.params_path)
    print(f"[1/3] the wearer: {args.wearer} (the ID tool's steps)", flush=True)
    trial = load_trial(args.wearer)
    params, fit = fit_device(opts, trial, lambda msg: print(msg, flush=True))
    wm = build_wearer(trial.human, mount, params, load_kg=load, parts=opts.parts, section=section)
    print(f"[2/3] the device on {', '.join(sorted(wm.legs))}, load {load:g} kg", flush=True)
    cond = run_condition(
        "exo_load" if load > 0 else "exo", wm, trial.time_s, trial.q, trial.v, trial.a,
        trial.loads, leg_laws(spring, wm), source=trial.source,
        stroke_check=not args.no_stroke_check,
    )  # fmt: skip
    out = Path(args.out)
    written: list[Path] = []
    residual = loop_residual_check(cond.motion.residual_m, len(trial.time_s))
    enforce_checks([residual], args)
    run = links_run(
        str(args.wearer), trial, wm, cond, mount_file=mount.path, device_file=opts.parts.path,
        fit=fit,
    )  # fmt: skip
    print("[3/3] the links of each device leg: links.csv, links.json, figures", flush=True)
    for side in wm.legs:
        study = run_wearer_links(
            wm, cond.motion, cond.moments, section, side,
            stride_period_s=stride_period(trial, side),
            n_stations=args.stations, n_modes=args.modes,
        )  # fmt: skip
        summary = summarise_wearer_links(study, run, spring, [residual])
        with output_folder(args, out / side) as folder:
            folder.check_free(*NAMES)
            written += [
                folder.write_text("links.csv", _csv_text(*wearer_csv_rows(study))),
                folder.write_text("links.json", json.dumps(summary.record(), indent=2) + "\n"),
                folder.write_with(
                    "links_envelope_l4.png", lambda tmp, s=study: plot_envelope(s, tmp, "l4")
                ),
                folder.write_with(
                    "links_envelope_l5.png", lambda tmp, s=study: plot_envelope(s, tmp, "l5")
                ),
                folder.write_with(
                    "links_deflection.png", lambda tmp, s=study: plot_wearer_deflection(s, tmp)
                ),
            ]
        print()
        print(format_wearer_links(summary))
    print()
    for p in written:
        print(f"wrote {p}")
    print(f"done in {elapsed_s():.1f} s")
    return 0
