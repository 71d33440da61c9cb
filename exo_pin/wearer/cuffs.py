"""The forces at the cuffs: the wrench the device exerts on the wearer at each strap.

The model of the straps (:data:`CUFF_ASSUMPTIONS`): each front-chain link of the device is held
by ONE strap (an :class:`Attachment`) on the segment it moves with: the back frame (post and
bracket, ``O → A1``, with the carried load) on the trunk, the pelvis belt (waist link,
``A1 → A2``) on the pelvis, and per leg the thigh cuff (``A2 → A3``) on the femur, the shank
cuff (``A3 → A4``) on the tibia and the shoe plate (``A4 → toe``) on the calcaneus. The device's
own hinges at the hip, knee and ankle carry no load (they only guide), so each strap's wrench
is determinate from its link's own Newton–Euler balance:

    strap on the link = (m·(a − g), ḣ) of the link − the pin forces the rear chain puts on it

(the knee pin on the thigh link at ``A3``, the CS pin on the shank link at ``A5``: ``−R·λ``,
with ``λ`` the in-plane pin reactions on the device side, :mod:`exo_pin.wearer.inverse`). The
back frame also carries the rear chains' hinges at ``O``: their reaction follows from the rear
chains' own balance (their bodies' ``(m·(a − g), ḣ)`` minus the pin forces ``R·λ`` on them),
so the back strap takes the back frame's, the load's and both rear chains' wrench minus the
pin forces on the rear chains, and the couple the in-plane pins put on the device's plane where
their two points differ across it (a 3-D wearer). The wrench on the wearer is minus the
strap's on the link.

The per-body wrenches are those of the tree holding only the added inertias
(``WearerModel.added``: per human body the sum of the device parts on it; the rear chain's
joints are their own bodies), by :meth:`~exo_pin.dynamics.tree_batch.TreeBatch.body_wrenches`,
all frames at once. Each strap's wrench is given at its attachment point, in world and in the
segment's frame: along the segment (axial), across it in the device plane (normal, which
presses the cuff on the limb: pressure = |normal| / area) and the third direction (shear).
The straps are affine in the CS forces: :func:`cuff_response` gives their slopes, for cuff
limits as constraints on a spring's design.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..dynamics.tree_batch import TreeBatch, TreeKinematics
from ..errors import WearerError
from .cuff_straps import Attachment
from .device import WearerModel
from .inverse import WearerMoments, pin_force_response
from .motion import WearerMotion

__all__ = [
    "CUFF_ASSUMPTIONS",
    "CuffLoad",
    "CuffLoads",
    "added_kinematics",
    "cuff_response",
    "cuff_wrenches",
    "device_side_wrenches",
    "massless_device",
]

Array = NDArray[np.float64]

CUFF_ASSUMPTIONS = (
    "each front-chain link of the device is held by one strap on the segment it moves with (back "
    "frame: trunk, belt: pelvis, thigh cuff: femur, shank cuff: tibia, shoe plate: calcaneus); "
    "the device's hinges at hip, knee and ankle only guide and carry no load, so each strap's "
    "wrench follows from its link's Newton-Euler balance (the back frame's includes the load and "
    "the rear chains' hinges at O)",
    "a cuff's pressure is its normal force (across the segment, in the device plane) spread "
    "evenly over its contact area",
)


@dataclass(frozen=True)
class CuffLoad:
    """One strap's wrench on the wearer over the frames.

    Attributes:
        attachment: the strap.
        point_m: ``(T, 3)`` the attachment point in world [m].
        force_N: ``(T, 3)`` the force on the wearer, world axes [N].
        moment_Nm: ``(T, 3)`` the moment on the wearer about the attachment point, world [N·m].
        axial_N, normal_N, shear_N: ``(T,)`` the force along the segment's axis, its normal and
            their cross product ``axis × normal`` [N].
        moment_local_Nm: ``(T, 3)`` the moment in the same three directions [N·m].
        pressure_kPa: ``(T,)`` ``|normal| / area`` [kPa].
    """

    attachment: Attachment
    point_m: Array
    force_N: Array
    moment_Nm: Array
    axial_N: Array
    normal_N: Array
    shear_N: Array
    moment_local_Nm: Array
    pressure_kPa: Array

    @property
    def moment_origin_Nm(self) -> Array:
        """``(T, 3)`` the moment on the wearer about the world origin [N·m]."""
        return self.moment_Nm + np.cross(self.point_m, self.force_N)


@dataclass(frozen=True)
class CuffLoads:
    """Every strap's wrench on the wearer over the frames of one condition."""

    time_s: Array
    cuffs: tuple[CuffLoad, ...]

    def __getitem__(self, label: str) -> CuffLoad:
        for c in self.cuffs:
            if c.attachment.label == label:
                return c
        raise KeyError(label)


