"""``exo-pin torques``: the driving torques over a gait cycle (Figs. 12–13)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ._args import number_arg
from ._clock import elapsed_s
from ._gait_args import add_gait_file, gait_input, print_gait
from ._outputs import add_output_options

if TYPE_CHECKING:
    from ..report.figure_worker import FigureWorker


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("torques", help="driving torques over a gait cycle (Figs. 12-13)")
    add_gait_file(p)
    p.add_argument(
        "--stiffness",
        type=number_arg("N/mm"),
        default=None,
        help="CS stiffness [N/mm] (default: the parameter file's, 2 N/mm)",
    )
    p.add_argument(
        "--preload", type=number_arg("N"), default=None, help="CS preload F0 [N] (default 0)"
    )
    p.add_argument(
        "--compression-only",
        action="store_true",
        help="the spring cannot pull: F = max(0, F0 + k·(L_ref − L))",
    )
    p.add_argument("--samples", type=int, default=None, help="samples per cycle (default 100)")
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument(
        "--no-stroke-check",
        action="store_true",
        help="compute even where the CS leaves its stroke [l7, l6 + l7] (reported)",
    )
    p.add_argument("--out", default="results", help="output folder (default results/)")
    add_output_options(p)
    p.set_defaults(func=run)


NAMES = ("torques.csv", "summary.json", "torques.png", "spring.png", "angle_relations.png")


def run(args: argparse.Namespace) -> int:
    from ..report.figure_worker import FigureWorker

    # started first, so that the worker imports matplotlib while this process computes
    with FigureWorker() as figures:
        return _run(args, figures)


def _run(args: argparse.Namespace, figures: FigureWorker) -> int:
    import io
    import json

    import numpy as np

    from ..dynamics.spring import SpringLaw
    from ..gait.plot import plot_fit
    from ..mechanism.kinematics import closed_form
    from ..mechanism.leg import load_leg
    from ..report import plots
    from ..report.figure_worker import FigureJob
    from ..report.torques_table import CSV_COLUMNS, csv_table, format_summary
    from ..study.torques import DEFAULT_SAMPLES, MIN_SAMPLES, run_torque_study
    from ._outputs import enforce_checks, in_range, output_folder

    in_range(args.stiffness, "--stiffness", 0.0, 200.0, "N/mm", "a leg exoskeleton's CS spring")
    in_range(args.preload, "--preload", -5000.0, 5000.0, "N")
    n = DEFAULT_SAMPLES if args.samples is None else args.samples
    in_range(n, "--samples", MIN_SAMPLES, 100_000, "samples per cycle")
    with output_folder(args, args.out) as folder:
        folder.check_free(*NAMES, "gait_fit.png")
        print(
            f"[1/4] reading and fitting the gait: {args.gait or 'default (gaitutils normal.gcd)'}",
            flush=True,
        )
        gait = gait_input(args)
        print_gait(gait)
        mech = load_leg(args.params)
        params = mech.params
        k = params.k_N_per_mm if args.stiffness is None else args.stiffness
        f0 = params.F0_N if args.preload is None else args.preload
        spring = SpringLaw.from_user(
            k, f0, mech.reference_length_m, compression_only=args.compression_only
        )
        print(f"[2/4] closing the loops and solving the torques at {n} samples", flush=True)
        study = run_torque_study(
            gait, spring, n_samples=n, mech=mech, check_stroke=not args.no_stroke_check
        )
        r = study.result
        checks = study.checks()
        print()
        print(format_summary(study))
        print()
        enforce_checks(checks, args)
        print("[3/4] writing the table and the summary", flush=True)
        buffer = io.StringIO()
        np.savetxt(
            buffer,
            csv_table(r),
            delimiter=",",
            header=",".join(CSV_COLUMNS),
            comments="",
            fmt="%.15g",
        )
        csv_path = folder.write_text("torques.csv", buffer.getvalue())
        summary = study.record(checks)
        json_path = folder.write_text("summary.json", json.dumps(summary, indent=2) + "\n")
        print("[4/4] drawing the figures", flush=True)
        pose = closed_form(r.trajectory.q_act, params, check=False)
        curves = plots.TorqueCurves.of(r)  # plain arrays: the worker unpickles no Pinocchio
        # costs: their drawing times, relative (1.0, 0.74, 0.66, 0.42 billion instructions,
        # fit, torques, angles, spring); the worker starts with the costliest
        jobs = [
            FigureJob("torques.png", plots.plot_torques, (curves,), cost=4),
            FigureJob("spring.png", plots.plot_spring, (curves,), cost=2),
            FigureJob(
                "angle_relations.png",
                plots.plot_angle_relations,
                (pose,),
                {"title": "α, β, β1 along the gait cycle"},
                cost=3,
            ),
        ]
        trial, cycle = gait.trial, gait.cycle
        if trial is not None and cycle is not None:  # not for a fit read from its record
            jobs.append(FigureJob("gait_fit.png", plot_fit, (trial, cycle, gait.fit), cost=5))
        # all by the worker: this process would first have to import matplotlib (0.3 s)
        pngs = figures.write(folder, jobs, remote=len(jobs))
    for path in (csv_path, json_path, *pngs):
        print(f"wrote {path}")
    print(f"done in {elapsed_s():.1f} s")
    return 0
