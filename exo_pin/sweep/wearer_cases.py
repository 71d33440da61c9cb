"""The inputs of a sweep on the wearer and one design's cases (every trial × load).

:class:`WearerSweepTrial` is what a Dask worker needs of one trial (scattered once, pickle-able),
:class:`WearerSetting` the sweep's fixed inputs. :func:`design_cases` builds one geometry's
design problem per case (the wearer model with the device, the motion followed, the affine data
of the moments in ``(k, F0)``, the cuffs' limits) and, for a muscle objective, each case's
muscle problem; :func:`pool_problems` pools the moments problems into one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError, WearerError
from ..human.osim import HumanModel, PointLoad
from ..links.sections import TubeSection
from ..mechanism.params import LegParams
from ..wearer.compiled_route import RouteInput, prepared_route
from ..wearer.device import build_wearer
from ..wearer.loads import augment
from ..wearer.mount import Mount
from ..wearer.muscle_judge import WearerMuscles
from ..wearer.parts import DeviceParts
from ..wearer.spring_choice import strap_limits, wearer_bounds
from ..wearer.spring_design import WearerDesignProblem, design_problem, select_coordinates
from ..wearer.spring_muscle_compare import followed_muscle_problem, gait_window
from ..wearer.spring_muscles import MuscleSpringProblem
from .wearer_muscles import MUSCLE_OBJECTIVES

__all__ = [
    "DesignCases",
    "WearerSetting",
    "WearerSweepTrial",
    "case_list",
    "design_cases",
    "pool_problems",
    "sweep_coordinates",
    "sweep_trial",
]


@dataclass(frozen=True)
class WearerSweepTrial:
    """What a worker needs of one trial (scattered once): the model, the frames, the loads,
    and for the muscle objectives the muscles and the gait events."""

    name: str
    human: HumanModel
    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    loads: list[tuple[PointLoad, ...]]
    muscles: WearerMuscles | None = None
    events: tuple[Any, ...] = ()
    prepared: dict[str, RouteInput] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    """The trial made ready for the compiled route, per model layout (filled by the first
    design a worker evaluates, reused by the next; a copy made by ``replace`` starts empty)."""


@dataclass(frozen=True)
class WearerSetting:
    """The sweep's fixed inputs: the parameter file, the mount, the loads and the objective.

    Attributes:
        params: the parameter file (the swept values replace its entries).
        mount: where the device and the load sit.
        loads_kg: the carried loads [kg]; every trial is evaluated with each.
        coordinates: the moments objective's coordinates (names, or prefixes such as ``hip``).
        compression_only: the spring cannot pull.
        parts: what the device is made of (``None``: the study's masses).
        section: the tubes (the parameter file's ``[links]``).
        cuff_limits: the cuffs' axial and pressure limits constrain the spring.
        objective: ``rms`` (the moments), or ``activation`` / ``metabolic``: each design's
            always-engaged spring chosen by the wearer's muscles (the trials need their
            muscles, :func:`sweep_trial`), rows with both muscle measures.
    """

    params: LegParams
    mount: Mount
    loads_kg: tuple[float, ...]
    coordinates: tuple[str, ...] | None = None
    compression_only: bool = True
    parts: DeviceParts | None = None
    section: TubeSection | None = None
    cuff_limits: bool = True
    objective: str = "rms"


def sweep_trial(trial: Any, muscles: WearerMuscles | None = None) -> WearerSweepTrial:
    """The part of a :class:`exo_pin.wearer.trial.WearerTrial` the workers need (with its
    muscles for the muscle objectives)."""
    return WearerSweepTrial(
        trial.source, trial.human, np.asarray(trial.time_s), np.asarray(trial.q),
        np.asarray(trial.v), np.asarray(trial.a), list(trial.loads), muscles,
        tuple(trial.id_result.events) if muscles is not None else (),
    )  # fmt: skip


def sweep_coordinates(
    setting: WearerSetting, trials: Sequence[WearerSweepTrial]
) -> tuple[str, ...]:
    """The moments objective's coordinates (the same in every trial's model)."""
    out: tuple[str, ...] | None = None
    for tr in trials:
        names = tuple(c.name for c in tr.human.coordinates)
        chosen = tuple(names[i] for i in select_coordinates(names, setting.coordinates))
        if out is not None and chosen != out:
            raise WearerError(
                f"{tr.name}: the objective's coordinates {', '.join(chosen)} differ from the "
                f"first trial's {', '.join(out)}; a sweep pools trials of the same model",
                hint="sweep trials of one model together",
            )
        out = chosen
    assert out is not None
    return out


def case_list(
    setting: WearerSetting, trials: Sequence[WearerSweepTrial]
) -> list[tuple[int, WearerSweepTrial, float]]:
    """``(trial index, trial, load [kg])`` of every case, trials outer, loads inner."""
    return [(i, tr, m) for i, tr in enumerate(trials) for m in setting.loads_kg]


@dataclass(frozen=True)
class DesignCases:
    """One geometry on every case: its parameters, the moments problems, the CS lengths and
    (muscle objective) the muscle problems, in :func:`case_list`'s order."""

    params: LegParams
    problems: list[WearerDesignProblem] = field(default_factory=list)
    lengths: list[dict[str, NDArray[np.float64]]] = field(default_factory=list)
    muscles: list[MuscleSpringProblem] = field(default_factory=list)


