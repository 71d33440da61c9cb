"""``exo-pin gait``: read, map and fit gait files (the study's Fig. 11)."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..gait.fit_summary import GaitFitSummary

from ._gait_args import add_gait_reading, read_options
from ._outputs import add_output_options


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
    add_output_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import ChecksFailedError, ParameterError
    from ..gait.trial import default_gait_path
    from ..output_folder import OutputFolder

    files = [Path(f) for f in args.files] or [default_gait_path()]
    if len(files) > 1 and (args.grf or args.heel_strikes):
        raise ParameterError("--grf and --heel-strikes apply to a single FILE")
    options = read_options(args)
    if args.rmse_target_deg is not None and not 0 < args.rmse_target_deg <= 10:
        raise ParameterError(
            f"--rmse-target-deg {args.rmse_target_deg:g} is outside its plausible range "
            "(0, 10] deg"
        )
    if not 0 <= args.r2_min <= 1:
        raise ParameterError(f"--r2-min {args.r2_min:g} is outside its range 0–1")
    if args.order is not None and not 0 <= args.order <= 30:
        raise ParameterError(f"--order {args.order} is outside its range 0–30")
    if not 1 <= args.max_order <= 30:
        raise ParameterError(f"--max-order {args.max_order} is outside its range 1–30")
    if not 0 < args.threshold_n <= 2000:
        raise ParameterError(
            f"--threshold-n {args.threshold_n:g} N is outside its plausible range: above 0 and "
            "at most 2000 N (a foot contact of a walking adult)"
        )
    stems = _unique_stems(files)
    outputs = [f"{st}{suffix}" for st in stems for suffix in _SUFFIXES]
    with OutputFolder(args.out, "gait", force=args.force) as folder:
        folder.check_free(*outputs)
        fitted = [_one(p, st, args, options) for p, st in zip(files, stems, strict=True)]
        failed = [c for f in fitted for c in f.checks if not c.passed]
        if failed and not args.accept_failed_checks:
            raise ChecksFailedError([c.line().removeprefix("FAILED ") for c in failed])
        if failed:
            print(f"WARNING: {len(failed)} self-check(s) failed; writing anyway as asked")
        for f in fitted:
            f.write(folder)
    return 0


_SUFFIXES = ("_fourier.json", "_fourier.csv", "_fit.png")


def _unique_stems(files: list[Path]) -> list[str]:
    """Output stems, distinct even for inputs of the same name in different folders."""
    from ..errors import ParameterError

    stems = [f.stem for f in files]
    out = []
    for f in files:
        stem = f.stem
        if stems.count(stem) > 1:
            same = [g for g in files if g.stem == f.stem and g.suffix == f.suffix]
            if len(same) > 1:
                stem = f"{f.parent.name or 'here'}_{f.stem}"  # a/walk.mot, b/walk.mot
            elif f.suffix:
                stem = f"{f.stem}_{f.suffix[1:]}"  # walk.mot, walk.csv
        out.append(stem)
    if len(set(out)) != len(out):
        dup = sorted({s for s in out if out.count(s) > 1})
        raise ParameterError(
            f"these FILEs would write the same outputs ({', '.join(dup)}): give them distinct "
            "names or run them into separate --out folders"
        )
    return out


def _one(path: Path, stem: str, args: argparse.Namespace, options: dict[str, Any]) -> _Fitted:
    """Read, fit and check one FILE; print what was found (nothing is written yet)."""
    from ..gait import JOINT_LABELS, fit_gait, load_gait
    from ..gait.fit_summary import summarise_fit
    from ..gait.gait_input import GaitInput
    from ..selfcheck import format_checks
    from ._outputs import gait_checks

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
    checks = gait_checks(
        GaitInput(fit, tuple(trial.assumptions), cycle.describe(), trial, cycle),
        args.rmse_target_deg,
        args.r2_min,
    )
    print("  " + format_checks(checks).replace("\n", "\n  "), flush=True)
    return _Fitted(stem, trial, cycle, fit, summarise_fit(trial, cycle, fit, checks), checks)


@dataclass(frozen=True)
class _Fitted:
    stem: str
    trial: Any
    cycle: Any
    fit: Any
    summary: GaitFitSummary
    checks: list[Any]

    def write(self, folder: Any) -> None:
        import json

        from ..gait.plot import plot_fit

        text = json.dumps(self.summary.record(), indent=2, ensure_ascii=False) + "\n"
        json_path = folder.write_text(f"{self.stem}_fourier.json", text)
        csv_path = folder.write_text(f"{self.stem}_fourier.csv", self.fit.to_csv())
        png_path = folder.write_with(
            f"{self.stem}_fit.png",
            lambda tmp: plot_fit(self.trial, self.cycle, self.fit, tmp),
        )
        for written in (json_path, csv_path, png_path):
            print(f"  wrote {written}")
