"""``exo-pin optimise``: spring design over a gait.

With ``--wearer SETUP.xml`` (:func:`run_wearer`) the CS spring is chosen for walking, on the
wearer: per load, compression-only unless ``--linear``, held to the cuffs' limits, compared with
a clutched spring, and with ``--objective activation|metabolic`` chosen by the muscles. What is
printed of either result is in :mod:`exo_pin.cli._optimise_lines`."""

from __future__ import annotations

import argparse
from typing import Any

from ._args import number_arg, pair
from ._clock import elapsed_s
from ._gait_args import add_gait_file, gait_input, print_gait
from ._optimise_lines import print_design, print_wearer
from ._outputs import add_output_options
from ._wearer_args import add_device_args


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "optimise", help="optimise the CS spring (stiffness, preload, pin) over a gait"
    )
    add_gait_file(p)
    p.add_argument(
        "--objective",
        default="rms",
        choices=("rms", "peak", "work", "activation", "metabolic"),
        help="rms: sqrt(mean Σ w_i τ_i²) [N·m] (default); peak: max |τ_i| [N·m]; "
        "work: the wearer's positive work per cycle [J]; with --wearer also activation: the "
        "muscles' Σ a² (static optimization, one exact QP), metabolic: Umberger 2010 [W/kg]",
    )
    p.add_argument("--vary", default="k,F0", help="design variables among k,F0,a5 (default k,F0)")
    p.add_argument("--weights", default=None, help="joint weights w1,w2,w3,w4 (default 1,1,1,1)")
    p.add_argument("--compression-only", action="store_true", help="the spring cannot pull")
    p.add_argument("--k-bounds", default=None, help="stiffness bounds lo,hi [N/mm]")
    p.add_argument("--F0-bounds", default=None, help="preload bounds lo,hi [N]")
    p.add_argument("--a5-bounds", default=None, help="CS pin bounds lo,hi [mm]")
    p.add_argument("--force-max", type=number_arg("N"), default=None, help="largest |F| [N]")
    p.add_argument("--samples", type=int, default=None, help="samples per cycle (default 100)")
    p.add_argument("--params", default=None, help="parameter TOML (default: urdf/exo_leg.toml)")
    p.add_argument(
        "--no-stroke-check", action="store_true", help="compute even where the CS leaves its stroke"
    )
    p.add_argument("--out", default="results", help="output folder (default results/)")
    add_output_options(p)
    w = p.add_argument_group("the spring for walking, on the wearer")
    w.add_argument(
        "--wearer",
        default=None,
        metavar="SETUP.xml",
        help="an OpenSim ID setup "
        "(model, motion, ground reactions): choose the spring on the wearer",
    )
    w.add_argument("--mount", default=None, help="mount TOML (default the shipped one)")
    add_device_args(w, "with --wearer: ")
    w.add_argument(
        "--load-kg",
        type=number_arg("kg"),
        default=None,
        help="carried load [kg] (default the mount's, 20 kg)",
    )
    w.add_argument(
        "--coordinates",
        default=None,
        help="wearer coordinates (default hip_flexion_r,hip_flexion_l,knee_angle_r,"
        "knee_angle_l; a prefix such as hip picks every match)",
    )
    w.add_argument(
        "--cuff-pressure-kpa",
        type=number_arg("kPa"),
        default=None,
        help="with --wearer: every cuff's pressure limit [kPa] (default: the device file's, "
        "17 kPa, the low end of pressure-pain thresholds)",
    )
    w.add_argument(
        "--no-cuff-limits",
        action="store_true",
        help="with --wearer: do not hold the cuffs' axial forces and pressures to their limits",
    )
    w.add_argument(
        "--clutch",
        default="auto",
        metavar="auto|off|ENGAGE:RELEASE",
        help="with --wearer: also the best clutched spring, engaged in a window of each leg's "
        "gait cycle (auto: the window searched; ENGAGE:RELEASE in %% from heel strike, e.g. 0:40)",
    )
    w.add_argument(
        "--linear",
        action="store_true",
        help="a spring that can pull (default on the wearer: compression-only)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    from ..design.study import parse_vary
    from ..errors import ParameterError
    from ..study.torques import MIN_SAMPLES
    from ._outputs import in_range, output_folder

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
        if weights.size != 4 or not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ParameterError(
                f"--weights takes 4 finite numbers ≥ 0 (w1,w2,w3,w4), got {args.weights!r}"
            )
        if not np.any(weights > 0):
            raise ParameterError(f"--weights must not all be 0, got {args.weights!r}")
    if args.a5_bounds is not None and "a5" not in vary:
        raise ParameterError(
            f"--a5-bounds {args.a5_bounds} is given but a5 is not varied: add a5 to --vary "
            "(e.g. --vary k,F0,a5) or drop --a5-bounds"
        )
    in_range(args.force_max, "--force-max", 1.0, 50_000.0, "N")
    if args.samples is not None:
        in_range(args.samples, "--samples", MIN_SAMPLES, 100_000, "samples per cycle")
    if args.wearer is None and args.objective in ("activation", "metabolic"):
        from ..errors import ParameterError

        raise ParameterError(
            f"--objective {args.objective} judges the spring by the wearer's muscles: it needs "
            "--wearer SETUP.xml (an ID setup whose model has muscles)"
        )
    _refuse_other_mode(args)
    if args.wearer is not None:
        return run_wearer(args, vary)
    with output_folder(args, args.out) as folder:
        folder.check_free("optimise.json", "optimise.png")
        return _design(args, folder, vary, weights, t0)


def mirror_estimate(n: int) -> str:
    """The time the a5 design through the CasADi mirror takes at ``n`` samples, in words.

    Measured on two shared cores (the a5 design, rms): 1.9 s at 100 samples, 21 s at 1000,
    76 s at 3000 (the mapped mirror's expansion grows faster than linearly).
    """
    seconds = 0.019 * n + 2.2e-6 * n * n
    shown = f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"
    return f"roughly {shown}, more on a busy machine; Ctrl-C stops it"


def _refuse_other_mode(args: argparse.Namespace) -> None:
    """The flags of the mode not chosen (the gait's, or the wearer's) refused by name."""
    from ._modes import GAIT_READING, refuse_other_mode

    if args.wearer is not None:
        gait = ("gait", "side", *GAIT_READING, "weights", "compression_only", "samples")
        refuse_other_mode(
            args, gait, "--wearer SETUP.xml", "the motion and its frames come from the ID setup; "
            "the spring is compression-only unless --linear",
        )  # fmt: skip
        return
    wearer = ["mount", "device", "masses", "no_fit", "load_kg", "coordinates"]
    wearer += ["cuff_pressure_kpa", "no_cuff_limits", "clutch", "linear"]
    refuse_other_mode(args, wearer, "on a gait", "used only with --wearer SETUP.xml")


def _design(
    args: argparse.Namespace, folder: Any, vary: tuple[str, ...], weights: Any, t0: float
) -> int:
    import json

    from ..design.fixed_geometry import DesignBounds
    from ..design.study import objective_curve, run_spring_design
    from ..design.summary import summarise_design
    from ..mechanism.leg import load_leg
    from ..report.plots import ObjectiveCurve, plot_objective_curve
    from ..study.torques import DEFAULT_SAMPLES
    from ._outputs import enforce_checks

    print(
        f"[1/3] reading and fitting the gait: {args.gait or 'default (gaitutils normal.gcd)'}",
        flush=True,
    )
    gait = gait_input(args)
    print_gait(gait)
    mech = load_leg(args.params)
    bounds = DesignBounds.from_flags(
        DesignBounds.from_params(mech.params),
        k_N_per_mm=pair(args.k_bounds, "--k-bounds", "N/mm"),
        F0_N=pair(args.F0_bounds, "--F0-bounds", "N"),
        F_max_N=args.force_max,
    )
    ab = pair(args.a5_bounds, "--a5-bounds", "mm")
    a5b = (ab[0] / 1000, ab[1] / 1000) if ab else None
    n = DEFAULT_SAMPLES if args.samples is None else args.samples
    print(
        f"[2/3] optimising {', '.join(vary)} for the {args.objective} objective at {n} samples"
        + (f" (through the CasADi mirror: {mirror_estimate(n)})" if "a5" in vary else ""),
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
    summary = summarise_design(gait, study, bounds, n)
    enforce_checks(summary.self_checks, args)
    print("[3/3] writing the record and the figure", flush=True)
    record = summary.record()
    json_path = folder.write_text("optimise.json", json.dumps(record, indent=2) + "\n")
    ks, vals = objective_curve(study)
    curve = ObjectiveCurve(
        ks,
        vals,
        objective=study.objective,
        unit=study.unit,
        k_opt_N_per_mm=study.k_N_per_m / 1000,
        value_opt=study.objective_value,
        study_points={
            f"study k = {study.nominal_k_N_per_mm:g} N/mm (F0 = 0)": (
                study.nominal_k_N_per_mm,
                study.objective_at_nominal_k,
            ),
            f"study optimum k = {study.study_k_N_per_mm:g} N/mm (F0 = 0)": (
                study.study_k_N_per_mm,
                study.objective_at_study_k,
            ),
        },
        F0_N=study.F0_N,
    )
    png = folder.write_with("optimise.png", lambda tmp: plot_objective_curve(curve, tmp))
    print_design(study, gait.source, n, vary)
    print()
    print(f"wrote {json_path}")
    print(f"wrote {png}")
    print(f"done in {elapsed_s():.1f} s")
    return 0


def run_wearer(args: argparse.Namespace, vary: tuple[str, ...]) -> int:
    """Run the wearer's spring design and write ``DIR/optimise.json``."""
    from ._outputs import output_folder

    with output_folder(args, args.out) as folder:
        folder.check_free("optimise.json")  # before the work
        return _run_wearer(args, vary, folder)


def _run_wearer(args: argparse.Namespace, vary: tuple[str, ...], folder: Any) -> int:
    import json

    from ..design.fixed_geometry import DesignBounds
    from ..wearer.clutch import parse_window
    from ..wearer.spring_choice import optimise_for_wearer, wearer_bounds
    from ..wearer.spring_compare import compare_springs
    from ..wearer.spring_design import select_coordinates
    from ..wearer.spring_summary import WearerSpringSummary, optimum_checks
    from ..wearer.study import ASSUMPTIONS
    from ..wearer.trial import load_trial
    from ._outputs import enforce_checks
    from ._wearer_args import device_options, fit_device

    opts = device_options(args)  # the options first: refused before any file is read
    mount, params, load = opts.mount, opts.params, opts.load_kg
    clutch_arg = str(getattr(args, "clutch", "auto") or "auto")
    window = None if clutch_arg in ("auto", "off") else parse_window(clutch_arg)
    print(f"[1/3] reading the trial and running the ID tool's steps: {args.wearer}", flush=True)
    tr = load_trial(args.wearer)
    params, fit = fit_device(opts, tr, lambda msg: print(msg, flush=True))
    # the design's real limits, not a preload box: the stiffness range, the CS force rating
    # (F0 < 0 with a compression-only spring is a gap before it engages)
    bounds = DesignBounds.from_flags(
        wearer_bounds(params),
        k_N_per_mm=pair(args.k_bounds, "--k-bounds", "N/mm"),
        F0_N=pair(args.F0_bounds, "--F0-bounds", "N"),
        F_max_N=args.force_max,
    )
    a5b = pair(args.a5_bounds, "--a5-bounds", "mm")
    names = tuple(c.name for c in tr.human.coordinates)
    wanted = None
    if args.coordinates:
        wanted = tuple(c.strip() for c in args.coordinates.split(",") if c.strip())
    cols = select_coordinates(names, wanted)
    compression_only = not args.linear
    by_muscles = args.objective in ("activation", "metabolic")
    objective = "rms" if by_muscles else args.objective  # the moments objective beside them
    wmus = None
    if by_muscles:
        from ..wearer.muscle_report import read_wearer_muscles

        wmus = read_wearer_muscles(tr.human.path, tr.human)
        if wmus is None:
            from ..errors import ParameterError

            raise ParameterError(
                f"--objective {args.objective}: the model {tr.human.path} has no muscles to "
                "judge the spring by; use a model with muscles, or --objective rms|peak|work"
            )
    print("assumption: " + ASSUMPTIONS[0], flush=True)
    results = []
    for i, m in enumerate(dict.fromkeys((load, 0.0))):
        print(
            f"[2/3] optimising {', '.join(vary)} for the {objective} objective "
            f"({'with the ' + format(m, 'g') + ' kg load' if m else 'without load'})",
            flush=True,
        )
        results.append(
            optimise_for_wearer(
                tr, mount, params, load_kg=m, objective=objective, columns=cols, vary=vary,
                bounds=bounds, compression_only=compression_only,
                stroke_check=not args.no_stroke_check, a5_bounds_mm=a5b,
                progress=lambda msg: print(f"      {msg}", flush=True),
                parts=opts.parts, section=opts.section,
                cuff_limits=not args.no_cuff_limits, pressure_limit_kPa=args.cuff_pressure_kpa,
            )
        )  # fmt: skip
        _ = i
    comparisons = [
        compare_springs(
            o.problem, objective, o.k_N_per_m, o.F0_N, o.unit, o.load_kg,
            time_s=tr.time_s, events=tr.id_result.events, window=window,
            clutch=clutch_arg != "off",
        )
        for o in results
    ]  # fmt: skip
    main = results[0]
    checks = [c for o in results for c in optimum_checks(o, bounds)]
    cmp = None
    if wmus is not None:
        from ..wearer.spring_muscle_compare import compare_objectives, muscle_problem

        print(f"[2/3] the spring chosen by the muscles ({main.load_kg:g} kg)", flush=True)
        mp = muscle_problem(
            main.problem, wmus, tr, mount, params, load_kg=main.load_kg, parts=opts.parts,
            section=opts.section,
        )  # fmt: skip
        cmp = compare_objectives(
            mp, objective, (main.k_N_per_m, main.F0_N), main.problem,
            args.objective == "metabolic", lambda msg: print(f"      {msg}", flush=True),
        )  # fmt: skip
        checks += cmp.checks
    summary = WearerSpringSummary(
        optima=tuple(results), comparisons=tuple(comparisons), vary=vary,
        setup=str(args.wearer), motion=tr.source, frames=len(tr.time_s),
        compression_only=compression_only, bounds=bounds, assumptions=tuple(ASSUMPTIONS),
        device_file=opts.parts.path, masses="study" if opts.parts.study else "parts",
        cs_fit=fit, muscles=cmp, chosen_by=args.objective, self_checks=tuple(checks),
    )  # fmt: skip
    print_wearer(tr.source, results, comparisons, cmp)
    enforce_checks(summary.self_checks, args)
    print("[3/3] writing the record", flush=True)
    path = folder.write_text("optimise.json", json.dumps(summary.record(), indent=2) + "\n")
    print(f"wrote {path}")
    print(f"done in {elapsed_s():.1f} s")
    return 0
