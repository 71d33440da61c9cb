"""``exo-pin so``: static optimization, equal to OpenSim's StaticOptimization analysis."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ._args import number_arg
from ._clock import elapsed_s
from ._outputs import add_output_options

if TYPE_CHECKING:
    from ..muscles.so_setup import SOSetup


def _exponent(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number > 1 (the exponent p of Σ aᵖ), got {text!r}"
        ) from None
    if not (value > 1 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 1, got {text!r}")
    return value


def add(sub: argparse._SubParsersAction) -> None:
    from ._wearer_args import add_setup_args

    p = sub.add_parser(
        "so",
        help="static optimization (muscle activations and forces), equal to OpenSim's",
        description="Run an OpenSim AnalyzeTool setup with a StaticOptimization analysis "
        "unchanged (--setup FILE), or the same from --model/--motion/--external-loads "
        "[--actuators FILE]. Writes DIR/<name>_StaticOptimization_activation.sto and "
        "_force.sto (OpenSim's format, columns and order) and DIR/summary.json. Files exo-pin "
        "did not write are kept unless --force.",
    )
    add_setup_args(p)
    p.add_argument(
        "--actuators",
        action="append",
        default=None,
        metavar="FILE",
        help="OpenSim force-set file of reserve/residual actuators (repeatable; with --model)",
    )
    p.add_argument("--start", type=number_arg("s"), default=None, help="first time [s]")
    p.add_argument("--end", type=number_arg("s"), default=None, help="last time [s]")
    p.add_argument(
        "--activation-exponent",
        type=_exponent,
        default=None,
        help="p in Σ aᵖ, > 1 (default: the setup's, or 2)",
    )
    p.add_argument("--out", default="results/so", help="output folder (default results/so)")
    add_output_options(p)
    p.set_defaults(func=run)


def _setup(args: argparse.Namespace) -> SOSetup:
    import dataclasses
    import math

    from ..errors import ParameterError
    from ..muscles.so_setup import read_so_setup, so_setup_from_options
    from ._wearer_args import check_setup_args

    check_setup_args(args, need_loads=False)
    if args.setup is not None:
        if args.actuators:
            raise ParameterError(
                "--setup names its own actuators (force_set_files): drop --actuators"
            )
        setup = read_so_setup(args.setup)
        if args.lowpass_hz is not None:
            setup = dataclasses.replace(setup, lowpass_hz=args.lowpass_hz)
        if args.start is not None or args.end is not None:
            t0, t1 = setup.time_range
            span = (t0 if args.start is None else args.start, t1 if args.end is None else args.end)
            setup = dataclasses.replace(setup, time_range=span)
        if args.activation_exponent is not None:
            setup = dataclasses.replace(setup, activation_exponent=args.activation_exponent)
    else:
        setup = so_setup_from_options(
            args.model,
            args.motion,
            args.external_loads,
            tuple(args.actuators or ()),
            -1.0 if args.lowpass_hz is None else args.lowpass_hz,
            args.start,
            args.end,
            2.0 if args.activation_exponent is None else args.activation_exponent,
        )
    if not (math.isfinite(setup.activation_exponent) and setup.activation_exponent > 1):
        raise ParameterError(
            f"--activation-exponent {setup.activation_exponent:g}: must be > 1 (default 2)"
        )
    return setup


def run(args: argparse.Namespace) -> int:
    import sys
    import time

    from ..muscles.so_report import output_names, so_checks, summary_table, write_outputs
    from ..muscles.so_run import run_so
    from ..muscles.so_summary import summarise_so
    from ._outputs import enforce_checks, output_folder

    def progress(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    progress("[1/3] reading the setup")
    setup = _setup(args)
    progress(f"[2/3] static optimization: {setup.coordinates_file.name}")
    t_so = time.perf_counter()
    so = run_so(setup)  # before the output folder: a refused run leaves no folder behind
    t_so = time.perf_counter() - t_so
    print(summary_table(so))
    r = so.result
    print(
        f"\n{r.times.size} frames, {len(r.muscles)} muscles, {len(r.actuators)} actuators; "
        f"Σ objective {r.objective.sum():.6g} (exponent {r.exponent:g})"
    )
    checks = so_checks(so)
    summ = summarise_so(so, checks)
    if summ.weak_frames:
        coords = sorted({w.coordinate for w in summ.weak_frames})
        print(
            f"the muscles were not enough (reserves > 5 %) at {len(summ.weak_frames)} "
            f"frame-coordinates: {', '.join(coords)}"
        )
    print()
    with output_folder(args, args.out) as folder:
        folder.check_free(*output_names(so))
        enforce_checks(checks, args)
        progress("[3/3] writing the activations, the forces and the summary")
        paths = write_outputs(so, folder, summ.record())
    print()
    for path in paths:
        print(f"wrote {path}")
    print(
        f"done in {elapsed_s():.2f} s "
        f"(static optimization {t_so * 1e3:.0f} ms, {r.times.size / t_so:.0f} frames/s)"
    )
    return 0