def _joint(wm: WearerModel, body: str) -> int:
    return int(wm.model.frames[wm.human.body_frame[body]].parentJoint)


def device_side_wrenches(
    wm: WearerModel,
    motion: WearerMotion,
    pin_forces: Array,
    *,
    kin: TreeKinematics | None = None,
    inertial: bool = True,
) -> tuple[Array, Array]:
    """Per human joint of ``wm.added``, the wrench the straps on that body must put on the
    device parts carried by it: force and moment about the world origin, ``(T, njoints_h, 3)``.

    Each body's ``(m·(a − g), ḣ)`` minus the pin forces on it; the rear chains' joints are
    summed into the body they hang from (the trunk: their hinges at ``O`` on the back frame),
    which also takes minus the couple the in-plane pins put on the device's plane. Without
    ``inertial`` the parts are massless (the pin forces alone: a slope per newton of CS force).
    ``kin``: the added tree's kinematics at the motion's states, when already made.
    """
    tb = TreeBatch.of(wm.added)
    if kin is None:
        kin = added_kinematics(wm, motion)
    if inertial:
        f, m = tb.body_wrenches(kin)
    else:
        f, m = np.zeros(kin.p.shape), np.zeros(kin.p.shape)
    R = tb.frame_placements(kin, wm.base_frame)[0]
    base = int(wm.added.frames[wm.base_frame].parentJoint)
    k = 0
    for leg in wm.legs.values():
        for dev, body in (("knee_device", "knee_body"), ("cs_device", "cs_body")):
            F = np.einsum("tij,tj->ti", R[:, :, :2], pin_forces[:, k : k + 2])
            k += 2
            ends = []
            for frame, sign in ((leg.frames[dev], -1.0), (leg.frames[body], 1.0)):
                j = int(wm.added.frames[frame].parentJoint)
                p = tb.frame_placements(kin, frame)[1]
                ends.append(p)
                f[:, j] += sign * F  # minus the pin force: +F on the device, -F on the body
                m[:, j] += sign * np.cross(p, F)
            # the pins hold in the trunk's plane: across it their two points differ by d, and
            # the plane (the back frame) takes the couple -d x F (exo_pin.wearer.motion)
            m[:, base] -= np.cross(ends[1] - ends[0], F)
    nj = wm.human.model.njoints
    for i in range(wm.added.njoints - 1, nj - 1, -1):  # the rear chains, children first
        parent = int(wm.added.parents[i])
        f[:, parent] += f[:, i]
        m[:, parent] += m[:, i]
    return f[:, :nj], m[:, :nj]


def added_kinematics(wm: WearerModel, motion: WearerMotion) -> TreeKinematics:
    """The added tree's kinematics at the motion's states (the motion's own when it has them:
    the added tree has the combined model's joints)."""
    tb = TreeBatch.of(wm.added)
    if motion.kinematics is not None and tb.same_joints(TreeBatch.of(wm.model)):
        return motion.kinematics
    return tb.kinematics(motion.q, motion.v, motion.a)


def _check_straps(wm: WearerModel, attachments: tuple[Attachment, ...]) -> dict[int, Attachment]:
    by_joint: dict[int, Attachment] = {}
    labels = [a.label for a in attachments]
    if len(set(labels)) < len(labels):
        raise WearerError(
            f"two straps share a name and side: {sorted(labels)}", hint="name each strap once"
        )
    for att in attachments:
        if att.body not in wm.human.body_frame:
            raise WearerError(
                f"strap {att.label}: body {att.body!r} is not in the wearer's model "
                f"{wm.human.path}",
                hint="name a body of the model",
            )
        j = _joint(wm, att.body)
        if j in by_joint:
            raise WearerError(
                f"straps {by_joint[j].label} and {att.label} hold the same body "
                f"({by_joint[j].body}, {att.body}): each device part has one strap",
                hint="give one strap per link",
            )
        by_joint[j] = att
    held = {j for j in range(wm.human.model.njoints) if wm.added.inertias[j].mass > 0.0}
    if wm.legs:  # the rear chains hang from the base body
        held.add(_joint(wm, wm.mount.base_body))
    loose = sorted(held - set(by_joint))
    if loose:
        names = [b for b in wm.human.body_frame if _joint(wm, b) in loose]
        raise WearerError(
            f"no strap holds the device parts (or the load) on body {', '.join(names)}",
            hint="add a strap on the body they are fixed to",
        )
    return by_joint


