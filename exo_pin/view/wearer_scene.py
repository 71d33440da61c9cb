"""The wearer and the device in meshcat: human segments as capsules, the device's links as rods.

:func:`wearer_scene` reads, from the combined model's frames at every frame of a trial, the end
points of: one capsule from each human body's origin to each child body's origin (a leaf body gets
a stub: twice its centre of mass when alone on its joint, else half its parent segment again);
and per device side the front chain strapped to the segments (``O A1``, ``A1 A2``, ``A2 A3``,
``A3 A5 A4``, ``A4 toe``) and the rear chain from its passive joints (strut ``O A6``, rear link to
the knee pin, CS cylinder and rod), closed as the motion closed them. The CS is coloured by its
side's spring force (:func:`~.colours.force_colour`, legend in the scene).

:class:`WearerScene` plays the frames in a loop, live or as the leg viewer's self-contained page
(``page.html#frame=I`` opens it paused). The model's up (``−gravity``) becomes meshcat's ``z``,
``x`` stays forward: the side camera sees the sagittal plane, right leg nearest. Segments whose
length changes (the OpenSim knee translates) are unit cylinders with an animated ``scale``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ParameterError
from .colours import (
    force_colour,
    force_level,
    legend_png,
    level_centres_N,
)
from .playback import Playback, draw_legend, set_stage
from .scene import hex_colour

if TYPE_CHECKING:
    import meshcat

    from ..wearer.device import WearerModel
    from ..wearer.motion import WearerMotion

__all__ = ["Segment", "WearerScene", "human_tree", "wearer_scene"]

SKIN_RGB = (0.86, 0.72, 0.60)
HUMAN_RADIUS_M = 0.035
HUMAN_OPACITY = 0.45
# the leg's URDF materials (exo_pin/urdf/exo_leg.urdf): front, rear, cs
FRONT_RGB = (0.15, 0.45, 0.85)
REAR_RGB = (0.95, 0.55, 0.10)
CS_RGB = (0.20, 0.70, 0.30)
_CONSTANT_M = 1e-9


@dataclass(frozen=True)
class Segment:
    """One drawn segment, a cylinder between two points; a CS segment has its ``side``."""

    name: str  # its node name: ``femur_r-tibia_r``, ``r_thigh``, ``r_cs_rod`` …
    group: str  # "human", "front", "rear" or "cs"
    radius_m: float
    rgb: tuple[float, float, float]  # (the CS's is replaced by its force colour)
    side: str | None = None


Point = tuple[int, NDArray[np.float64]]  # (pin frame id, point in that frame)


def human_tree(wm: WearerModel) -> dict[str, str | None]:
    """The parent body of each human body (``None``: the root), ground left out.

    The parent is the body on the nearest joint up the tree; bodies welded to one joint are
    chained in the order the model lists them.
    """
    model = wm.model
    frames: dict[str, int] = dict(wm.human.body_frame)
    frames = {b: f for b, f in frames.items() if model.frames[f].parentJoint != 0}
    out: dict[str, str | None] = {}
    for b, f in frames.items():
        j = model.frames[f].parentJoint
        up = [j]
        while up[-1] != 0:
            up.append(model.parents[up[-1]])
        best: tuple[int, int, str] | None = None
        for c, fc in frames.items():
            jc = model.frames[fc].parentJoint
            if c == b or jc not in up or (jc == j and fc > f):
                continue
            key = (-up.index(jc), fc, c)
            best = key if best is None or key > best else best
        out[b] = None if best is None else best[2]
    return out


def _human_points(wm: WearerModel, data: pin.Data) -> list[tuple[Segment, Point, Point]]:
    """Capsules body origin → each child's origin, and a stub on each leaf body."""
    model, hm = wm.model, wm.human
    bf: dict[str, int] = hm.body_frame
    tree = human_tree(wm)
    joints = [model.frames[bf[b]].parentJoint for b in tree]
    zero = np.zeros(3)
    out = []
    for b, parent in tree.items():
        if parent is not None:
            out.append((_human(f"{parent}-{b}"), (bf[parent], zero), (bf[b], zero)))
        if b in tree.values():
            continue
        frame = model.frames[bf[b]]
        inertia = hm.model.inertias[frame.parentJoint]
        lever = np.array(inertia.lever, dtype=float)
        if joints.count(frame.parentJoint) == 1 and np.linalg.norm(lever) > 1e-6:
            tip = 2.0 * np.asarray(frame.placement.actInv(lever), float)
        elif parent is not None:
            oMb = data.oMf[bf[b]]
            tip = 0.5 * oMb.rotation.T @ (oMb.translation - data.oMf[bf[parent]].translation)
        else:
            continue
        out.append((_human(f"{b}-tip"), (bf[b], zero), (bf[b], tip)))
    return out


