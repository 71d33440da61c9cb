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


def _add_workspace(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="sweep the spring deformation workspace (Fig. 8)")
    p.add_argument("--step-deg", type=float, default=1.0, help="grid step [deg] (default 1)")
    p.add_argument("--params", default=None, help="parameter TOML (default: the committed leg)")
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=_run_workspace)


def _run_workspace(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    from .params import DEFAULT_PARAMS_PATH, load_params
    from .plots import plot_workspace
    from .workspace import spring_workspace

    params = load_params(args.params or DEFAULT_PARAMS_PATH)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = spring_workspace(params, args.step_deg)
    dt = time.perf_counter() - t0
    summary = result.summary()
    summary["params_file"] = str(args.params or DEFAULT_PARAMS_PATH)
    summary["sweep_time_s"] = dt
    json_path = out / "workspace.json"
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    png = plot_workspace(result, out / "workspace.png")
    print(
        f"spring deformation workspace, step {args.step_deg:g} deg, "
        f"{result.n_configurations:,} configurations in {dt:.2f} s"
    )
    print(
        f"  L_ref = {result.reference_length_m * 1000:.2f} mm; x = L_ref - L, positive = compressed"
    )
    print(
        f"  x_min = {result.x_min_m * 1000:8.2f} mm at (θ1, θ2, θ3, θ4) = {result.argmin_deg} deg"
    )
    print(
        f"  x_max = {result.x_max_m * 1000:8.2f} mm at (θ1, θ2, θ3, θ4) = {result.argmax_deg} deg"
    )
    print(f"  knee loop cannot close: {result.infeasible_fraction:.2%} of the grid")
    print(
        f"  CS outside its stroke:  {result.out_of_stroke_fraction:.2%} of the grid "
        f"(inside it x is in [{result.x_min_in_stroke_m * 1000:.2f}, "
        f"{result.x_max_in_stroke_m * 1000:.2f}] mm)"
    )
    print(f"wrote {json_path}")
    print(f"wrote {png}")
    return 0


def _add_gait(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "gait",
        help="read measured gait, find the cycle, fit the study's Fourier series (eq. 21)",
        description="For each FILE (.mot/.sto/.gcd/.csv; none: the default normative gait "
        "from gaitutils), print the columns, assumptions, cycle and fit quality, and write "
        "DIR/<stem>_fourier.json, DIR/<stem>_fourier.csv and DIR/<stem>_fit.png.",
    )
    p.add_argument("files", nargs="*", metavar="FILE", help="gait files (default: normal.gcd)")
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (results)")
    p.add_argument("--side", choices=("r", "l"), default="r", help="leg (default r)")
    p.add_argument("--grf", default=None, metavar="FILE", help="OpenSim ground-reaction .mot")
    p.add_argument(
        "--heel-strikes",
        nargs=2,
        type=float,
        default=None,
        metavar=("T0", "T1"),
        help="the cycle's two heel strikes [s]",
    )
    p.add_argument(
        "--stride-time",
        type=float,
        default=None,
        metavar="S",
        help="stride time of a normalised cycle [s] (default: the file's, else 1.1 s)",
    )
    p.add_argument("--order", type=int, default=None, metavar="N", help="one order for all")
    p.add_argument("--max-order", type=int, default=8, metavar="N", help="order cap (8)")
    p.add_argument(
        "--rmse-target-deg",
        type=float,
        default=0.5,
        metavar="DEG",
        help="a chosen order's RMSE must be below this (0.5)",
    )
    p.add_argument(
        "--r2-min",
        type=float,
        default=0.95,
        metavar="R2",
        help="a chosen order's R² must reach this (0.95; 0: RMSE rule alone)",
    )
    p.add_argument("--fit-omega", action="store_true", help="also fit w (default w = 2π/T)")
    p.add_argument(
        "--model",
        default="auto",
        choices=("auto", "gait10dof18musc", "gait2354", "gait2392", "rajagopal"),
        help="OpenSim model conventions of a .mot/.sto (default: detect)",
    )
    p.add_argument(
        "--threshold-n",
        type=float,
        default=20.0,
        metavar="N",
        help="GRF contact threshold [N] (20)",
    )
    p.add_argument(
        "--no-grf-search", action="store_true", help="do not look for a sibling *_grf.mot"
    )
    p.add_argument(
        "--columns",
        default=None,
        metavar="MAP",
        help="CSV columns, e.g. hip=HipFlex,knee=KneeFlex,ankle=AnkleDF[,pelvis=PelvisTilt]",
    )
    p.add_argument("--time-column", default="time", help="CSV time column (time)")
    p.add_argument(
        "--time-kind",
        choices=("auto", "seconds", "cycle"),
        default="auto",
        help="the time column: seconds, one cycle, or auto (0…1 or 0…100: a cycle)",
    )
    p.add_argument("--units", choices=("deg", "rad"), default="deg", help="CSV angle units")
    p.add_argument(
        "--flip", default="", metavar="LIST", help="CSV quantities to negate, e.g. knee,pelvis"
    )
    p.set_defaults(func=_run_gait)


def _run_gait(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from .errors import ParameterError
    from .gait import JOINT_LABELS, CsvLayout, fit_gait, load_gait
    from .gait.plot import plot_fit
    from .gait.trial import default_gait_path

    files = [Path(f) for f in args.files] or [default_gait_path()]
    if len(files) > 1 and (args.grf or args.heel_strikes):
        raise ParameterError("--grf and --heel-strikes apply to a single FILE")
    layout = None
    if args.columns:
        pairs = [item.split("=", 1) for item in args.columns.split(",") if item.strip()]
        if any(len(pair) != 2 for pair in pairs):
            raise ParameterError(
                f"--columns must be name=column pairs, however it is {args.columns!r}"
            )
        layout = CsvLayout(
            columns={k.strip(): v.strip() for k, v in pairs},
            time_column=args.time_column,
            units=args.units,
            flip=tuple(s.strip() for s in args.flip.split(",") if s.strip()),
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stems = [f.stem for f in files]
    for path in files:
        stem = path.stem if stems.count(path.stem) == 1 else f"{path.stem}_{path.suffix[1:]}"
        trial, cycle = load_gait(
            path,
            args.side,
            grf=args.grf,
            heel_strikes=args.heel_strikes,
            stride_time_s=args.stride_time,
            model=args.model,
            csv_layout=layout,
            time_is_cycle={"auto": None, "seconds": False, "cycle": True}[args.time_kind],
            grf_threshold_n=args.threshold_n,
            find_grf=not args.no_grf_search,
        )
        fit = fit_gait(
            trial,
            cycle,
            order=args.order,
            max_order=args.max_order,
            rmse_target_deg=args.rmse_target_deg,
            r2_min=args.r2_min,
            fit_omega=args.fit_omega,
        )
        print(f"gait: {trial.source} (side {trial.side})")
        print("  columns: " + ", ".join(f"{q} = {c}" for q, c in trial.columns.items()))
        print("  assumptions:")
        for text in trial.assumptions:
            print(f"    - {text}")
        print(f"  cycle: {cycle.describe()}")
        print(f"  fit (eq. 21) on {fit.n_samples} samples: {fit.criterion}")
        print(f"    {'joint':<10} {'order':>5} {'RMSE [deg]':>11} {'max [deg]':>10} {'R²':>9}")
        for j, label in enumerate(JOINT_LABELS):
            print(
                f"    {label:<10} {fit.orders[j]:>5} {fit.rmse_deg[j]:>11.3f} "
                f"{fit.max_error_deg[j]:>10.3f} {fit.r2[j]:>9.5f}"
            )
        record = fit.to_dict()
        record["columns"] = dict(trial.columns)
        record["assumptions"] = list(trial.assumptions)
        record["cycle"] = {
            "start_s": cycle.start_s,
            "end_s": cycle.end_s,
            "period_s": cycle.period_s,
            "method": cycle.method,
            "events_s": {k: list(v) for k, v in cycle.events_s.items()},
        }
        json_path = out / f"{stem}_fourier.json"
        csv_path = out / f"{stem}_fourier.csv"
        json_path.write_text(json.dumps(record, indent=2, ensure_ascii=False) + "\n")
        csv_path.write_text(fit.to_csv())
        png_path = plot_fit(trial, cycle, fit, out / f"{stem}_fit.png")
        for written in (json_path, csv_path, png_path):
            print(f"  wrote {written}")
    return 0


def _add_torques(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("torques", help="driving torques over a gait cycle (Figs. 12-13)")
    p.add_argument(
        "--gait",
        default=None,
        help="gait file (.mot/.sto/.gcd/.csv); default: "
        "the normative curves shipped with gaitutils",
    )
    p.add_argument("--side", default="r", choices=("r", "l"), help="which leg (default r)")
    p.add_argument(
        "--stiffness",
        type=_number_arg("N/mm"),
        default=None,
        help="CS stiffness [N/mm] (default: the parameter file's, 2 N/mm)",
    )
    p.add_argument(
        "--preload", type=_number_arg("N"), default=None, help="CS preload F0 [N] (default 0)"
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
    p.set_defaults(func=_run_torques)


def _number_arg(unit: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {unit}, got {text!r}") from None
        if value != value or value in (float("inf"), float("-inf")):
            raise argparse.ArgumentTypeError(f"expected a finite number in {unit}, got {text!r}")
        return value

    return parse


def _run_torques(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    import numpy as np

    from . import plots
    from .gait.plot import plot_fit
    from .kinematics import closed_form
    from .model import load_leg
    from .spring import SpringLaw
    from .torques import (
        CSV_COLUMNS,
        DEFAULT_SAMPLES,
        csv_table,
        format_summary,
        load_gait_input,
        run_torque_study,
    )

    t0 = time.perf_counter()
    out = Path(args.out)
    print(
        f"[1/4] reading and fitting the gait: {args.gait or 'default (gaitutils normal.gcd)'}",
        flush=True,
    )
    gait = load_gait_input(args.gait, side=args.side)
    mech = load_leg(args.params)
    params = mech.params
    assert params is not None
    k = params.k_N_per_mm if args.stiffness is None else args.stiffness
    f0 = params.F0_N if args.preload is None else args.preload
    spring = SpringLaw.from_user(
        k, f0, float(mech.spring_reference_length_m), compression_only=args.compression_only
    )
    n = DEFAULT_SAMPLES if args.samples is None else args.samples
    print(f"[2/4] closing the loops and solving the torques at {n} samples", flush=True)
    study = run_torque_study(
        gait, spring, n_samples=n, mech=mech, check_stroke=not args.no_stroke_check
    )
    out.mkdir(parents=True, exist_ok=True)
    print("[3/4] writing the table and the summary", flush=True)
    csv_path = out / "torques.csv"
    np.savetxt(
        csv_path,
        csv_table(study.result),
        delimiter=",",
        header=",".join(CSV_COLUMNS),
        comments="",
        fmt="%.15g",
    )
    summary = dict(study.summary)
    summary["gait"] = {
        "source": gait.source,
        "side": gait.trial.side,
        "cycle": gait.cycle.describe(),
        "assumptions": list(gait.trial.assumptions),
        "fourier_orders": list(gait.fit.orders),
        "fourier_rmse_deg": [float(v) for v in gait.fit.rmse_deg],
    }
    summary["parameters"] = {
        "params_file": str(mech.loops_path or ""),
        **{k_: getattr(params, k_) for k_ in params.names()},
    }
    summary["conventions"] = (
        "study frame: x forward, y down; torques positive in the direction "
        "of positive joint angle; pin forces: rear chain on front chain"
    )
    json_path = out / "summary.json"
    json_path.write_text(json.dumps(summary, indent=2) + "\n")
    print("[4/4] drawing the figures", flush=True)
    r = study.result
    pose = closed_form(r.trajectory.q_act, params, check=False)
    pngs = [
        plots.plot_torques(r, out / "torques.png"),
        plots.plot_spring(r, out / "spring.png"),
        plots.plot_angle_relations(
            pose, out / "angle_relations.png", title="α, β, β1 along the gait cycle"
        ),
        plot_fit(gait.trial, gait.cycle, gait.fit, out / "gait_fit.png"),
    ]
    print()
    print(format_summary(study))
    print()
    for path in (csv_path, json_path, *pngs):
        print(f"wrote {path}")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


def _add_export(sub: argparse._SubParsersAction) -> None:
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
    p.set_defaults(func=_run_export)


def _run_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .errors import ParameterError
    from .export import ExportError, write_mjcf
    from .model import load_leg, load_mechanism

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


def _add_view(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view",
        help="watch the leg walk in meshcat (loopback server), or write it as one HTML page",
        description="Play one gait cycle of the leg in meshcat, seen from the side, both loops "
        "closed, the CS coloured by its spring force (legend in the scene). Without --html: "
        "serve it on 127.0.0.1 only, print the URL and play until Ctrl-C. With --html FILE: "
        "write a self-contained page that plays offline (FILE#frame=I opens it paused at "
        "sample I); an existing FILE is kept unless --force.",
    )
    p.add_argument(
        "--gait",
        default=None,
        metavar="FILE",
        help="gait file (.mot/.sto/.gcd/.csv); default: the normative curves of gaitutils",
    )
    p.add_argument(
        "--stiffness",
        type=_number_arg("N/mm"),
        default=None,
        metavar="N_PER_MM",
        help="CS stiffness [N/mm] (default: the parameter file's, 2 N/mm)",
    )
    p.add_argument("--html", default=None, metavar="FILE", help="write this page, no server")
    p.add_argument("--samples", type=int, default=60, metavar="N", help="samples (default 60)")
    p.add_argument("--force", action="store_true", help="overwrite the --html FILE if it exists")
    p.add_argument(
        "--port", type=int, default=None, help="web port of the live viewer (default 7000+)"
    )
    p.set_defaults(func=_run_view)


def _view_trajectory(args: argparse.Namespace) -> tuple[object, object, object, object, str]:
    """THE MOTION THAT ``exo-pin view`` SHOWS: the one function to re-point at another pipeline.

    Returns:
        ``(mech, q, times_s, spring_force_N, source_label)``: the leg (``Mechanism``), its
        assembled configurations ``(N, nq)``, their times ``(N,)`` [s] over one cycle sampled
        uniformly on ``[0, T)``, the CS spring force ``(N,)`` [N] (> 0 compression) and a
        line saying where the motion came from. Today: the torque study's closed motion and
        spring force (``exo_pin.torques``); when that pipeline cannot be imported, the demo
        motion of :func:`exo_pin.view.leg_trajectory_demo` with ``F = F0 + k·(L_ref − L)``.
    """
    from pathlib import Path

    from .errors import ParameterError
    from .model import load_leg

    mech = load_leg()
    params = mech.params
    assert params is not None and mech.spring_joint is not None
    k = params.k_N_per_mm if args.stiffness is None else args.stiffness
    try:
        from .spring import SpringLaw
        from .torques import load_gait_input, run_torque_study
    except ImportError as exc:
        if args.gait:
            raise ParameterError(
                f"--gait needs the gait and torque pipeline, which cannot be imported ({exc})"
            ) from None
        from .view import leg_trajectory_demo

        q, times_s = leg_trajectory_demo(mech, args.samples)
        length_m = q[:, mech.idx_q(mech.spring_joint)]
        force = params.F0_N + 1000.0 * k * (float(mech.spring_reference_length_m) - length_m)
        return mech, q, times_s, force, f"demo motion (no gait pipeline: {exc})"
    gait = load_gait_input(args.gait)
    spring = SpringLaw.from_user(k, params.F0_N, float(mech.spring_reference_length_m))
    result = run_torque_study(gait, spring, n_samples=args.samples, mech=mech).result
    label = f"{Path(str(gait.source)).name} gait cycle (exo_pin.torques)"
    return mech, result.motion.q, result.trajectory.time_s, result.spring_force_N, label


def _run_view(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from .view import LegAnimation, OutputExistsError

    if args.html and Path(args.html).exists() and not args.force:
        raise OutputExistsError(Path(args.html))  # before the work, not after
    mech, q, times_s, force, label = _view_trajectory(args)
    t = np.asarray(times_s, dtype=float)
    step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    k = mech.params.k_N_per_mm if args.stiffness is None else args.stiffness
    anim = LegAnimation(
        mech,
        q,
        t,
        np.asarray(force, dtype=float),
        period_s=float(t[-1] - t[0]) + step,  # samples cover [0, T): sample 0 follows the last
        caption=f"{label}; k = {k:g} N/mm",
    )
    f = anim.spring_force_N
    assert f is not None
    print(f"motion: {label}, {anim.n_samples} samples over {anim.period_s:.3g} s")
    print(f"CS spring force (k = {k:g} N/mm): {f.min():+.1f} … {f.max():+.1f} N (+ = compression)")
    if args.html:
        path = anim.write_html(args.html, overwrite=args.force)
        size_mb = path.stat().st_size / 1e6
        print(f"wrote {path} ({size_mb:.1f} MB; plays offline; {path.name}#frame=I stops at I)")
        return 0
    anim.live(port=args.port)
    return 0


def _add_optimise(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "optimise", help="optimise the CS spring (stiffness, preload, pin) over a gait"
    )
    p.add_argument("--gait", default=None, help="gait file; default the gaitutils normal curves")
    p.add_argument("--side", default="r", choices=("r", "l"), help="which leg (default r)")
    p.add_argument(
        "--objective",
        default="rms",
        choices=("rms", "peak", "work"),
        help="rms: sqrt(mean Σ w_i τ_i²) [N·m] (default); peak: max |τ_i| [N·m]; "
        "work: the wearer's positive work per cycle [J]",
    )
    p.add_argument("--vary", default="k,F0", help="design variables among k,F0,a5 (default k,F0)")
    p.add_argument("--weights", default=None, help="joint weights w1,w2,w3,w4 (default 1,1,1,1)")
    p.add_argument("--compression-only", action="store_true", help="the spring cannot pull")
    p.add_argument("--k-bounds", default=None, help="stiffness bounds lo,hi [N/mm]")
    p.add_argument("--F0-bounds", default=None, help="preload bounds lo,hi [N]")
    p.add_argument("--a5-bounds", default=None, help="CS pin bounds lo,hi [mm]")
    p.add_argument("--force-max", type=_number_arg("N"), default=None, help="largest |F| [N]")
    p.add_argument("--samples", type=int, default=None, help="samples per cycle (default 100)")
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument(
        "--no-stroke-check", action="store_true", help="compute even where the CS leaves its stroke"
    )
    p.add_argument("--out", default="results", help="output folder (default results/)")
    p.set_defaults(func=_run_optimise)


def _pair(text: str | None, option: str, unit: str) -> tuple[float, float] | None:
    from .errors import ParameterError

    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise ParameterError(f"{option} takes two numbers lo,hi in {unit}, got {text!r}") from None
    if not lo <= hi:
        raise ParameterError(f"{option}: lo must not exceed hi, got {lo:g} > {hi:g} {unit}")
    return lo, hi


def _run_optimise(args: argparse.Namespace) -> int:
    import dataclasses
    import json
    import time
    from pathlib import Path

    import numpy as np

    from .design import DesignBounds
    from .errors import ParameterError
    from .model import load_leg
    from .optimise import objective_curve, parse_vary, run_spring_design
    from .plots import plot_objective_curve
    from .torques import DEFAULT_SAMPLES, load_gait_input

    t0 = time.perf_counter()
    vary = parse_vary(args.vary)
    weights = None
    if args.weights is not None:
        try:
            weights = np.array([float(v) for v in args.weights.split(",")])
        except ValueError:
            raise ParameterError(
                f"--weights takes 4 numbers w1,w2,w3,w4, got {args.weights!r}"
            ) from None
    print(
        f"[1/3] reading and fitting the gait: {args.gait or 'default (gaitutils normal.gcd)'}",
        flush=True,
    )
    gait = load_gait_input(args.gait, side=args.side)
    mech = load_leg(args.params)
    assert mech.params is not None
    bounds = DesignBounds.from_params(mech.params)
    kb = _pair(args.k_bounds, "--k-bounds", "N/mm")
    if kb:
        bounds = dataclasses.replace(bounds, k_min_N_per_m=kb[0] * 1000, k_max_N_per_m=kb[1] * 1000)
    fb = _pair(args.F0_bounds, "--F0-bounds", "N")
    if fb:
        bounds = dataclasses.replace(bounds, F0_min_N=fb[0], F0_max_N=fb[1])
    if args.force_max is not None:
        bounds = dataclasses.replace(bounds, F_max_N=args.force_max)
    ab = _pair(args.a5_bounds, "--a5-bounds", "mm")
    a5b = (ab[0] / 1000, ab[1] / 1000) if ab else None
    n = DEFAULT_SAMPLES if args.samples is None else args.samples
    print(
        f"[2/3] optimising {', '.join(vary)} for the {args.objective} objective at {n} samples"
        + (" (through the CasADi mirror: about a second)" if "a5" in vary else ""),
        flush=True,
    )
    study = run_spring_design(
        gait,
        objective=args.objective,
        vary=vary,
        compression_only=args.compression_only,
        n_samples=n,
        weights=weights,
        bounds=bounds,
        a5_bounds_m=a5b,
        mech=mech,
        check_stroke=not args.no_stroke_check,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print("[3/3] writing the record and the figure", flush=True)
    record = study.record()
    record["gait"] = {
        "source": gait.source,
        "side": gait.trial.side,
        "n_samples": n,
        "period_s": gait.fit.period_s,
    }
    record["bounds"] = {
        "k_N_per_mm": [bounds.k_min_N_per_m / 1000, bounds.k_max_N_per_m / 1000],
        "F0_N": [bounds.F0_min_N, bounds.F0_max_N],
        "F_max_N": bounds.F_max_N,
    }
    json_path = out / "optimise.json"
    json_path.write_text(json.dumps(record, indent=2) + "\n")
    ks, vals = objective_curve(study)
    png = plot_objective_curve(
        ks,
        vals,
        objective=study.objective,
        unit=study.unit,
        k_opt_N_per_mm=study.k_N_per_m / 1000,
        value_opt=study.objective_value,
        study_points={
            "study k = 2 N/mm (F0 = 0)": (2.0, study.objective_at_k2),
            "study optimum k = 5.7995 N/mm (F0 = 0)": (5.7995, study.objective_at_k5_7995),
        },
        F0_N=study.F0_N,
        path=out / "optimise.png",
    )
    u = study.unit
    print()
    print(f"objective: {study.objective} [{u}] over {gait.source} ({n} samples)")
    if not study.no_spring_helps:
        print("no spring lowers the objective on this gait: the optimum is k = 0 (no spring)")
    print(
        f"optimum:   k = {study.k_N_per_m / 1000:.4f} N/mm, F0 = {study.F0_N:.2f} N"
        + (
            f", a5 = {study.a5_m * 1000:.2f} mm"
            if "a5" in vary
            else f" (a5 = {study.a5_m * 1000:g} mm fixed)"
        )
        + ("" if "F0" in vary else " (F0 fixed)")
    )
    print(f"  objective at the optimum     {study.objective_value:10.4f} {u}")
    print(
        f"  at the study's k = 2 N/mm    {study.objective_at_k2:10.4f} {u} "
        f"({record['improvement_over_k2_pct']:+.2f}% better at the optimum)"
    )
    print(
        f"  at the study's k = 5.7995    {study.objective_at_k5_7995:10.4f} {u} "
        f"({record['improvement_over_k5_7995_pct']:+.2f}% better at the optimum)"
    )
    print(f"  with no spring               {study.objective_no_spring:10.4f} {u}")
    if study.mirror_objective_value is not None:
        print(
            f"  checked with Pinocchio on the rebuilt leg: {study.objective_value:.6f} "
            f"(CasADi mirror: {study.mirror_objective_value:.6f})"
        )
    print(
        "  RMS torque change against no spring: "
        + ", ".join(
            f"{j} {v:+.1f}%" if v is not None else f"{j} n/a"
            for j, v in study.per_joint_change_pct.items()
        )
    )
    print(
        f"  d objective / dk at the optimum: {study.d_objective_dk_per_N_per_mm:.4g} {u} per N/mm"
    )
    print(
        f"  active: {', '.join(study.active_constraints) or 'none (interior optimum)'}; "
        f"IPOPT: {study.solver_status} in {study.iterations} iterations"
    )
    print()
    print(f"wrote {json_path}")
    print(f"wrote {png}")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


_HINTS = {
    "StrokeError": "the gait stretches or compresses the CS beyond its stroke: move the CS pin "
    "(a5_mm in a copy of urdf/exo_leg.toml, passed with --params), or pass --no-stroke-check "
    "to compute anyway and see where it happens",
    "ClosureError": "the rear link cannot reach the knee for these angles: check the gait's "
    "angle conventions (exo-pin gait FILE shows the mapping) or the leg's lengths",
}


_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _add_urdf,
    _add_workspace,
    _add_gait,
    _add_torques,
    _add_export,
    _add_view,
    _add_optimise,
]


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
        log = getattr(exc, "log", "")
        if log:
            tail = "\n".join(log.strip().splitlines()[-15:])
            print(f"  solver log (last lines):\n{tail}", file=sys.stderr)
        hint = _HINTS.get(type(exc).__name__)
        if hint and args.command in ("torques", "optimise", "view"):
            print(f"  hint: {hint}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