def cuff_wrenches(
    wm: WearerModel,
    motion: WearerMotion,
    moments: WearerMoments,
    attachments: tuple[Attachment, ...],
    *,
    kin: TreeKinematics | None = None,
) -> CuffLoads:
    """Per strap and frame, the wrench on the wearer at the attachment point (``kin``: the
    added tree's kinematics at the motion's states, when already made).

    Raises:
        WearerError: a strap names a body the model does not have, two straps hold the same
            body, or a body carrying device parts (or the load) has no strap.
    """
    return _cuff_loads(wm, motion, moments.pin_forces, attachments, kin, inertial=True)


def _cuff_loads(
    wm: WearerModel,
    motion: WearerMotion,
    pin_forces: Array,
    attachments: tuple[Attachment, ...],
    kin: TreeKinematics | None,
    *,
    inertial: bool,
) -> CuffLoads:
    by_joint = _check_straps(wm, attachments)
    if kin is None:
        kin = added_kinematics(wm, motion)
    fd, md = device_side_wrenches(wm, motion, pin_forces, kin=kin, inertial=inertial)
    tb = TreeBatch.of(wm.added)  # the combined model's joints: the same placements
    out = []
    for j, att in by_joint.items():
        Rb, pb = tb.frame_placements(kin, wm.human.body_frame[att.body])
        p = pb + Rb @ np.asarray(att.point_m)
        F = -fd[:, j]
        M = -md[:, j] - np.cross(p, F)  # about the attachment point
        e = np.stack([Rb @ np.asarray(att.axis), Rb @ np.asarray(att.normal)], axis=1)
        e = np.concatenate([e, np.cross(e[:, 0], e[:, 1])[:, None]], axis=1)  # (T, 3, 3) rows
        Fl = np.einsum("tij,tj->ti", e, F)
        out.append(
            CuffLoad(
                attachment=att,
                point_m=p,
                force_N=F,
                moment_Nm=M,
                axial_N=Fl[:, 0],
                normal_N=Fl[:, 1],
                shear_N=Fl[:, 2],
                moment_local_Nm=np.einsum("tij,tj->ti", e, M),
                pressure_kPa=np.abs(Fl[:, 1]) / att.area_m2 / 1000.0,
            )
        )
    order = {a.label: i for i, a in enumerate(attachments)}
    out.sort(key=lambda c: order[c.attachment.label])
    return CuffLoads(time_s=motion.time_s, cuffs=tuple(out))


def massless_device(wm: WearerModel) -> WearerModel:
    """``wm`` with every added inertia (device parts and load) zero, the wearer's kept, and no
    end stops (a force between the CS's parts, as the spring)."""
    model, added = pin.Model(wm.model), pin.Model(wm.added)
    human = wm.human.model
    for j in range(model.njoints):
        added.inertias[j] = pin.Inertia.Zero()
        model.inertias[j] = human.inertias[j] if j < human.njoints else pin.Inertia.Zero()
    return replace(wm, model=model, added=added, load_kg=0.0, end_stop_N_per_m=None, _data={})


def cuff_response(
    wm: WearerModel,
    motion: WearerMotion,
    attachments: tuple[Attachment, ...],
    *,
    pin_slope: dict[str, Array] | None = None,
    kin: TreeKinematics | None = None,
) -> dict[str, CuffLoads]:
    """Per side, the change of every strap's wrench per newton of that side's CS force (its
    slope: the straps are affine in the CS forces, through the pin reactions), for constraints
    on the cuffs in a spring's design: ``W(F) = W(0) + Σ_side F_side(t)·slope_side(t)``.

    The pin reactions' slope per side is :func:`~exo_pin.wearer.inverse.pin_force_response`
    (no inverse dynamics: the unit force on the slide, through the pins) unless given
    (``pin_slope``: the compiled route's); the parts' inertia has no share in a slope.
    """
    slope = pin_slope if pin_slope is not None else pin_force_response(wm, motion)
    if kin is None:
        kin = added_kinematics(wm, motion)
    return {
        side: _cuff_loads(wm, motion, slope[side], attachments, kin, inertial=False)
        for side in wm.legs
    }
