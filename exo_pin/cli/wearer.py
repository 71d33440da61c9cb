"""``exo-pin wearer``: the wearer's joint moments with the exoskeleton on, stance included."""

from __future__ import annotations

import argparse

from ._args import number_arg
from ._outputs import add_output_options

END_STOP_N_PER_MM = 500.0
"""The end stops' default stiffness [N/mm] (assumed: a polyurethane bumper of a few mm)."""


def add(sub: argparse._SubParsersAction) -> None:
    from ._wearer_args import add_device_args, add_setup_args

    p = sub.add_parser(
        "wearer",
        help="the wearer's moments with the device on both legs and a carried load",
        description="Mount the exoskeleton on an OpenSim model and compute, on the ID setup's "
        "frames and ground reactions, the wearer's moments for (a) no device, (b) the device "
        "without spring, (c) the device with the spring, and the same carrying the load. Writes "
        "DIR/wearer.sto, DIR/summary.json and three PNGs.",
    )
    add_setup_args(p)
    p.add_argument("--mount", default=None, metavar="FILE", help="mount TOML (default: shipped)")
    p.add_argument(
        "--load-kg",
        type=number_arg("kg"),
        default=None,
        help="carried load [kg] (default: the mount's, 20 kg)",
    )
    p.add_argument(
        "--stiffness",
        type=number_arg("N/mm"),
        default=None,
        help="CS stiffness [N/mm] (default: the parameter file's)",
    )
    p.add_argument(
        "--preload",
        type=number_arg("N"),
        default=None,
        help="CS preload F0 [N] (default: the parameter file's)",
    )
    p.add_argument("--compression-only", action="store_true", help="the spring cannot pull")
    p.add_argument(
        "--end-stops",
        nargs="?",
        type=number_arg("N/mm"),
        const=END_STOP_N_PER_MM,
        default=None,
        metavar="N_PER_MM",
        help="keep the parameter file's CS and model its end stops: beyond its stroke an "
        f"elastic stop this stiff carries the reaction (default {END_STOP_N_PER_MM:g} N/mm, "
        "assumed: a polyurethane bumper)",
    )
    p.add_argument(
        "--clutch",
        default=None,
        metavar="ENGAGE:RELEASE",
        help="a clutched CS, engaged from ENGAGE to RELEASE %% of each leg's gait cycle (0: its "
        "heel strike, e.g. 0:40); it acts from its length at engagement (F0 not used)",
    )
    p.add_argument("--params", default=None, metavar="TOML", help="device parameter file")
    add_device_args(p)
    p.add_argument("--side", choices=("r", "l"), default=None, help="the device on one leg only")
    p.add_argument(
        "--param-lengths",
        action="store_true",
        help="take l_b, l1, l2, l3, l8 from the parameter file (misfit reported) instead of "
        "fitting them to the wearer",
    )
    p.add_argument(
        "--no-stroke-check", action="store_true", help="compute through CS over-extension"
    )
    p.add_argument(
        "--no-muscles",
        action="store_true",
        help="skip the muscle level (static optimization and metabolic rate per condition)",
    )
    p.add_argument(
        "--actuators",
        action="append",
        default=None,
        metavar="FILE",
        help="OpenSim force-set file of reserves/residuals for the muscle level (repeatable; "
        "default: the model's actuators, else a unit reserve on every coordinate)",
    )
    p.add_argument("--out", default="results/wearer", help="output folder (default results/wearer)")
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import sys
    import time

    import numpy as np

    from ..mechanism.params import DEFAULT_PARAMS_PATH
    from ..wearer.cuff_report import cuff_table, format_cuff_table
    from ..wearer.cuff_report import sto_columns as cuff_columns
    from ..wearer.parts import budget_table
    from ..wearer.report import NAMES, table, write_outputs
    from ..wearer.study import run_wearer_study
    from ..wearer.summary import summarise_wearer
    from ..wearer.trial import load_trial
    from ._outputs import enforce_checks, output_folder
    from ._wearer_args import check_setup_args, device_options, fit_device, setup_from_args

    def progress(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    t_start = time.perf_counter()
    # the options first: a bad load or mount is refused before any file is read
    opts = device_options(args, args.side)
    params, mount, load, spring = opts.params, opts.mount, opts.load_kg, opts.spring
    check_setup_args(args, need_loads=True)
    if args.end_stops is not None and args.end_stops <= 0:
        from ..errors import ParameterError

        raise ParameterError(
            f"--end-stops {args.end_stops:g}: the stops' stiffness must be > 0 N/mm"
        )
    clutch = None
    if args.clutch is not None:  # refused before any file is read
        from ..errors import ParameterError
        from ..wearer.clutch import parse_window

        if args.preload is not None:
            raise ParameterError(
                "--preload with --clutch: a clutched CS acts from its length at engagement, so "
                "its force starts at zero; drop --preload (or --clutch)"
            )
        clutch = parse_window(args.clutch)
    with output_folder(args, args.out) as folder:
        folder.check_free(*NAMES)  # fail before the work, not after
        setup = setup_from_args(args, need_loads=True)
        progress(
            f"[1/3] the wearer: {setup.model_file.name}, {setup.coordinates_file.name} "
            "(the ID tool's steps)"
        )
        trial = load_trial(setup)
        hm = trial.human
        if args.end_stops is not None:
            opts = dataclasses.replace(opts, fit=False)
            progress(
                f"the CS's end stops carry the reaction beyond its stroke ({args.end_stops:g} N/mm)"
            )
        params, fit = fit_device(opts, trial, progress)
        wmus = None
        if not args.no_muscles:  # the muscles read (or refused) before the study
            from ..wearer.muscle_report import read_wearer_muscles

            wmus = read_wearer_muscles(setup.model_file, hm, args.actuators or ())
        phases = None
        if clutch is not None:
            from ..wearer.clutch import gait_phases

            phases = gait_phases(trial.time_s, trial.id_result.events, sorted(mount.sides))
        progress(
            f"[2/3] the device on {', '.join(sorted(mount.sides))}, load {load:g} kg: "
            "six conditions"
        )
        study = run_wearer_study(
            trial, mount, params, spring=spring, clutch=clutch, load_kg=load,
            fit_lengths=not args.param_lengths, stroke_check=not args.no_stroke_check,
            progress=progress,
            parts=opts.parts, section=opts.section, phases=phases,
            end_stop_N_per_m=None if args.end_stops is None else 1000.0 * args.end_stops,
        )  # fmt: skip
        summ = summarise_wearer(
            study, trial, setup, params_file=str(args.params or DEFAULT_PARAMS_PATH),
            mount_file=mount.path, parts=opts.parts, fit=fit, muscles=wmus, progress=progress,
        )  # fmt: skip
        cuffs, muscles, legs = summ.cuffs, summ.muscles, summ.legs
        print(table(study, summ.moments, hm.total_mass))
        print(format_cuff_table(cuff_table(cuffs)))
        if muscles is not None:
            from ..wearer.muscle_report import muscle_table

            print(muscle_table(muscles.summary))
        print("assumptions:")
        for a in summ.assumptions:
            print(f"  - {a}")
        for s, used in legs.items():
            stops = used.stop_force_range_N
            print(
                f"device leg {s}: lengths "
                f"{', '.join(f'{k} {v:.1f}' for k, v in used.lengths_used_mm.items())} mm; "
                f"CS L {used.L_range_mm[0]:.1f}–{used.L_range_mm[1]:.1f} mm "
                f"(L_ref {used.L_ref_mm:.1f}), "
                f"outside the stroke {100 * used.out_of_stroke_fraction:.1f} % of frames"
                + ("" if stops is None else f", end stops {stops[0]:+.0f} … {stops[1]:+.0f} N")
            )
        print(budget_table(study.conditions["exo_nospring"].model.budget))
        enforce_checks(summ.self_checks, args)
        progress("[3/3] writing wearer.sto, summary.json and the figures")
        extra = cuff_columns(cuffs)
        if muscles is not None:
            extra = (extra[0] + muscles.columns[0], np.hstack([extra[1], muscles.columns[1]]))
        paths = write_outputs(study, trial.id_result.events, summ.record(), folder, extra)
    print()
    for p in paths:
        print(f"wrote {p}")
    print(f"done in {time.perf_counter() - t_start:.2f} s")
    return 0
