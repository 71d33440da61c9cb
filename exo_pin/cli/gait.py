"""``exo-pin gait``: read, map and fit gait files (the study's Fig. 11)."""

from __future__ import annotations

import argparse

from ._gait_args import add_gait_reading, read_options


def add(sub: argparse._SubParsersAction) -> None:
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
    add_gait_reading(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from ..errors import ParameterError
    from ..gait import JOINT_LABELS, fit_gait, load_gait
    from ..gait.plot import plot_fit
    from ..gait.trial import default_gait_path

    files = [Path(f) for f in args.files] or [default_gait_path()]
    if len(files) > 1 and (args.grf or args.heel_strikes):
        raise ParameterError("--grf and --heel-strikes apply to a single FILE")
    options = read_options(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stems = [f.stem for f in files]
    for path in files:
        stem = path.stem if stems.count(path.stem) == 1 else f"{path.stem}_{path.suffix[1:]}"
        trial, cycle = load_gait(path, args.side, **options)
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
