"""``exo-pin sweep``: geometry × gaits, the exact spring per geometry, on Dask distributed.

With ``--wearer SETUP.xml[,...]`` (:func:`run_wearer`) the sweep is on the wearer model: every
design on every trial × load, its spring chosen by the rms of the moments or by the wearer's
muscles (``--objective activation|metabolic``). What is printed of the best designs is in
:mod:`exo_pin.cli._sweep_best`."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ._clock import elapsed_s
from ._outputs import add_output_options
from ._sweep_best import print_best, print_muscles
from ._wearer_args import add_device_args

if TYPE_CHECKING:
    from ..sweep.best import BestDesigns
    from ..sweep.options import SweepOptions


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="sweep the device geometry over many gaits (exact spring per geometry, on Dask)",
    )
    space = p.add_mutually_exclusive_group(required=True)
    space.add_argument(
        "--grid",
        default=None,
        help="full grid NAME=LO:HI:N,... (e.g. a5_mm=20:150:14,l6_mm=120:180:4)",
    )
    space.add_argument("--lhs", type=int, default=None, help="N designs of a Latin hypercube")
    p.add_argument("--ranges", default=None, help="with --lhs: NAME=LO:HI,...")
    p.add_argument("--seed", type=int, default=0, help="seed of the Latin hypercube (default 0)")
    p.add_argument(
        "--gaits",
        nargs="+",
        default=None,
        help="gait files, folders, or default-variants (normal.gcd mean, ±1 SD, ±2 SD at three "
        "stride times; the default) for the swing-leg model",
    )
    p.add_argument("--side", default="r", choices=("r", "l"), help="which leg (default r)")
    p.add_argument("--samples", type=int, default=100, help="samples per cycle (default 100)")
    p.add_argument(
        "--objective",
        default="rms",
        choices=("rms", "activation", "metabolic"),
        help="rms torque [N·m] (exact; default); with --wearer also activation (the muscles' "
        "Σ a², exact) or metabolic (Umberger 2010 [W/kg], IPOPT): each design's spring chosen "
        "by the wearer's muscles",
    )
    p.add_argument(
        "--load-kg", default=None, help="with --wearer: carried loads LIST [kg] (default: mount's)"
    )
    p.add_argument(
        "--wearer",
        default=None,
        help="sweep on the wearer model: ID setups SETUP.xml[,SETUP2.xml...] (every trial × load)",
    )
    p.add_argument("--mount", default=None, help="with --wearer: mount TOML (default: shipped)")
    add_device_args(p, "with --wearer: ", fit=False)
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument("--out", default="results/sweep", help="output folder (default results/sweep)")
    p.add_argument("--scheduler", default=None, help="an existing Dask scheduler tcp://HOST:PORT")
    p.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: cores)"
    )
    p.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--chunk-size", type=int, default=None, help="designs per task (default ~1 s)")
    p.add_argument("--resume", action="store_true", help="compute only the chunks not on disk")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--yes",
        action="store_true",
        help="run a sweep estimated to need more than half the memory or more than an hour "
        "(refused otherwise, with the estimate)",
    )
    add_output_options(p, checks=False)
    p.set_defaults(func=run)


def sweep_options(args: argparse.Namespace) -> SweepOptions:
    """The run options from the flags, once: the local workers default to the cores."""
    import os

    from ..sweep.options import SweepOptions

    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    return SweepOptions(
        scheduler=args.scheduler, workers=workers, serial=args.serial, resume=args.resume,
        chunk_size=args.chunk_size, progress=not args.no_progress, confirm_size=args.yes,
    )  # fmt: skip


def where(options: SweepOptions) -> str:
    """Where the sweep runs, in words."""
    return (
        "in this process" if options.serial
        else f"on {options.scheduler}" if options.scheduler
        else f"on a local Dask cluster of {options.workers} worker(s)"
    )  # fmt: skip


def interrupted(out: str) -> int:
    """After Ctrl-C: say how many chunks are on disk and how to go on; the exit code."""
    import os
    import sys

    chunks = os.path.join(out, "chunks")
    n = (
        len([f for f in os.listdir(chunks) if f.endswith(".parquet")])
        if os.path.isdir(chunks)
        else 0
    )
    print(f"\ninterrupted: {n} finished chunk(s) are in {chunks}; run the same command "
          "with --resume to compute the rest", file=sys.stderr)  # fmt: skip
    return 130


def run_and_report(
    args: argparse.Namespace,
    compute: Callable[[Any], Any],
    describe: Callable[[Any], list[str]],
    show_best: Callable[[BestDesigns], int] | None = None,
) -> int:
    """Run ``compute(folder)`` (a sweep into the output folder) and print ``describe(result)``,
    the best designs (``show_best(best)``, its exit status; default :func:`print_best`) and the
    files written; after Ctrl-C, what is on disk and how to go on."""

    from ._outputs import output_folder

    try:
        with output_folder(args, args.out) as folder:
            res = compute(folder)
    except KeyboardInterrupt:
        return interrupted(args.out)
    for line in describe(res):
        print(line)
    status = 0
    if show_best is None:
        print_best(res.best)
    else:
        status = show_best(res.best)
    for written in folder.written:
        print(f"wrote {written.path}")
    print(f"done in {elapsed_s():.1f} s")
    return status


def _refuse_other_mode(args: argparse.Namespace) -> None:
    """Flags the chosen mode or space ignores refused by name (swing leg or wearer; grid or
    Latin hypercube; in this process, on a scheduler or on local workers)."""
    from ..errors import ParameterError
    from ._modes import refuse_other_mode

    if args.wearer is not None:
        refuse_other_mode(
            args, ("gaits", "side", "samples"), "--wearer SETUP.xml",
            "the trials, both legs and their frames come from the ID setups",
        )  # fmt: skip
    else:
        wearer = ("load_kg", "mount", "device", "masses")
        refuse_other_mode(args, wearer, "on gaits", "used only with --wearer SETUP.xml")
        if args.objective in MUSCLE_OBJECTIVES:
            raise ParameterError(
                f"sweep --objective {args.objective} judges each design's spring by the "
                "wearer's muscles: it needs --wearer SETUP.xml (an ID setup whose model has "
                "muscles); on gaits the objective is rms"
            )
    if args.grid is not None:
        refuse_other_mode(args, ("seed",), "--grid", "the seed is of a Latin hypercube, --lhs")
    if args.serial:
        refuse_other_mode(
            args, ("scheduler", "workers"), "--serial", "it runs in this process, without Dask"
        )
    elif args.scheduler is not None:
        refuse_other_mode(
            args, ("workers",), "--scheduler", "the scheduler's own workers run the sweep"
        )
    if args.workers is not None and args.workers < 1:
        raise ParameterError(
            f"--workers {args.workers}: give at least 1 local worker process "
            "(or --serial to run in this process)"
        )


MUSCLE_OBJECTIVES = ("activation", "metabolic")
"""The objectives that judge the spring by the wearer's muscles (``--wearer`` only)."""