def _human(name: str) -> Segment:
    return Segment(name, "human", HUMAN_RADIUS_M, SKIN_RGB)


_FRONT: tuple[tuple[str, str, str], ...] = (("post", "O", "A1"), ("waist", "A1", "A2"))
_FRONT += (("thigh", "A2", "A3"), ("shank_upper", "A3", "A5"), ("shank_lower", "A5", "A4"))
_FRONT += (("foot", "A4", "toe"),)


def _device_points(wm: WearerModel, data: pin.Data) -> list[tuple[Segment, Point, Point]]:
    """The device's segments per side; ``data`` holds the reference pose's frames."""
    model = wm.model
    bf: dict[str, int] = wm.human.body_frame
    out = []
    for s, leg in wm.legs.items():
        sm = wm.mount.sides[s]
        bodies = (wm.mount.base_body, wm.mount.waist_body, sm.thigh, sm.shank, sm.shank, sm.foot)
        for (name, a, b), body in zip(_FRONT, bodies, strict=True):
            f = bf[body]
            pa, pb = (np.asarray(data.oMf[f].actInv(leg.points_ref_m[x]), float) for x in (a, b))
            out.append((Segment(f"{s}_{name}", "front", 0.02, FRONT_RGB), (f, pa), (f, pb)))
        l6, l7 = leg.lengths["l6"], leg.lengths["l7"]
        rear = (
            ("strut", "rear", 0.02, "rear_hip_body", 0.0, "rear_knee_body", 0.0),
            ("rear_link", "rear", 0.02, "rear_knee_body", 0.0, "knee_pin_device", 0.0),
            ("cs_cylinder", "cs", 0.028, "cs_hinge_body", 0.0, "cs_hinge_body", l6),
            ("cs_rod", "cs", 0.012, "cs_slide_body", -l7, "cs_pin_device", 0.0),
        )
        for name, group, radius, fa, xa, fb, xb in rear:
            seg = Segment(f"{s}_{name}", group, radius, REAR_RGB if group == "rear" else CS_RGB)
            seg = seg if group == "rear" else replace(seg, side=s)
            ends = [
                (model.getFrameId(f"{s}_{f}"), np.array([x, 0.0, 0.0]))
                for f, x in ((fa, xa), (fb, xb))
            ]
            out.append((seg, ends[0], ends[1]))
    return out


