"""The device following the wearer: the rear chain's closure, velocities and accelerations.

Per side the two pins hold in the device's plane (the trunk's x–y axes): the constraint is
``c = Pᵀ·R_bᵀ·(p_device − p_body) = 0`` with ``R_b`` the trunk's rotation and ``P`` the plane's
two axes. Its Jacobian at a closed configuration is ``C = Pᵀ·R_bᵀ·(J_device − J_body)`` and its
drift (``c̈`` at zero acceleration) is ``Pᵀ·R_bᵀ·(γ_d − α_b × d − 2·ω_b × ḋ + ω_b × (ω_b ×
d))``, where ``d = p_device − p_body``, ``γ_d`` its classical acceleration at ``a = 0`` and
``ω_b``, ``α_b`` the trunk's angular velocity and acceleration. ``d`` lies along the plane's
normal (the pins' axial play), so the plane's turning adds ``[d]×·J_ω,trunk`` to ``C``: without it
the pin forces, equal and opposite at points ``d`` apart, would put a couple on a 3-D wearer (the
terms vanish for a planar model, where ``d``, ``ḋ`` and ``ω_b`` are all normal to the plane).

The closure itself is closed form: ``A6`` on the circles ``(O, l4)`` and ``(A3, l5)``, on the
assembled branch; ``beta`` points the rear link at the knee pin, ``beta1`` and ``L`` the CS at
``A5``. The residual from Pinocchio's frames is the self-check.

The whole trajectory is processed at once: the coupling map of the wearer's coordinates, the
kinematics of the combined tree (:class:`~exo_pin.dynamics.tree_batch.TreeBatch`: frames,
Jacobians, velocities, the drift), the closed form and the velocity and acceleration solves are
NumPy arrays over the frames.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..dynamics.tree_batch import TreeBatch, TreeKinematics
from ..errors import WearerError
from ..numbers import fixed
from .device import WearerModel, circle_branch

__all__ = ["WearerMotion", "follow"]


@dataclass(frozen=True)
class WearerMotion:
    """The combined model's motion over the frames of a trial.

    Attributes:
        time_s: the frames' times [s], shape ``(T,)``.
        q, v, a: the combined model's configuration, velocity, acceleration, ``(T, nq|nv)``.
        coords_q, coords_v, coords_a: the wearer's coordinates (OpenSim order), ``(T, n)``.
        cs_length_m, cs_rate_m_s: ``L`` and ``L̇`` per side, ``{side: (T,)}``.
        residual_m: the largest in-plane pin residual over all frames [m] (a self-check).
        constraint_jacobians: ``C`` per frame, ``(T, 4·sides, nv)``.
        coupling: the coupling Jacobian ``v_pin = J·v`` per frame, ``(T, nv, n)`` (zero rows for
            the device's joints).
        kinematics: the combined tree's batched kinematics at ``(q, v, a)`` (what
            :func:`~exo_pin.wearer.inverse.wearer_moments` and the added wrench reuse), or
            ``None`` (computed when needed).
    """

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    coords_q: NDArray[np.float64]
    coords_v: NDArray[np.float64]
    coords_a: NDArray[np.float64]
    cs_length_m: dict[str, NDArray[np.float64]]
    cs_rate_m_s: dict[str, NDArray[np.float64]]
    residual_m: float
    constraint_jacobians: NDArray[np.float64]
    coupling: NDArray[np.float64]
    kinematics: TreeKinematics | None = field(default=None, repr=False, compare=False)


PIN_FRAMES = (("knee_device", "knee_body"), ("cs_device", "cs_body"))
"""Each leg's two pins: the device's frame and the wearer's frame that coincide in the plane."""


