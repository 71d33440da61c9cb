"""The typed records: what a command writes is its library summary's ``record()``, key for key.

For ``exo-pin id``, ``exo-pin wearer`` (its cuffs and muscle level included), ``exo-pin
optimise`` (on a gait and ``--wearer``), ``exo-pin links`` (on a gait and ``--wearer``),
``exo-pin sweep`` (on gaits and ``--wearer``), ``exo-pin so``, ``exo-pin gait``, ``exo-pin
workspace`` and ``exo-pin pipeline``'s wearer stage, the same run through the library gives the
same ``summary.json`` / ``optimise.json`` / ``links.json`` / ``best.json`` /
``*_fourier.json`` / ``workspace.json`` (the CLI only parses, calls the library and prints).
Every value is compared exactly: the same inputs, through the same functions, give the same
numbers (the wall times aside). Every record is plain JSON: it reads back equal to itself (no
tuples, no NumPy scalars, string keys).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from exo_pin.cli import main

from .conftest import SHARED

SETUP = SHARED / "data" / "opensim" / "Gait10dof18musc" / "ID" / "walk_Setup_ID.xml"


def _needs_setup() -> None:
    if not SETUP.exists():
        pytest.skip(f"shared OpenSim data not found at {SETUP} (../shared beside the project)")


def _as_json(record: dict[str, Any]) -> Any:
    """The record as ``json`` reads it back (tuples as lists, keys as strings)."""
    return json.loads(json.dumps(record))


def _plain(value: Any, where: str = "record") -> None:
    """``value`` is made of what ``json`` writes and reads back as it is."""
    if isinstance(value, dict):
        for k, v in value.items():
            assert isinstance(k, str), f"{where}: key {k!r} is not a string"
            _plain(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _plain(v, f"{where}[{i}]")
    else:
        assert value is None or type(value) in (str, int, float, bool), f"{where}: {value!r}"


def _same(library: dict[str, Any], written: Path) -> None:
    _plain(library)
    text = json.dumps(library)
    assert json.dumps(json.loads(text)) == text  # the record round-trips JSON (NaN included)
    got = json.loads(written.read_text())
    lib = _as_json(library)
    assert list(lib) == list(got)  # the same keys, in the same order
    for key in lib:
        assert json.dumps(lib[key]) == json.dumps(got[key]), key  # NaN-safe equality


@pytest.fixture(scope="module")
def trial():
    _needs_setup()
    from exo_pin.wearer.trial import load_trial

    return load_trial(SETUP)


def test_the_id_summary_is_the_library_record(tmp_path, capsys) -> None:
    _needs_setup()
    from exo_pin.human.id_report import id_checks
    from exo_pin.human.id_setup import read_setup
    from exo_pin.human.id_summary import IdSummary, summarise_id
    from exo_pin.human.id_tool import run_inverse_dynamics
    from exo_pin.human.osim import load_osim

    assert main(["id", "--setup", str(SETUP), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    setup = read_setup(str(SETUP))
    result = run_inverse_dynamics(setup, load_osim(setup.model_file, ("Muscles",)))
    summary = summarise_id(result, id_checks(result))
    assert isinstance(summary, IdSummary)
    _same(summary.record(), tmp_path / "summary.json")
    knee = summary.coordinates["knee_angle_r"]  # typed: per kg is the peak over the mass
    assert knee.peak_per_kg * summary.mass_kg == pytest.approx(knee.peak, rel=1e-12)


def test_the_wearer_summary_is_the_library_record(tmp_path, capsys, trial) -> None:
    from exo_pin.dynamics.spring import SpringLaw
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.wearer.fit import fit_to_trial
    from exo_pin.wearer.mount import load_mount
    from exo_pin.wearer.parts import DeviceParts
    from exo_pin.wearer.study import run_wearer_study
    from exo_pin.wearer.summary import WearerSummary, summarise_wearer

    out = tmp_path / "w"
    assert main(["wearer", "--setup", str(SETUP), "--no-muscles", "--out", str(out)]) == 0
    capsys.readouterr()
    from exo_pin.links.sections import load_section
    from exo_pin.wearer.device_file import load_device

    params0, mount = load_params(), load_mount()
    parts: DeviceParts = load_device(None, params0)
    section = load_section(DEFAULT_PARAMS_PATH)
    fit = fit_to_trial(
        trial.human, mount, params0, trial.time_s, trial.q, trial.v, trial.a,
        parts=parts, section=section, source=trial.source,
    )  # fmt: skip
    spring = SpringLaw.from_user(params0.k_N_per_mm, params0.F0_N, compression_only=False)
    study = run_wearer_study(
        trial,
        mount,
        fit.params,
        spring=spring,
        load_kg=mount.load_kg,
        parts=parts,
        section=section,
    )
    from exo_pin.human.id_setup import read_setup

    summary = summarise_wearer(
        study, trial, read_setup(SETUP), params_file=str(DEFAULT_PARAMS_PATH),
        mount_file=mount.path, parts=parts, fit=fit,
    )  # fmt: skip
    assert isinstance(summary, WearerSummary)
    _same(summary.record(), out / "summary.json")
    # typed: the checks the self-checks are made of, and every leg's CS range inside its stroke
    assert summary.checks.loop_residual_m < 1e-9
    assert set(summary.checks.spring_energy) == {f"{s}{t}" for s in "rl" for t in ("", "_load")}
    for leg in summary.legs.values():
        assert leg.L_range_mm[0] <= leg.L_ref_mm <= leg.L_range_mm[1]


def test_the_gait_design_record_is_the_library_record(tmp_path, capsys) -> None:
    from exo_pin.design.fixed_geometry import DesignBounds
    from exo_pin.design.study import run_spring_design
    from exo_pin.design.summary import SpringDesignSummary, summarise_design
    from exo_pin.gait import load_gait_input
    from exo_pin.mechanism.leg import load_leg

    argv = ["optimise", "--samples", "48", "--k-bounds", "0,12", "--force-max", "900"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    gait, mech = load_gait_input(None), load_leg()
    bounds = DesignBounds.from_flags(
        DesignBounds.from_params(mech.params), k_N_per_mm=(0.0, 12.0), F_max_N=900.0
    )
    assert (bounds.k_max_N_per_m, bounds.F_max_N) == (12_000.0, 900.0)
    assert (bounds.F0_min_N, bounds.F0_max_N) == (mech.params.F0_min_N, mech.params.F0_max_N)
    study = run_spring_design(gait, n_samples=48, bounds=bounds, mech=mech)
    summary = summarise_design(gait, study, bounds, 48)
    assert isinstance(summary, SpringDesignSummary)
    _same(summary.record(), tmp_path / "optimise.json")
    assert all(c.passed for c in summary.self_checks)


def test_the_wearer_design_record_is_the_library_record(tmp_path, capsys, trial) -> None:
    from exo_pin.design.fixed_geometry import DesignBounds
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.wearer.fit import fit_to_trial
    from exo_pin.wearer.mount import load_mount
    from exo_pin.wearer.spring_choice import optimise_for_wearer, wearer_bounds
    from exo_pin.wearer.spring_compare import compare_springs
    from exo_pin.wearer.spring_design import select_coordinates
    from exo_pin.wearer.spring_summary import WearerSpringSummary, optimum_checks
    from exo_pin.wearer.study import ASSUMPTIONS

    argv = ["optimise", "--wearer", str(SETUP), "--clutch", "off", "--load-kg", "10"]
    assert main([*argv, "--F0-bounds=-100,100", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    from exo_pin.links.sections import load_section
    from exo_pin.wearer.device_file import load_device

    params0, mount = load_params(), load_mount()  # the load is passed to each design
    parts = load_device(None, params0)
    section = load_section(DEFAULT_PARAMS_PATH)
    fit = fit_to_trial(
        trial.human, mount, params0, trial.time_s, trial.q, trial.v, trial.a,
        parts=parts, section=section, source=trial.source,
    )  # fmt: skip
    bounds = DesignBounds.from_flags(wearer_bounds(fit.params), F0_N=(-100.0, 100.0))
    cols = select_coordinates(tuple(c.name for c in trial.human.coordinates), None)
    optima = tuple(
        optimise_for_wearer(
            trial, mount, fit.params, load_kg=m, columns=cols, bounds=bounds, parts=parts,
            section=section,
        )
        for m in (10.0, 0.0)
    )  # fmt: skip
    comparisons = tuple(
        compare_springs(
            o.problem, "rms", o.k_N_per_m, o.F0_N, o.unit, o.load_kg, time_s=trial.time_s,
            events=trial.id_result.events, window=None, clutch=False,
        )
        for o in optima
    )  # fmt: skip
    summary = WearerSpringSummary(
        optima=optima, comparisons=comparisons, vary=("k", "F0"), setup=str(SETUP),
        motion=trial.source, frames=len(trial.time_s), compression_only=True, bounds=bounds,
        assumptions=ASSUMPTIONS, device_file=parts.path, masses="parts", cs_fit=fit,
        muscles=None, chosen_by="rms",
        self_checks=tuple(c for o in optima for c in optimum_checks(o, bounds)),
    )  # fmt: skip
    _same(summary.record(), tmp_path / "optimise.json")
    assert summary.main.load_kg == 10.0 and summary.record()["without_load"]["load_kg"] == 0.0


def test_the_links_record_is_the_library_record(tmp_path, capsys) -> None:
    from exo_pin.dynamics.spring import SpringLaw
    from exo_pin.gait import load_gait_input
    from exo_pin.links.sections import load_section
    from exo_pin.links.study import run_links_study
    from exo_pin.links.summary import LinksSummary
    from exo_pin.mechanism.leg import load_leg
    from exo_pin.study.torques import run_torque_study

    argv = ["links", "--samples", "40", "--stiffness", "4", "--compression-only"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    mech = load_leg()
    spring = SpringLaw.from_user(
        4.0, mech.params.F0_N, mech.reference_length_m, compression_only=True
    )
    torques = run_torque_study(load_gait_input(None), spring, n_samples=40, mech=mech)
    summary = run_links_study(torques, load_section()).summary
    assert isinstance(summary, LinksSummary)
    _same(summary.record(), tmp_path / "links.json")
    # typed: the rigid loads balance at every link's far pin, and the CS members overlap
    assert all(c.passed for c in summary.self_checks) and len(summary.self_checks) == 9
    for name, link in summary.links.items():
        assert link.strength.check_end_force_mismatch_N < 1e-6, name
        pinned = name in ("l4", "l5")
        assert (link.flexible is not None) is pinned
        assert (link.min_slide_overlap_m is not None) is not pinned
    assert summary.spring.compression_only and summary.n_samples == 40


def test_the_wearer_links_record_is_the_library_record(tmp_path, capsys, trial) -> None:
    from exo_pin.dynamics.spring import SpringLaw
    from exo_pin.links.sections import load_section
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.selfcheck import loop_residual_check
    from exo_pin.wearer.device import build_wearer
    from exo_pin.wearer.device_file import load_device
    from exo_pin.wearer.fit import fit_to_trial
    from exo_pin.wearer.links import (
        links_run,
        run_wearer_links,
        stride_period,
        summarise_wearer_links,
    )
    from exo_pin.wearer.links_summary import WearerLinksSummary
    from exo_pin.wearer.mount import load_mount
    from exo_pin.wearer.study import leg_laws, run_condition

    argv = ["links", "--wearer", str(SETUP), "--side", "r", "--load-kg", "10"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    params, mount = load_params(), load_mount().only("r")
    parts, section = load_device(None, params), load_section(DEFAULT_PARAMS_PATH)
    spring = SpringLaw.from_user(params.k_N_per_mm, params.F0_N, compression_only=False)
    fit = fit_to_trial(
        trial.human, mount, params, trial.time_s, trial.q, trial.v, trial.a,
        parts=parts, section=section, source=trial.source,
    )  # fmt: skip
    wm = build_wearer(trial.human, mount, fit.params, load_kg=10.0, parts=parts, section=section)
    cond = run_condition(
        "exo_load", wm, trial.time_s, trial.q, trial.v, trial.a, trial.loads,
        leg_laws(spring, wm), source=trial.source, stroke_check=True,
    )  # fmt: skip
    study = run_wearer_links(
        wm, cond.motion, cond.moments, section, "r", stride_period_s=stride_period(trial, "r")
    )
    run = links_run(
        str(SETUP), trial, wm, cond, mount_file=mount.path, device_file=parts.path, fit=fit
    )
    residual = loop_residual_check(cond.motion.residual_m, len(trial.time_s))
    summary = summarise_wearer_links(study, run, spring, [residual])
    assert isinstance(summary, WearerLinksSummary)
    _same(summary.record(), tmp_path / "r" / "links.json")
    assert not (tmp_path / "l").exists()
    # typed: a full stride between two heel strikes, the first modes far above its fundamental
    assert summary.stride_from_heel_strikes and 0.8 < summary.stride_period_s < 1.6
    for name in ("l4", "l5"):
        flexible = summary.links[name].flexible
        assert flexible is not None and flexible.first_mode_over_fundamental is not None
        assert flexible.first_mode_over_fundamental > 100
    assert summary.run.load_kg == 10.0 and summary.run.condition == "exo_load"


def test_the_pipeline_wearer_record_is_the_library_record(tmp_path, capsys, trial) -> None:
    from exo_pin.cli import build_parser, pipeline
    from exo_pin.dynamics.spring import SpringLaw
    from exo_pin.links.sections import load_section
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.wearer.device_file import load_device
    from exo_pin.wearer.fit import fit_to_trial
    from exo_pin.wearer.mount import load_mount
    from exo_pin.wearer.pipeline_summary import PipelineWearerSummary, summarise_pipeline_wearer
    from exo_pin.wearer.spring_choice import optimise_for_wearer
    from exo_pin.wearer.spring_design import select_coordinates
    from exo_pin.wearer.study import run_wearer_study

    model = str(SHARED / "data" / "opensim" / "Gait10dof18musc" / "subject01.osim")
    args = build_parser().parse_args(
        ["pipeline", "--trc", "t.trc", "--grf", "g.mot", "--model", model, "--load-kg", "10"]
    )
    state = {"trial": trial}
    checks = pipeline._stage_wearer(args, tmp_path, state)  # the command's wearer stage
    capsys.readouterr()
    params, mount = load_params(), load_mount()
    parts, section = load_device(None, params), load_section(DEFAULT_PARAMS_PATH)
    fit = fit_to_trial(
        trial.human, mount, params, trial.time_s, trial.q, trial.v, trial.a,
        parts=parts, section=section, source=trial.source,
    )  # fmt: skip
    spring = SpringLaw.from_user(params.k_N_per_mm, params.F0_N, compression_only=False)
    common = {"load_kg": 10.0, "stroke_check": True, "parts": parts, "section": section}
    study = run_wearer_study(trial, mount, fit.params, spring=spring, **common)
    cols = select_coordinates(tuple(c.name for c in trial.human.coordinates), None)
    best = optimise_for_wearer(
        trial, mount, fit.params, columns=cols, compression_only=False, **common
    )
    best_spring = SpringLaw(best.k_N_per_m, best.F0_N, compression_only=False)
    best_study = run_wearer_study(trial, mount, fit.params, spring=best_spring, **common)
    summary = summarise_pipeline_wearer(study, best_study, trial, fit)
    assert isinstance(summary, PipelineWearerSummary)
    _same(summary.record(), tmp_path / "summary.json")
    assert [c.to_dict() for c in checks] == [c.to_dict() for c in summary.self_checks]
    # typed: the best spring is optimise --wearer's optimum; the device's mass is its parts'
    assert (summary.best_spring.k_N_per_m, summary.best_spring.F0_N) == (best.k_N_per_m, best.F0_N)
    assert summary.device_mass_kg == pytest.approx(sum(r.mass_kg for r in summary.mass_budget))


def _best_is_best(best) -> None:  # type: ignore[no-untyped-def]
    """The best by the mean has the least mean, the best by the worst case the least worst."""
    by_mean, by_worst = best.best_by_mean, best.best_by_worst
    assert by_mean is not None and by_worst is not None
    assert by_mean.objective_mean_Nm <= by_worst.objective_mean_Nm
    assert by_worst.objective_worst_Nm <= by_mean.objective_worst_Nm
    assert by_mean.objective_mean_Nm <= by_mean.objective_worst_Nm


def test_the_sweep_record_is_the_library_record(tmp_path, capsys) -> None:
    from exo_pin.gait.trial import default_gait_path
    from exo_pin.mechanism.params import load_params
    from exo_pin.sweep.best import BestDesigns
    from exo_pin.sweep.gaits import load_sweep_gaits
    from exo_pin.sweep.options import SweepOptions
    from exo_pin.sweep.run import run_sweep
    from exo_pin.sweep.space import grid_space

    gait, grid = str(default_gait_path()), "a5_mm=40:90:3"
    argv = ["sweep", "--grid", grid, "--gaits", gait, "--samples", "40", "--serial"]
    assert main([*argv, "--no-progress", "--out", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    res = run_sweep(
        grid_space(grid), load_params(), load_sweep_gaits([gait], 40), tmp_path / "lib",
        SweepOptions(serial=True, progress=False),
    )  # fmt: skip
    assert isinstance(res.best, BestDesigns) and res.best.wearer is None
    _same(res.best.record(), tmp_path / "cli" / "best.json")
    _best_is_best(res.best)
    assert res.best.n_designs == 3 and res.best.baseline is not None


def test_the_wearer_sweep_record_is_the_library_record(tmp_path, capsys, trial) -> None:
    from exo_pin.links.sections import load_section
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.sweep.options import SweepOptions
    from exo_pin.sweep.space import grid_space
    from exo_pin.sweep.wearer_eval import WearerSetting, run_wearer_sweep, sweep_trial
    from exo_pin.wearer.device_file import load_device
    from exo_pin.wearer.mount import load_mount

    grid = "a5_mm=35:45:2"
    argv = ["sweep", "--wearer", str(SETUP), "--grid", grid, "--load-kg", "20", "--serial"]
    assert main([*argv, "--no-progress", "--out", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    params = load_params()
    setting = WearerSetting(
        params, load_mount(), (20.0,), parts=load_device(None, params),
        section=load_section(DEFAULT_PARAMS_PATH), objective="rms",
    )  # fmt: skip
    res = run_wearer_sweep(
        grid_space(grid), setting, [sweep_trial(trial)], tmp_path / "lib",
        SweepOptions(serial=True, progress=False),
    )  # fmt: skip
    _same(res.best.record(), tmp_path / "cli" / "best.json")
    assert res.best.wearer is not None and res.best.wearer.loads_kg == (20.0,)
    assert res.best.muscles is None
    _best_is_best(res.best)


def test_the_wearer_summary_with_muscles_is_the_library_record(tmp_path, capsys, trial) -> None:
    from exo_pin.dynamics.spring import SpringLaw
    from exo_pin.human.id_setup import read_setup
    from exo_pin.links.sections import load_section
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.wearer.device_file import load_device
    from exo_pin.wearer.mount import load_mount
    from exo_pin.wearer.muscle_report import read_wearer_muscles
    from exo_pin.wearer.study import run_wearer_study
    from exo_pin.wearer.summary import summarise_wearer

    argv = ["wearer", "--setup", str(SETUP), "--no-fit", "--end-stops", "--side", "r"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    params, mount = load_params(), load_mount().only("r")
    parts, section = load_device(None, params), load_section(DEFAULT_PARAMS_PATH)
    spring = SpringLaw.from_user(params.k_N_per_mm, params.F0_N, compression_only=False)
    study = run_wearer_study(
        trial, mount, params, spring=spring, load_kg=mount.load_kg, parts=parts,
        section=section, end_stop_N_per_m=500_000.0,
    )  # fmt: skip
    muscles = read_wearer_muscles(trial.human.path, trial.human)
    assert muscles is not None
    summary = summarise_wearer(
        study, trial, read_setup(SETUP), params_file=str(DEFAULT_PARAMS_PATH),
        mount_file=mount.path, parts=parts, muscles=muscles,
    )  # fmt: skip
    assert summary.muscles is not None
    record = summary.record()
    written = json.loads((tmp_path / "summary.json").read_text())
    # the muscle level's wall time is the one value that differs from run to run
    assert written["muscles"].pop("seconds") > 0 and record["muscles"].pop("seconds") > 0
    (tmp_path / "summary.json").write_text(json.dumps(written))
    _same(record, tmp_path / "summary.json")
    # typed: the cuffs carry the device (their checks' worst values are rounding), and each
    # condition's Umberger rate is a walking rate of a few W/kg
    assert summary.cuff_checks.balance < 1e-9 and summary.cuff_checks.massless < 1e-9
    for level in summary.muscles.summary.conditions.values():
        assert 1.0 < level.metabolic["Umberger2010"].W_per_kg < 20.0


def test_the_so_summary_is_the_library_record(tmp_path, capsys) -> None:
    from exo_pin.muscles.so_report import so_checks
    from exo_pin.muscles.so_run import run_so
    from exo_pin.muscles.so_setup import read_so_setup
    from exo_pin.muscles.so_summary import SOSummary, summarise_so

    so_setup = SETUP.parent.parent / "SO" / "walk_Setup_SO.xml"
    assert main(["so", "--setup", str(so_setup), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    run = run_so(read_so_setup(so_setup))
    summary = summarise_so(run, so_checks(run))
    assert isinstance(summary, SOSummary)
    _same(summary.record(), tmp_path / "summary.json")
    # typed: the muscles carry the knee (its reserve stays below 1 N·m), every muscle's
    # activation within [0, 1]
    assert summary.coordinates["knee_angle_r"].peak_reserve < 1.0
    for name, use in summary.actuators.items():
        if use.kind == "muscle":
            assert 0.0 <= use.peak_control <= 1.0, name
    assert summary.frames == 91 and all(c.passed for c in summary.self_checks or ())


def test_the_gait_fit_record_is_the_library_record(tmp_path, capsys) -> None:
    from exo_pin.gait import fit_gait, load_gait
    from exo_pin.gait.fit_record import read_fit_record
    from exo_pin.gait.fit_summary import GaitFitSummary, summarise_fit
    from exo_pin.gait.gait_input import GaitInput
    from exo_pin.gait.trial import default_gait_path
    from exo_pin.study.gait_checks import gait_checks

    assert main(["gait", "--max-order", "6", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    path = default_gait_path()
    trial, cycle = load_gait(path, "r")
    fit = fit_gait(trial, cycle, max_order=6, rmse_target_deg=0.5, r2_min=0.95)
    gait = GaitInput(fit, tuple(trial.assumptions), cycle.describe(), trial, cycle)
    summary = summarise_fit(trial, cycle, fit, gait_checks(gait, 0.5, 0.95))
    assert isinstance(summary, GaitFitSummary)
    written = tmp_path / f"{path.stem}_fourier.json"
    _same(summary.record(), written)
    # typed: the fit read back from the file is the fit (every coefficient, exactly)
    back = read_fit_record(written).fit
    assert back.to_dict() == summary.fit.to_dict() and max(summary.fit.orders) <= 6


def test_the_workspace_record_is_the_library_record(tmp_path, capsys) -> None:
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
    from exo_pin.mechanism.workspace import spring_workspace
    from exo_pin.mechanism.workspace_summary import WorkspaceSummary, workspace_checks

    assert main(["workspace", "--step-deg", "5", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    result = spring_workspace(load_params(), 5.0)
    checks, skipped = workspace_checks(result)
    assert skipped is None and len(checks) == 1
    summary = WorkspaceSummary.of(result, str(DEFAULT_PARAMS_PATH), 0.0, checks)
    record = summary.record()
    written = json.loads((tmp_path / "workspace.json").read_text())
    # the sweep's wall time is the one value that differs from run to run
    assert written.pop("sweep_time_s") > 0 and record.pop("sweep_time_s") == 0.0
    (tmp_path / "workspace.json").write_text(json.dumps(written))
    _same(record, tmp_path / "workspace.json")
    # typed: the closed form meets the numeric closure, and x_min <= x_max in the stroke
    assert all(c.passed for c in summary.self_checks)
    assert result.x_min_m <= result.x_min_in_stroke_m <= result.x_max_in_stroke_m <= result.x_max_m


def test_the_torques_summary_is_the_library_record(tmp_path, capsys) -> None:
    """``exo-pin torques``' summary.json is ``TorqueStudy.record()``: the numbers, the
    self-checks, the gait, the parameters and the conventions, built by the library."""
    from exo_pin.dynamics.spring import SpringLaw
    from exo_pin.gait.gait_input import load_gait_input
    from exo_pin.mechanism.leg import load_leg
    from exo_pin.study.torques import run_torque_study

    argv = ["torques", "--samples", "60", "--stiffness", "5", "--out", str(tmp_path)]
    assert main(argv) == 0
    capsys.readouterr()
    mech = load_leg()
    spring = SpringLaw.from_user(5.0, mech.params.F0_N, mech.reference_length_m)
    study = run_torque_study(load_gait_input(None), spring, n_samples=60, mech=mech)
    record = study.record()
    _same(record, tmp_path / "summary.json")
    # typed: every self-check passed, the spring's energy balances over the cycle
    checks = record["self_checks"]
    assert checks["all_passed"] and len(checks["checks"]) == len(study.checks()) >= 4
    sp = study.summary.spring
    assert abs(sp.energy_stored_J - sp.energy_returned_J) <= 1e-6 * max(sp.energy_stored_J, 1e-9)