def _up_rotation(gravity: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows: the viewer's x (forward), y, z (up = −gravity) in the model's ground frame."""
    up = -np.asarray(gravity, float) / np.linalg.norm(gravity)
    fwd = np.array([1.0, 0.0, 0.0]) - up[0] * up
    fwd /= np.linalg.norm(fwd)
    return np.vstack([fwd, np.cross(up, fwd), up])


def _pose(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """A frame at the midpoint with its ``y`` (meshcat's cylinder axis) along ``b − a``."""
    y = b - a
    y = y / max(float(np.linalg.norm(y)), 1e-12)
    ref = np.array([0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(y, ref)
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    m[:3, 3] = 0.5 * (a + b)
    return m


def wearer_scene(
    wm: WearerModel,
    motion: WearerMotion,
    spring_force_N: dict[str, NDArray[np.float64]] | None = None,
    *,
    caption: str = "",
) -> WearerScene:
    """The segments of ``wm`` at every frame of ``motion`` (see the module's docstring).

    ``spring_force_N``: the CS force per side ``{side: (T,)}`` [N] (> 0 compression), or
    ``None`` to draw the CS green without a legend; ``caption``: a line under the legend.
    """
    model = wm.model
    data = model.createData()
    zero = np.zeros(len(wm.human.coordinates))
    q_ref, _, _, _ = wm.human.pin_state_into(model, zero, zero, zero)
    pin.framesForwardKinematics(model, data, np.array(q_ref, float))  # only body frames used
    specs = _human_points(wm, data) + _device_points(wm, data)
    Q = np.asarray(motion.q, float)
    ends = np.empty((len(Q), len(specs), 2, 3))
    for i, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        for k, (_, pa, pb) in enumerate(specs):
            for e, (f, p) in enumerate((pa, pb)):
                ends[i, k, e] = data.oMf[f].act(p)
    force = None if spring_force_N is None else {s: np.asarray(spring_force_N[s]) for s in wm.legs}
    for side, fs in (force or {}).items():
        if fs.shape != (len(Q),) or not np.all(np.isfinite(fs)):
            raise ParameterError(f"spring_force_N[{side!r}] must be finite, shape ({len(Q)},)")
    ends.setflags(write=False)
    return WearerScene(
        segments=tuple(s for s, _, _ in specs),
        ends_m=ends,
        times_s=np.asarray(motion.time_s, float),
        up=_up_rotation(np.asarray(model.gravity.linear, float)),
        spring_force_N=force,
        caption=caption,
    )


@dataclass(frozen=True, eq=False)
class WearerScene(Playback):
    """The wearer and the device over a trial, ready for meshcat.

    Attributes:
        segments: what is drawn.
        ends_m: the segments' end points in the model's ground frame, ``(T, S, 2, 3)`` [m].
        times_s: the frames' times ``(T,)`` [s].
        up: ``3×3`` rows = the viewer's x, y, z axes in the model's ground frame.
        spring_force_N: the CS force per side ``{side: (T,)}`` [N], or ``None``.
        caption: a line under the legend.
    """

    segments: tuple[Segment, ...]
    ends_m: NDArray[np.float64]
    times_s: NDArray[np.float64]
    up: NDArray[np.float64]
    spring_force_N: dict[str, NDArray[np.float64]] | None = None
    caption: str = ""

    @property
    def limit_N(self) -> float:
        """The force at either end of the colour map [N] (the largest |F| of both sides, ≥ 1)."""
        if not self.spring_force_N:
            return 1.0
        return max([1.0] + [float(np.abs(f).max()) for f in self.spring_force_N.values()])

    def levels(self, side: str) -> NDArray[np.intp]:
        """The CS colour level of ``side`` at each frame."""
        assert self.spring_force_N is not None
        return force_level(self.spring_force_N[side], self.limit_N)

    def view_points(self) -> NDArray[np.float64]:
        """:attr:`ends_m` in the viewer's axes (z up), ``(T, S, 2, 3)``."""
        return np.einsum("ij,tsej->tsei", self.up, self.ends_m)

    def _extent_xz(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        p = self.view_points()[..., [0, 2]].reshape(-1, 2)
        return p.min(axis=0) - 0.05, p.max(axis=0) + 0.05

    def _seek_times_s(self) -> NDArray[np.float64]:
        return self.times_s - self.times_s[0]

    def draw(self, vis: meshcat.Visualizer) -> None:
        """Send the scene (camera, background, wearer, device, legend) and the animation."""
        import meshcat.animation as mca
        import meshcat.geometry as mcg

        cam = self.camera
        set_stage(vis, cam)
        up = np.eye(4)
        up[:3, :3] = self.up
        vis["wearer"].set_transform(cam.scene_offset @ up)
        lengths = np.linalg.norm(self.ends_m[:, :, 1] - self.ends_m[:, :, 0], axis=-1)
        centres = level_centres_N(self.limit_N)
        for k, seg in enumerate(self.segments):
            constant = float(np.ptp(lengths[:, k])) < _CONSTANT_M
            length = float(lengths[0, k]) if constant else 1.0
            geometry = mcg.Cylinder(length, seg.radius_m)
            node = vis["wearer"][seg.name]
            if seg.side is not None and self.spring_force_N is not None:
                for lev in sorted(set(self.levels(seg.side).tolist())):
                    colour = hex_colour(force_colour(centres[lev], self.limit_N))
                    node[f"force_{lev:02d}"].set_object(
                        geometry, mcg.MeshPhongMaterial(color=colour)
                    )
            else:
                see = (
                    {"opacity": HUMAN_OPACITY, "transparent": True} if seg.group == "human" else {}
                )
                material = mcg.MeshPhongMaterial(color=hex_colour(seg.rgb), **see)
                node["shape"].set_object(geometry, material)
        box = self.legend_box_m()
        if box is not None:
            png = legend_png(self.limit_N, self.caption)
            draw_legend(vis["wearer_legend"], box, png, cam.scene_offset)
        vis.set_animation(self._animation(mca, vis, lengths), play=True, repetitions=math.inf)

    def _animation(self, mca: Any, vis: meshcat.Visualizer, lengths: NDArray[np.float64]) -> Any:
        anim = mca.Animation(default_framerate=1)  # a key's "frame" is its time in seconds
        levels = {}
        if self.spring_force_N is not None:
            levels = {s: self.levels(s) for s in self.spring_force_N}
        varying = np.ptp(lengths, axis=0) >= _CONSTANT_M
        for i, t in enumerate(self.times_s - self.times_s[0]):
            frame = anim.at_frame(vis, float(t))
            for k, seg in enumerate(self.segments):
                a, b = self.ends_m[i, k]
                node = frame[f"wearer/{seg.name}"]
                node.set_transform(_pose(a, b))
                if varying[k]:
                    node["shape"].set_property("scale", "vector3", [1.0, float(lengths[i, k]), 1.0])
                if seg.side is not None and seg.side in levels:
                    lev = levels[seg.side]
                    for v in sorted(set(lev.tolist())):
                        node[f"force_{v:02d}"].set_property("visible", "boolean", bool(lev[i] == v))
        return anim
