"""Inverse kinematics as OpenSim's InverseKinematicsTool computes it.

Per frame, OpenSim's assembler (Simbody ``Assembler``, set up by ``AssemblySolver`` and
``InverseKinematicsSolver``) minimises

    ½ Σᵢ wᵢ ‖pᵢ(q) − mᵢ‖² / Σᵢ wᵢ  +  ½ Σⱼ wⱼ (qⱼ − vⱼ)²

over the markers seen at that frame (``Markers::calcGoal`` skips NaN observations) and the
coordinate tasks (``QValue`` goals), with clamped coordinates kept in their range
(``restrictQ``), locked coordinates held (``lockQ``) and the coupler constraints enforced
(``constraint_weight`` = Inf). Here the same problem is solved by Levenberg–Marquardt on the
free coordinates (:mod:`exo_pin.lab.ik_solver`), with analytic Jacobians of every frame at once
(:mod:`exo_pin.lab.ik_model`) and, near the minimum, the exact Hessian
(:mod:`exo_pin.lab.ik_hessian`), bounds by projection, couplers by substitution. Starts: every
:data:`~exo_pin.lab.ik_solver.CHAIN`-th frame from the model's default pose (as OpenSim's
``assemble`` starts the first frame), then the frames between, level after level, from the
cubic through their solved neighbours; each frame iterates until its step is below the setup's
accuracy.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import LabFileError
from ..human.osim import HumanModel
from .ik_model import MarkerKinematics
from .ik_solver import Frames
from .markers import ModelMarker
from .trc import MarkerTable

__all__ = ["IKResult", "solve_ik"]

RANK_TOLERANCE = 1e-10
"""A direction of the coordinates whose curvature is below this fraction of the largest is not
determined by the markers and tasks."""


@dataclass(frozen=True)
class IKResult:
    """Inverse kinematics over T frames.

    Attributes:
        times, frames: (T,) as the marker file has them.
        names: the model's coordinates in the model file's order (OpenSim's column order).
        q: (T, n) coordinates [rad or m], columns as ``names``.
        rotational: (n,) whether each coordinate is an angle (written in degrees).
        markers: the markers in use (in the model and the file, with a weight).
        errors: (T, 3) total squared error [m²], RMS and max marker error [m], as OpenSim
            writes them (the RMS over every marker in use, one not seen counting as 0).
        worst: (T,) the name of the marker with the largest error.
        iterations: (T,) solver iterations per frame.
        step: (T,) the last step's largest change [rad or m].
        held: coordinates no marker and no task moves (kept at their default value).
    """

    times: np.ndarray
    frames: np.ndarray
    names: tuple[str, ...]
    q: np.ndarray
    rotational: np.ndarray
    markers: tuple[str, ...]
    errors: np.ndarray
    worst: tuple[str, ...]
    iterations: np.ndarray
    step: np.ndarray
    held: tuple[str, ...] = ()


def _close(name: str, labels: Sequence[str]) -> str:
    near = difflib.get_close_matches(name, labels, n=2, cutoff=0.5)
    return f"{name} (closest: {', '.join(near)})" if near else f"{name} (no close label)"


def _markers_in_use(
    model_markers: Sequence[ModelMarker], table: MarkerTable, weights: dict[str, float] | None
) -> tuple[list[ModelMarker], np.ndarray, np.ndarray]:
    by_name = {m.name: m for m in model_markers}
    if weights:  # only the markers with an applied task, as MarkersReference keeps them
        missing = [n for n in weights if n in by_name and n not in table.labels]
        if missing:
            raise LabFileError(
                table.where,
                "marker labels",
                f"{len(missing)} marker(s) the model's IK tasks need are not in the file: "
                + "; ".join(_close(n, table.labels) for n in missing),
                hint="rename the labels in the lab's software, or set <apply>false</apply> "
                "for those IKMarkerTasks",
            )
        names = [n for n in table.labels if n in weights and n in by_name and weights[n] > 0]
    else:
        names = [n for n in table.labels if n in by_name]
    if not names:
        raise LabFileError(
            table.where,
            "marker labels",
            "no label matches a marker of the model; model markers: "
            + "; ".join(_close(m.name, table.labels) for m in model_markers[:12]),
        )
    w = np.array([weights[n] if weights else 1.0 for n in names])
    cols = [table.labels.index(n) for n in names]
    return [by_name[n] for n in names], w, table.positions[:, cols]


def solve_ik(
    hm: HumanModel,
    model_markers: Sequence[ModelMarker],
    table: MarkerTable,
    *,
    order: Sequence[str],
    marker_weights: dict[str, float] | None = None,
    coordinate_tasks: Sequence[tuple[str, float, Callable[[np.ndarray], np.ndarray]]] = (),
    time_range: tuple[float, float] = (-math.inf, math.inf),
    accuracy: float = 1e-5,
    constraint_weight: float = math.inf,
) -> IKResult:
    """Solve inverse kinematics for every frame of ``table`` within ``time_range``.

    Args:
        hm: the model (coordinates, limits, locks, couplers).
        model_markers: the model's MarkerSet.
        table: the measured markers [m].
        order: the coordinates' order in the output (the model file's).
        marker_weights: applied IKMarkerTasks (None or empty: every common marker, weight 1).
        coordinate_tasks: (coordinate, weight, value of time [rad or m]) per IKCoordinateTask.
        time_range: (t0, t1) [s]; frames nearest to each end, as OpenSim picks them.
        accuracy: the setup's accuracy; a frame's solve stops when no coordinate moves by more
            than ``accuracy`` [rad or m] (the last steps are Newton's, which gain digits
            quadratically, so the coordinates are then well within the accuracy of the
            minimum; Gauss–Newton's alone gain about a digit a step here).
        constraint_weight: must be Inf when the model has coupler constraints.

    Raises:
        LabFileError: the file lacks markers the tasks need (the closest labels named).
        LabFileError: too few markers seen to place a body at a frame (frame and body named).
    """
    coords = hm.coordinates
    if hm.couplers and not math.isinf(constraint_weight):
        raise LabFileError(
            "<constraint_weight>",
            f"{constraint_weight:g}",
            f"the model has coupler constraints ({', '.join(c.name for c in hm.couplers)}); "
            "exo-pin enforces them exactly: give Inf",
        )
    used, w, meas = _markers_in_use(model_markers, table, marker_weights)
    i0 = int(np.argmin(np.abs(table.times - max(time_range[0], table.times[0]))))
    i1 = int(np.argmin(np.abs(table.times - min(time_range[1], table.times[-1]))))
    span = slice(i0, i1 + 1)
    kin = MarkerKinematics(hm, used)
    problem = Frames(hm, kin, meas[span], w, coordinate_tasks, table.times[span])
    # every CHAIN-th frame from the model's default pose (as OpenSim's assemble does the
    # first), then the frames between from their solved neighbours, each to the accuracy
    X, its, steps, H = problem.solve_all(problem.q0[problem.free], accuracy)
    held = _check_rank(hm, H, problem, table, i0, used)
    out_q = problem.expand(X)[0]
    P = kin.batch(out_q, jacobians=False)[0]
    seen = problem.seen
    err2 = np.where(seen, np.sum((P - problem.measured) ** 2, axis=2), 0.0)
    # as InverseKinematicsTool::run: the RMS divides by every marker in use, a marker not
    # seen at the frame counting as no error
    errors = np.column_stack(
        [err2.sum(axis=1), np.sqrt(err2.sum(axis=1) / len(used)), np.sqrt(err2.max(axis=1))]
    )
    names = np.array([m.name for m in used])
    worst = tuple(str(names[k]) for k in np.argmax(err2, axis=1))
    idx = [hm.index(name) for name in order]
    return IKResult(
        times=table.times[span].copy(),
        frames=table.frames[span].copy(),
        names=tuple(order),
        q=out_q[:, idx],
        rotational=np.array([coords[i].motion_type == "rotational" for i in idx]),
        markers=tuple(m.name for m in used),
        errors=errors,
        worst=tuple(worst),
        iterations=its,
        step=steps,
        held=held,
    )


def _check_rank(
    hm: HumanModel,
    H: np.ndarray,
    problem: Frames,
    table: MarkerTable,
    i0: int,
    used: Sequence[ModelMarker],
) -> tuple[str, ...]:
    """LabFileError when the seen markers and the tasks leave a coordinate undetermined at a
    frame (``H``: (T, nf, nf) each frame's ``JᵀJ`` near its solution). Coordinates that no
    marker and no task moves at any frame are left out (they stay at their default value, as
    in OpenSim's assembler): returns their names."""
    moved = np.any(np.diagonal(H, axis1=1, axis2=2) != 0.0, axis=0)
    held = tuple(hm.coordinates[c].name for c, m in zip(problem.free, moved, strict=True) if not m)
    H = H[:, moved][:, :, moved]
    free = [c for c, m in zip(problem.free, moved, strict=True) if m]
    scale = np.sqrt(np.maximum(np.diagonal(H, axis1=1, axis2=2), 1e-300))
    Hs = H / (scale[:, :, None] * scale[:, None, :])
    # unit diagonal: every eigenvalue is at most the size; a Cholesky factor of Hs less that
    # many tolerances shows every frame determined without the eigenvalues
    shift = RANK_TOLERANCE * Hs.shape[1] * np.eye(Hs.shape[1])
    try:
        np.linalg.cholesky(Hs - shift)
        return held
    except np.linalg.LinAlgError:
        pass
    vals = np.linalg.eigvalsh(Hs)
    bad = np.nonzero(vals[:, 0] <= RANK_TOLERANCE * vals[:, -1])[0]
    if not bad.size:
        return held
    k = int(bad[0])
    vecs = np.linalg.eigh(Hs[k : k + 1])[1]
    t = i0 + k
    c = free[int(np.argmax(np.abs(vecs[0, :, 0])))]
    body = _placed_body(hm, c, used)
    seen = problem.seen[k]
    on = [m.name for m in used if m.body == body]
    missing = [m.name for m, s in zip(used, seen, strict=True) if m.body == body and not s]
    raise LabFileError(
        table.where,
        f"frame {int(table.frames[t])} (t = {table.times[t]:.6g} s)",
        f"too few markers seen to place body '{body}' (coordinate {hm.coordinates[c].name} is "
        f"undetermined); its markers: {', '.join(on) or 'none'}; not seen at this frame: "
        f"{', '.join(missing) or 'none'}",
        hint="check the marker data at that frame, or give the coordinate an IKCoordinateTask",
    )


def _placed_body(hm: HumanModel, coordinate: int, used: Sequence[ModelMarker]) -> str:
    """The nearest body with markers that the coordinate moves (its joint's child, or a body
    welded or jointed beyond it)."""
    m = hm.model
    joints = {m.getJointId(s.pin_joint) for s in hm.scalar_maps if s.coordinate == coordinate}
    with_markers = {mk.body for mk in used}
    best, depth = hm.coordinates[coordinate].joint, 10**9
    for body, f in hm.body_frame.items():
        support = list(m.supports[m.frames[f].parentJoint])
        if body in with_markers and joints & set(support) and len(support) < depth:
            best, depth = body, len(support)
    return best