def design_cases(
    values: dict[str, float], setting: WearerSetting, trials: Sequence[WearerSweepTrial]
) -> DesignCases | str:
    """Build the geometry ``values`` on every case; a string: why it cannot be evaluated."""
    try:
        params = setting.params.replace(**values)
    except ExoPinError as exc:
        return f"invalid geometry: {exc}"
    bounds = wearer_bounds(params)
    out = DesignCases(params)
    by_muscles = setting.objective in MUSCLE_OBJECTIVES
    for _, tr, m in case_list(setting, trials):
        where = f"{tr.name} with {m:g} kg"
        try:
            wm = build_wearer(
                tr.human, setting.mount, params, device=True, load_kg=m, parts=setting.parts,
                section=setting.section,
            )  # fmt: skip
        except ExoPinError as exc:
            return f"invalid geometry: {exc}"
        try:
            route, inp = prepared_route(
                wm, tr.time_s, tr.q, tr.v, tr.a, tr.loads, tr.prepared, source=where
            )
            res = route.run(inp, stroke_check=False)
        except ExoPinError as exc:
            return f"cannot close: {exc}"
        mo = res.motion
        cols = select_coordinates(tuple(c.name for c in tr.human.coordinates), setting.coordinates)
        p = design_problem(
            wm, mo, None, tr.v, cols, bounds, compression_only=setting.compression_only,
            moments=(res.u_base, res.u_slope),
        )  # fmt: skip
        if setting.cuff_limits:  # as optimise --wearer: the cuffs' limits bind the spring
            lim = strap_limits(wm, mo, None, None, res.moments(wm), res.pin_slope)
            p = replace(p, limits=lim)
        out.problems.append(p)
        out.lengths.append(mo.cs_length_m)
        if by_muscles:
            # the case's muscle problem: p's bounds and limits on every coordinate
            assert tr.muscles is not None
            window = gait_window(tr.events, tr.time_s)
            carried = augment(wm, tr.loads, res.added_wrench).loads  # the feet, device carried
            mp = followed_muscle_problem(p, tr.muscles, wm, mo, carried, tr.v, window)
            out.muscles.append(mp)
    return out


def pool_problems(problems: Sequence[WearerDesignProblem]) -> WearerDesignProblem:
    """One problem whose rms² is the mean over ``problems`` of their rms² (same sides, bounds)."""
    if len(problems) == 1:
        return problems[0]
    n = sum(p.time_s.size for p in problems)
    w = [np.sqrt(n / (len(problems) * p.time_s.size)) for p in problems]
    p0 = problems[0]
    limits = []  # each case's limits hold on its own frames (zero rows elsewhere)
    start = 0
    for i, p in enumerate(problems):
        T = p.time_s.size
        for lim in p.limits:
            base, slope = np.zeros(n), np.zeros((lim.slope.shape[0], n))
            base[start : start + T], slope[:, start : start + T] = lim.base, lim.slope
            limits.append(replace(lim, name=f"{lim.name} (case {i + 1})", base=base, slope=slope))
        start += T
    return WearerDesignProblem(
        time_s=np.concatenate([p.time_s for p in problems]),
        coordinates=p0.coordinates,
        u_b=np.concatenate([wi * p.u_b for wi, p in zip(w, problems, strict=True)]),
        g=np.concatenate([wi * p.g for wi, p in zip(w, problems, strict=True)], axis=1),
        x_m=np.concatenate([p.x_m for p in problems], axis=1),
        speed=np.concatenate([p.speed for p in problems]),
        bounds=p0.bounds,
        compression_only=p0.compression_only,
        sides=p0.sides,
        a5_mm=p0.a5_mm,
        stroke_ok=all(p.stroke_ok for p in problems),
        limits=tuple(limits),
    )
