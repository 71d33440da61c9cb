"""``exo-pin pipeline``: a lab trial to the wearer's answer, c3d → IK → ID → wearer.

Each stage calls the library function of its command (``exo-pin c3d``, ``ik``, ``id``,
``wearer``) and writes that command's files into ``DIR/<stage>/`` through its own output folder,
so that a finished stage is complete on disk: Ctrl-C keeps the finished stages, and ``--resume``
starts from the first stage whose files are missing. The end prints one table: the wearer's
sagittal moments and the joint-work metabolic proxy without the device, with it (the parameter
file's spring) and with the best spring for walking (``optimise --wearer``'s exact optimum), and
every stage's self-checks.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._args import number_arg
from ._outputs import add_output_options
from ._wearer_args import add_device_args

STAGES = ("c3d", "ik", "id", "wearer")


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pipeline",
        help="a lab trial to the wearer's moments: c3d → inverse kinematics → ID → wearer",
        description="From --c3d FILE (or --trc and --grf) and --model: the c3d's .trc and GRF "
        "(DIR/c3d), inverse kinematics (DIR/ik), inverse dynamics (DIR/id), the wearer with the "
        "device and the best spring (DIR/wearer); one table at the end.",
    )
    p.add_argument("--c3d", default=None, metavar="FILE.c3d", help="the lab trial")
    p.add_argument("--trc", default=None, metavar="T.trc", help="markers (instead of --c3d)")
    p.add_argument(
        "--grf", default=None, metavar="GRF.xml", help="ExternalLoads .xml or GRF .mot (with --trc)"
    )
    p.add_argument("--model", required=True, metavar="M.osim", help="OpenSim 4 model")
    p.add_argument("--ik-tasks", default=None, metavar="FILE", help="IK task set (or IK setup)")
    p.add_argument("--plates", default=None, metavar="1=BODY,2=BODY", help="plate → body")
    p.add_argument("--rotate", default=None, metavar="AXIS:DEG", help="lab → OpenSim axes")
    p.add_argument(
        "--lowpass-hz",
        type=number_arg("Hz"),
        default=6.0,
        help="ID's coordinate low-pass cutoff [Hz] (default 6; negative: none)",
    )
    p.add_argument("--mount", default=None, metavar="FILE", help="mount TOML (default: shipped)")
    p.add_argument("--load-kg", type=number_arg("kg"), default=None, help="carried load [kg]")
    p.add_argument("--params", default=None, metavar="TOML", help="device parameter file")
    add_device_args(p)
    p.add_argument(
        "--no-stroke-check", action="store_true", help="compute through CS over-extension"
    )
    p.add_argument("--resume", action="store_true", help="keep finished stages, run the rest")
    p.add_argument("--out", default="results/pipeline", help="output folder")
    add_output_options(p)
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> None:
    from ..errors import ParameterError

    if bool(args.c3d) == bool(args.trc):
        raise ParameterError("give --c3d FILE.c3d, or --trc T.trc with --grf GRF")
    if args.trc and not args.grf:
        raise ParameterError("--trc needs --grf (an ExternalLoads .xml or a GRF .mot)")
    if args.c3d and args.grf:
        raise ParameterError("--c3d brings its own ground reactions: drop --grf")
    if args.c3d and not Path(args.c3d).is_file():
        raise ParameterError(f"--c3d {args.c3d}: file not found")


def _done(folder: Path, names: list[str]) -> bool:
    return (folder / "summary.json").is_file() and all((folder / n).is_file() for n in names)


def _stage_c3d(args: argparse.Namespace, out: Path, state: dict[str, Any]) -> list[Any]:
    import dataclasses

    from ..lab.c3d_export import assign_by_ik, c3d_checks, export_c3d, write_c3d_outputs
    from ._lab_args import parse_plates, parse_rotation
    from ._outputs import enforce_checks, output_folder

    stem = Path(args.c3d).stem
    state["trc"] = out / f"{stem}.trc"
    state["grf"] = out / f"{stem}_grf.xml"
    if args.resume and _done(out, [state["trc"].name, state["grf"].name]):
        return []
    rotation = parse_rotation(args.rotate) if args.rotate else None
    export = export_c3d(args.c3d, rotation)
    if args.plates:
        bodies = tuple(parse_plates(args.plates, len(export.trial.plates)))
        export = dataclasses.replace(export, bodies=bodies)
    else:
        export = assign_by_ik(export, args.model, args.ik_tasks)
    checks = c3d_checks(export)
    enforce_checks(checks, args)
    with output_folder(args, out) as folder:
        write_c3d_outputs(export, folder, checks)
    return checks


def _stage_ik(args: argparse.Namespace, out: Path, state: dict[str, Any]) -> list[Any]:
    from ..lab.ik_run import ik_checks, run_ik, setup_from_options, write_ik_outputs
    from ._outputs import enforce_checks, output_folder

    setup = setup_from_options(args.model, state["trc"], args.ik_tasks)
    state["motion"] = out / setup.output_motion_file
    if args.resume and _done(out, [setup.output_motion_file]):
        return []
    ik = run_ik(setup)
    checks = ik_checks(ik)
    enforce_checks(checks, args)
    with output_folder(args, out) as folder:
        write_ik_outputs(ik, folder, checks)
    return checks


def _id_setup(args: argparse.Namespace, state: dict[str, Any]) -> Any:
    """The ID from the motion's second frame to its last but one: its times are rounded
    (1/60 s to the .trc's decimals), so the ID tool resamples them, as OpenSim does, and the
    resampled first frame may fall a rounding before the ground reactions start."""
    from ..human.id_setup import setup_from_options
    from ..human.storage import read_storage

    t = read_storage(state["motion"]).time
    return setup_from_options(
        args.model, state["motion"], state["grf"], args.lowpass_hz, float(t[1]), float(t[-2])
    )


def _stage_id(args: argparse.Namespace, out: Path, state: dict[str, Any]) -> list[Any]:
    from ..human.id_report import NAMES, id_checks, write_outputs
    from ..human.id_summary import summarise_id
    from ..wearer.trial import load_trial
    from ._outputs import enforce_checks, output_folder

    state["trial"] = load_trial(_id_setup(args, state))  # the ID tool's steps, once
    if args.resume and _done(out, list(NAMES)):
        return []
    result = state["trial"].id_result
    checks = id_checks(result)
    enforce_checks(checks, args)
    with output_folder(args, out) as folder:
        write_outputs(result, folder, summarise_id(result, checks))
    return checks


def _stage_wearer(args: argparse.Namespace, out: Path, state: dict[str, Any]) -> list[Any]:
    import json

    from ..dynamics.spring import SpringLaw
    from ..wearer.pipeline_summary import summarise_pipeline_wearer
    from ..wearer.report import write_outputs
    from ..wearer.spring_choice import optimise_for_wearer
    from ..wearer.spring_design import select_coordinates
    from ..wearer.study import run_wearer_study
    from ._outputs import enforce_checks, output_folder
    from ._wearer_args import device_options, fit_device

    opts = device_options(args)
    tr = state["trial"]
    hm = tr.human
    params, fit = fit_device(opts, tr, lambda msg: print(f"      {msg}", flush=True))
    common: dict[str, Any] = {
        "load_kg": opts.load_kg,
        "stroke_check": not args.no_stroke_check,
        "parts": opts.parts,
        "section": opts.section,
    }
    study = run_wearer_study(tr, opts.mount, params, spring=opts.spring, **common)
    cols = select_coordinates(tuple(c.name for c in hm.coordinates), None)
    best = optimise_for_wearer(
        tr, opts.mount, params, columns=cols, compression_only=opts.spring.compression_only,
        **common,
    )  # fmt: skip
    spring = SpringLaw(best.k_N_per_m, best.F0_N, compression_only=opts.spring.compression_only)
    best_study = run_wearer_study(tr, opts.mount, params, spring=spring, **common)
    state["study"], state["best"] = study, best_study
    summ = summarise_pipeline_wearer(study, best_study, tr, fit)
    enforce_checks(summ.self_checks, args)
    with output_folder(args, out) as folder:
        write_outputs(study, tr.id_result.events, summ.record(), folder)
        folder.write_text("best_spring.json", json.dumps(best.record(), indent=2) + "\n")
    return list(summ.self_checks)


def _table(state: dict[str, Any]) -> str:
    import numpy as np

    from ..muscles.work_proxy import joint_work

    study, best = state["study"], state["best"]
    load = study.load_kg
    tag = "_load" if load > 0 and "exo_load" in study.conditions else ""
    a, b = study.spring, best.spring
    legs = ", ".join(sorted(study.exo.model.legs))
    carrying = f", carrying {load:g} kg" if tag else ""
    runs = ((study, "noexo" + tag), (study, "exo" + tag), (best, "exo" + tag))
    lines = [
        f"the wearer's moments, rms over the trial [N·m], device on {legs}{carrying}:",
        f"{'coordinate':<20}{'no device':>12}{'device':>24}{'best spring':>24}",
        f"{'':<20}{'':>12}{f'k {a.k_N_per_mm:.3g} N/mm, F0 {a.F0_N:.3g} N':>24}"
        f"{f'k {b.k_N_per_mm:.3g} N/mm, F0 {b.F0_N:.3g} N':>24}",
    ]
    cols = [
        i
        for i, name in enumerate(study.coordinates)
        if name.startswith(("hip_flexion", "knee_angle", "ankle_angle"))
    ]
    for i in cols:
        rms = [float(np.sqrt(np.mean(s.u(c)[:, i] ** 2))) for s, c in runs]
        lines.append(f"{study.coordinates[i]:<20}{rms[0]:>12.2f}{rms[1]:>24.2f}{rms[2]:>24.2f}")
    t = study.time_s
    qd = study.conditions["noexo"].motion.coords_v[:, cols]
    names = [study.coordinates[i] for i in cols]
    rate = [joint_work(t, s.u(c)[:, cols], qd, names).energy / (t[-1] - t[0]) for s, c in runs]
    mass = state["trial"].human.total_mass
    lines.append(f"{'metabolic rate [W]':<20}{rate[0]:>12.1f}{rate[1]:>24.1f}{rate[2]:>24.1f}")
    lines.append(
        f"{'  per kg [W/kg]':<20}{rate[0] / mass:>12.2f}{rate[1] / mass:>24.2f}"
        f"{rate[2] / mass:>24.2f}"
    )
    lines.append(
        "  (the joint-work proxy of exo_pin.muscles: W⁺/0.25 + W⁻/(−1.20) of these joints' "
        "moments, over the trial; the muscle-based rates need static optimization per condition, "
        "not run here)"
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import sys
    import time

    from ..selfcheck import format_checks

    _check_args(args)
    root = Path(args.out)
    state: dict[str, Any] = {}
    if args.trc:
        state["trc"], state["grf"] = Path(args.trc), Path(args.grf)
    stages = [
        ("c3d", _stage_c3d), ("ik", _stage_ik), ("id", _stage_id), ("wearer", _stage_wearer)
    ]  # fmt: skip
    all_checks: list[tuple[str, Any]] = []
    times: dict[str, float] = {}
    for name, stage in stages:
        if name == "c3d" and not args.c3d:
            continue
        if name == "wearer" and args.resume and _done(root / name, ["wearer.sto"]):
            print(f"[{name}] kept (--resume): {root / name}", file=sys.stderr, flush=True)
            continue
        print(f"[{name}] {root / name}", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        checks = stage(args, root / name, state)
        times[name] = time.perf_counter() - t0
        if not checks and args.resume:
            print(f"[{name}] kept (--resume)", file=sys.stderr, flush=True)
        all_checks += [(name, c) for c in checks]
    print()
    if "study" in state:
        print(_table(state))
    else:
        print(f"(the wearer stage was kept from an earlier run: see {root / 'wearer'})")
    for name in dict.fromkeys(n for n, _ in all_checks):
        print(f"[{name}] " + format_checks(c for n, c in all_checks if n == name))
    print("stage times: " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()))
    return 0