def _in_plane(R: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``Pᵀ·Rᵀ·x`` over the frames: ``x (T, 3, ...)`` in the device plane, ``(T, 2, ...)``."""
    Pt = np.swapaxes(R, 1, 2)[:, :2]
    return Pt @ x if x.ndim == 3 else (Pt @ x[..., None])[..., 0]


def _constraint_rows(
    wm: WearerModel, tb: TreeBatch, kin: TreeKinematics, R: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``C (T, 4·sides, nv)`` at the states of ``kin``: the exact Jacobian of ``c``, whose
    plane turns with the trunk: ``Pᵀ·R_bᵀ·(J_device − J_body + [d]×·J_ω,trunk)``, with ``d =
    p_device − p_body`` (along the plane's normal: the pins' axial play)."""
    Jw = tb.frame_angular_jacobian(kin, wm.base_frame)
    rows = []
    for leg in wm.legs.values():
        for a, b in PIN_FRAMES:
            d = tb.frame_origin(kin, leg.frames[a]) - tb.frame_origin(kin, leg.frames[b])
            dxJ = np.cross(d[:, :, None], Jw, axisa=1, axisb=1, axisc=1)
            rows.append(
                _in_plane(
                    R,
                    tb.frame_jacobian(kin, leg.frames[a])
                    - tb.frame_jacobian(kin, leg.frames[b])
                    + dxJ,
                )
            )
    return np.concatenate(rows, axis=1)


def _residual(wm: WearerModel, tb: TreeBatch, kin: TreeKinematics, R: NDArray[np.float64]) -> float:
    """The largest in-plane pin gap over the frames [m]."""
    gaps = [
        _in_plane(
            R,
            tb.frame_origin(kin, leg.frames[a]) - tb.frame_origin(kin, leg.frames[b]),
        )
        for leg in wm.legs.values()
        for a, b in PIN_FRAMES
    ]
    return float(np.max(np.abs(np.concatenate(gaps, axis=1))))


def _drift(
    wm: WearerModel, tb: TreeBatch, kin: TreeKinematics, R: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``c̈`` at zero acceleration (``kin`` made at ``(q, v, 0)``), ``(T, 4·sides)``:
    ``Pᵀ·R_bᵀ·(d̈ − α_b × d − 2·ω_b × ḋ + ω_b × (ω_b × d))``."""
    omega, _, _ = tb.frame_motion(kin, wm.base_frame)
    assert kin.alpha is not None
    alpha = kin.alpha[:, tb.frame_joint[wm.base_frame]]
    out = []
    for leg in wm.legs.values():
        for a, b in PIN_FRAMES:
            _, va, aa = tb.frame_motion(kin, leg.frames[a])
            _, vb, ab = tb.frame_motion(kin, leg.frames[b])
            d = tb.frame_origin(kin, leg.frames[a]) - tb.frame_origin(kin, leg.frames[b])
            acc = (
                (aa - ab)
                - np.cross(alpha, d)
                - 2.0 * np.cross(omega, va - vb)
                + np.cross(omega, np.cross(omega, d))
            )
            out.append(_in_plane(R, acc))
    return np.concatenate(out, axis=1)


def _close_all(
    wm: WearerModel,
    tb: TreeBatch,
    Q: NDArray[np.float64],
    when: Callable[[int], str],
    stroke_check: bool,
) -> tuple[NDArray[np.float64], TreeKinematics]:
    """Fill the passive joints of every frame of ``Q`` in place (closed form, all frames at
    once); returns the device plane's axes ``R (T, 3, 3)`` and the placements of the human's
    pose (the passive joints' still unset). ``when(i)`` says where frame ``i``
    is in the motion (for an error only, which names the first failing frame and side)."""
    model = wm.model
    sides = list(wm.legs.items())
    kin = tb.kinematics(Q)  # the human's pose: the passive joints do not move these frames
    R = tb.frame_placements(kin, wm.base_frame)[0]
    failures: list[tuple[int, int, WearerError]] = []
    for k, (side, leg) in enumerate(sides):
        hip = model.parents[model.frames[leg.frames["knee_device"]].parentJoint]
        O = kin.p[:, hip]  # O: the rear hip joint's origin
        u3 = _in_plane(R, tb.frame_origin(kin, leg.frames["knee_body"]) - O)
        u5 = _in_plane(R, tb.frame_origin(kin, leg.frames["cs_body"]) - O)
        L4, L5 = leg.lengths["l4"], leg.lengths["l5"]
        A6 = circle_branch(u3, L4, L5)
        open_ = ~np.all(np.isfinite(A6), axis=1)
        r, c = u3 - A6, u5 - A6
        L = np.hypot(c[:, 0], c[:, 1])
        lo, hi = leg.lengths["l7"], leg.lengths["l6"] + leg.lengths["l7"]
        out = ~open_ & stroke_check & ~((lo - 1e-12 <= L) & (L <= hi + 1e-12))
        if open_.any():
            i = int(np.argmax(open_))
            failures.append((i, k, WearerError(
                f"{when(i)}: the rear chain of side {side} cannot close: the knee is "
                f"{np.linalg.norm(u3[i]) * 1000:.1f} mm from O, outside [|l4 - l5|, l4 + l5] = "
                f"[{abs(L4 - L5) * 1000:.1f}, {(L4 + L5) * 1000:.1f}] mm",
                hint="check the mount's O_m and the parameter file's l4, l5",
            )))  # fmt: skip
        if out.any():
            i = int(np.argmax(out))
            failures.append((i, k, WearerError(
                f"{when(i)}: the CS of side {side} cannot follow: it would need L = "
                f"{L[i] * 1000:.1f} mm, outside its stroke [{lo * 1000:.0f}, {hi * 1000:.0f}] mm",
                hint="compute through it without the stroke check, or move the CS pin (a5_mm)",
                options=("check_stroke",),
            )))  # fmt: skip
        phi = np.arctan2(A6[:, 1], A6[:, 0])
        vals = (phi, np.arctan2(r[:, 1], r[:, 0]) - phi, np.arctan2(c[:, 1], c[:, 0]) - phi, L)
        for idx, val in zip(leg.q_idx, vals, strict=True):
            Q[:, idx] = val
    if failures:  # the first frame in time, then the first side
        raise min(failures, key=lambda f: (f[0], f[1]))[2]
    return R, kin


def follow(
    wm: WearerModel,
    time_s: NDArray[np.float64],
    coords_q: NDArray[np.float64],
    coords_v: NDArray[np.float64],
    coords_a: NDArray[np.float64],
    *,
    source: str = "the motion",
    stroke_check: bool = True,
    coordinate_names: tuple[str, ...] = (),
) -> WearerMotion:
    """The combined model's motion for the wearer's coordinates ``(T, n)`` (OpenSim order).

    Raises:
        WearerError: at a frame where a rear chain cannot close (or, with ``stroke_check``, a CS
            would leave its stroke), naming the time and the wearer's coordinates there.
    """
    hm = wm.human
    model = wm.model
    T = len(time_s)
    nc = 4 * len(wm.legs)
    Cs = np.zeros((T, nc, model.nv))
    pas = wm.passive_idx
    act = np.setdiff1d(np.arange(model.nv), pas)
    worst = 0.0
    names = coordinate_names or tuple(c.name for c in hm.coordinates)

    def when(i: int) -> str:
        shown = ", ".join(
            f"{n} = {np.degrees(x):.2f} deg" if abs(x) < 10 else f"{n} = {x:.4g}"
            for n, x in zip(names, coords_q[i], strict=False)
            if n in wm.mount.coordinates
        )
        return f"at t = {fixed(time_s[i])} s of {source} ({shown})"

    Q, V, A, Js = hm.pin_states_into(model, coords_q, coords_v, coords_a)
    tb = TreeBatch.of(model)
    if wm.legs:
        R, pose = _close_all(wm, tb, Q, when, stroke_check)
        first = min(_passive_joints(wm))
        kin = tb.kinematics(Q, base=pose, from_joint=first)
        worst = _residual(wm, tb, kin, R)
        Cs = _constraint_rows(wm, tb, kin, R)
        Cp, Ca = Cs[:, :, pas], Cs[:, :, act]
        V[:, pas] = -np.linalg.solve(Cp, np.einsum("tij,tj->ti", Ca, V[:, act])[..., None])[..., 0]
        kin = tb.motion(kin, V)
        gamma = _drift(wm, tb, kin, R)
        rhs = np.einsum("tij,tj->ti", Ca, A[:, act]) + gamma
        A[:, pas] = -np.linalg.solve(Cp, rhs[..., None])[..., 0]
        kin = tb.accelerate(kin, A)
    else:
        kin = tb.kinematics(Q, V, A)
    L = {s: Q[:, leg.q_idx[3]].copy() for s, leg in wm.legs.items()}
    Ld = {s: V[:, leg.v_idx[3]].copy() for s, leg in wm.legs.items()}
    return WearerMotion(
        time_s=np.asarray(time_s, float),
        q=Q,
        v=V,
        a=A,
        coords_q=np.asarray(coords_q, float),
        coords_v=np.asarray(coords_v, float),
        coords_a=np.asarray(coords_a, float),
        cs_length_m=L,
        cs_rate_m_s=Ld,
        residual_m=worst,
        constraint_jacobians=Cs,
        coupling=Js,
        kinematics=kin,
    )


def _passive_joints(wm: WearerModel) -> list[int]:
    """The joints (ids) that move the passive coordinates."""
    model, passive = wm.model, {int(i) for i in wm.passive_idx}
    return [j for j in range(1, model.njoints) if model.joints[j].idx_v in passive]