TIMED_FROM = 100
"""Sweeps of more designs than this time one design first, to estimate the whole."""

TIMED_FROM_MUSCLES = 10
"""The same with a muscle objective (a design takes seconds to minutes)."""


def budget(
    options: SweepOptions,
    n_designs: int,
    n_cases: int,
    evaluate_one: Callable[[], object] | None = None,
    timed_from: int = TIMED_FROM,
) -> None:
    """Refuse a sweep too large for this machine's memory or an hour, unless ``--yes``; with
    ``evaluate_one`` (one design on every case) and more than ``timed_from`` designs, its
    time is measured and counted in."""
    import time

    from ..sweep.budget import SweepBudget, check_budget, machine_memory_bytes
    from ..sweep.evaluate import ROW_COLUMNS

    per = None
    if evaluate_one is not None and n_designs > timed_from and not options.confirm_size:
        t0 = time.perf_counter()
        evaluate_one()
        per = time.perf_counter() - t0
    estimate = SweepBudget(n_designs, n_cases, len(ROW_COLUMNS), per, options.budget_workers)
    check_budget(estimate, options.confirm_size, memory_bytes=machine_memory_bytes())


def run(args: argparse.Namespace) -> int:
    from ..errors import ExoPinError
    from ..mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from ..sweep.evaluate import evaluate_design
    from ..sweep.gaits import load_sweep_gaits
    from ..sweep.run import run_sweep
    from ..sweep.space import SweepSpecError, grid_size, grid_space, lhs_space

    _refuse_other_mode(args)
    options = sweep_options(args)
    if args.lhs is not None:
        if args.ranges is None:
            raise SweepSpecError("--ranges", "", "--lhs N needs --ranges NAME=LO:HI,...")
        budget(options, args.lhs, 1)  # before the designs are drawn
        space = lhs_space(args.lhs, args.ranges, seed=args.seed)
    else:
        if args.ranges is not None:
            raise SweepSpecError("--ranges", args.ranges, "--ranges goes with --lhs, not --grid")
        budget(options, grid_size(args.grid), 1)  # before the grid is built
        space = grid_space(args.grid)
    if args.samples < 8:
        raise ExoPinError(f"--samples must be an integer >= 8, however it is {args.samples}")
    if args.wearer is not None:
        return run_wearer(args, space, options)
    base = load_params(args.params or DEFAULT_PARAMS_PATH)
    gaits = load_sweep_gaits(list(args.gaits or ["default-variants"]), args.samples, side=args.side)
    budget(
        options, len(space), len(gaits), lambda: evaluate_design(0, space.design(0), base, gaits)
    )
    print(
        f"sweep: {len(space)} designs ({space.spec}) × {len(gaits)} gaits, {where(options)}",
        flush=True,
    )
    return run_and_report(
        args,
        lambda folder: run_sweep(space, base, gaits, args.out, options, folder=folder),
        lambda res: [
            f"{res.n_chunks} chunks of {res.chunk_size} designs, {res.computed_chunks} computed "
            f"now in {res.compute_s:.1f} s ({res.designs_per_s:.1f} designs/s)"
        ],
    )


