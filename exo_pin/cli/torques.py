"""``exo-pin torques``: the driving torques over a gait cycle (Figs. 12–13)."""

from __future__ import annotations

import argparse

from ._args import number_arg


def add(sub: argparse._SubParsersAction) -> None:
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
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import time
    from pathlib import Path

    import numpy as np

    from ..dynamics.spring import SpringLaw
    from ..gait.plot import plot_fit
    from ..mechanism.kinematics import closed_form
    from ..mechanism.leg import load_leg
    from ..report import plots
    from ..study.torques import (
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