def _loads(text: str | None, mount: Any) -> tuple[float, ...]:
    """``--load-kg 0,20`` → the loads [kg], each checked by the mount's load limits."""
    from ..errors import ParameterError

    if text is None:
        return (float(mount.load_kg),)
    out: list[float] = []
    for item in str(text).split(","):
        item = item.strip()
        try:
            kg = float(item)
        except ValueError:
            raise ParameterError(
                f"--load-kg: {item!r} is not a number; expected a list of loads in kg such as 0,20",
                options=("load_kg",),
            ) from None
        if not math.isfinite(kg):
            raise ParameterError(f"--load-kg: {item!r} is not finite", options=("load_kg",))
        kg = float(mount.with_load(kg).load_kg)
        if kg in out:
            raise ParameterError(f"--load-kg: {kg:g} kg is given twice", options=("load_kg",))
        out.append(kg)
    return tuple(out)


def _muscles(objective: str, tr: Any) -> Any:
    """The trial's muscles for a muscle objective (``None`` for rms); a model without any is
    refused, naming the flag."""
    from ..errors import ParameterError
    from ..sweep.wearer_muscles import MUSCLE_OBJECTIVES
    from ..wearer.muscle_judge import wearer_muscles

    if objective not in MUSCLE_OBJECTIVES:
        return None
    wm = wearer_muscles(tr.human.path, tr.human)
    if wm is None:
        raise ParameterError(
            f"sweep --objective {objective}: the model {tr.human.path} has no muscles to judge "
            "the spring by; sweep a model with muscles, or --objective rms"
        )
    return wm


def run_wearer(args: argparse.Namespace, space: Any, options: SweepOptions) -> int:
    """Read the trials, run :func:`exo_pin.sweep.wearer_eval.run_wearer_sweep`, report."""
    import dataclasses

    from ..errors import WearerError
    from ..mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from ..sweep.wearer_eval import (
        WearerSetting,
        evaluate_wearer_design,
        run_wearer_sweep,
        sweep_trial,
    )
    from ..sweep.wearer_muscles import MUSCLE_OBJECTIVES
    from ..wearer.mount import load_mount
    from ..wearer.trial import load_trial

    mount = load_mount(args.mount) if args.mount else load_mount()
    loads = _loads(args.load_kg, mount)
    params = load_params(args.params or DEFAULT_PARAMS_PATH)
    setups = [s.strip() for s in str(args.wearer).split(",") if s.strip()]
    if not setups:
        raise WearerError("--wearer: no ID setup given", hint="give SETUP.xml[,SETUP2.xml...]")
    from ..wearer.mount_sides import check_mount

    trials = []
    for s in setups:
        tr = load_trial(s)
        check_mount(tr.human, mount)  # a mount that cannot be built: refused now, not as
        # "0 feasible designs"
        trials.append(sweep_trial(tr, _muscles(args.objective, tr)))
    names = [t.name for t in trials]
    for i, t in enumerate(trials):  # unique labels, as the swing-leg gaits
        if names.count(t.name) > 1:
            trials[i] = dataclasses.replace(t, name=f"{t.name}#{names[: i + 1].count(t.name)}")
    from ..links.sections import load_section
    from ..wearer.device_file import load_device
    from ..wearer.parts import study_parts

    parts = study_parts(params) if args.masses == "study" else load_device(args.device, params)
    section = load_section(args.params or DEFAULT_PARAMS_PATH)
    setting = WearerSetting(
        params, mount, loads, parts=parts, section=section, objective=args.objective
    )
    by_muscles = args.objective in MUSCLE_OBJECTIVES
    budget(
        options, len(space), len(trials) * len(loads),
        lambda: evaluate_wearer_design(0, space.design(0), setting, trials),
        TIMED_FROM_MUSCLES if by_muscles else TIMED_FROM,
    )  # fmt: skip
    print(
        f"sweep on the wearer: {len(space)} designs ({space.spec}) × {len(trials)} trial(s) × "
        f"loads {', '.join(f'{m:g}' for m in loads)} kg, {where(options)}",
        flush=True,
    )
    return run_and_report(
        args,
        lambda folder: run_wearer_sweep(space, setting, trials, args.out, options, folder=folder),
        lambda res: [
            f"{res.n_chunks} chunks of {res.chunk_size} designs, {res.computed_chunks} computed "
            f"now in {res.compute_s:.1f} s ({res.designs_per_s:.2f} designs/s, {res.n_gaits} "
            "cases each)",
            f"objective: rms of {', '.join(res.best.wearer.coordinates)} [N·m] per trial × load"
            if not by_muscles
            else f"objective: {args.objective}, each design's spring chosen by the wearer's "
            "muscles (rms of the moments beside it)",
        ],
        print_muscles if by_muscles else None,
    )
