"""The leg in a browser: a meshcat animation of a closed-loop motion, live or as one HTML file.

:class:`LegAnimation` takes a trajectory of full configurations ``q`` of a
:class:`~exo_pin.mechanism.model.Mechanism` (every loop assembled), its times and, optionally, the
CS spring force per sample. It draws the URDF's primitive visuals (cylinders, spheres, boxes) with
meshcat geometry, posed from Pinocchio's geometry placements, looks at the sagittal x-z plane from
the side, colours the CS by its spring force (:func:`force_colour`, with a legend in the scene) and
plays the motion in a loop:

- :meth:`LegAnimation.live` serves it on the loopback address until Ctrl-C;
- :meth:`LegAnimation.write_html` writes one self-contained page (meshcat's ``static_html``)
  that plays from ``file://`` with no server. ``page.html#frame=12`` (or ``#t=0.4`` [s]) opens
  it paused at one sample.

:func:`leg_trajectory_demo` makes a plausible gait-like motion for when no gait is at hand.

This is the only module that imports meshcat, and only inside functions.

Notes on meshcat 0.3.2, measured:

- Its server (``meshcat.servers.zmqserver``) binds ZeroMQ to ``127.0.0.1`` but its web port
  to every interface (tornado's ``Application.listen(port)`` without an address, although it
  prints ``127.0.0.1`` in the URL). :func:`exo_pin.view.server.serve_main` runs the same
  server with its web application bound to ``127.0.0.1`` only.
- The viewer's default camera looks edge-on at the x-z plane, and OrbitControls always aim at
  the scene origin. :class:`SideCamera` puts the camera on the ``−y`` side and shifts the leg so
  that the middle of its motion sits at the origin.
- A static page and a freshly connected browser replay the scene tree root first, so the
  animation is loaded before the meshes exist; a track on a mesh's material would bind to
  nothing. The CS colour is therefore one pre-coloured copy of each CS visual per force level,
  switched with ``visible`` tracks on group nodes (which exist from the start). Animated nodes
  get no static transform or visibility: three.js writes a track's value only when it changes,
  so a static value replayed after the animation would stick.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, ParameterError
from ..mechanism.closure import loop_residual, solve_closure
from ..mechanism.model import Mechanism
from .server import (
    LOOPBACK,
    LiveViewer,
    ViewerError,
    answers_in_time,
    interrupt_on_termination,
)

if TYPE_CHECKING:
    import meshcat

__all__ = [
    "COMPRESSION_RGB",
    "FORCE_LEVELS",
    "LOOPBACK",
    "TENSION_RGB",
    "ZERO_FORCE_RGB",
    "LegAnimation",
    "LiveViewer",
    "OutputExistsError",
    "SideCamera",
    "ViewerError",
    "force_colour",
    "force_level",
    "leg_trajectory_demo",
]

TENSION_RGB = (0.55, 0.20, 0.75)
"""CS colour at the largest tension (purple: apart from the blue front and orange rear links)."""
ZERO_FORCE_RGB = (0.62, 0.62, 0.62)
"""CS colour at zero force (grey)."""
COMPRESSION_RGB = (0.20, 0.70, 0.30)
"""CS colour at the largest compression (the URDF's ``cs`` green)."""
FORCE_LEVELS = 17
"""Colour levels of the CS force: 8 of tension, one around zero, 8 of compression."""

BACKGROUND_TOP_RGB = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM_RGB = (0.90, 0.91, 0.93)

_ASSEMBLY_TOLERANCE_M = 1e-6


class OutputExistsError(ExoPinError, FileExistsError):
    """A file the user named already exists and overwriting was not asked for."""

    def __init__(self, path: Path) -> None:
        self.path = path
        super().__init__(
            f"{path} already exists; pass overwrite=True (exo-pin view: --force) to replace it"
        )


# --- the force colour map ------------------------------------------------------------------


def force_colour(force_N: ArrayLike, limit_N: float) -> NDArray[np.float64]:
    """The CS colour of a spring force: purple (tension) — grey (0) — green (compression).

    Linear in ``F / limit_N`` on each side, clipped at ``±limit_N``; symmetric: ``F`` and
    ``−F`` lie at the same distance from grey.

    Args:
        force_N: spring force(s) [N], positive = compression (pushing ``A5`` away from ``A6``).
        limit_N: the force at either end of the map [N], > 0.

    Returns:
        RGB in ``[0, 1]``, shape ``(..., 3)``.
    """
    limit = _positive("limit_N", limit_N)
    s = np.clip(np.asarray(force_N, dtype=float) / limit, -1.0, 1.0)[..., None]
    zero, comp, tens = (np.array(c) for c in (ZERO_FORCE_RGB, COMPRESSION_RGB, TENSION_RGB))
    return np.where(s >= 0, zero + s * (comp - zero), zero - s * (tens - zero))


def force_level(force_N: ArrayLike, limit_N: float, levels: int = FORCE_LEVELS) -> NDArray[np.intp]:
    """The colour level of a force: ``0`` = most tension … ``levels − 1`` = most compression.

    The levels split ``[−limit_N, limit_N]`` into ``levels`` equal bins (``levels`` odd, so
    that one bin is centred on zero); forces beyond the limit take the end levels.
    """
    if levels < 3 or levels % 2 == 0:
        raise ParameterError(f"levels must be an odd integer >= 3, however it is {levels}")
    limit = _positive("limit_N", limit_N)
    s = np.clip(np.asarray(force_N, dtype=float) / limit, -1.0, 1.0)
    return np.minimum(np.floor((s + 1.0) / 2.0 * levels), levels - 1).astype(int)


def level_centres_N(limit_N: float, levels: int = FORCE_LEVELS) -> NDArray[np.float64]:
    """The force at the middle of each colour level [N] (the colour each level is drawn in)."""
    edges = np.linspace(-limit_N, limit_N, levels + 1)
    return 0.5 * (edges[:-1] + edges[1:])


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{name} must be a positive number, however it is {value!r}")
    return v


# --- the camera ----------------------------------------------------------------------------


@dataclass(frozen=True)
class SideCamera:
    """A perspective camera on the ``−y`` side of the sagittal x-z plane, looking along ``+y``.

    On screen ``x`` (forward) points right and ``z`` up. The viewer aims at the scene origin,
    so the drawing is shifted by ``−centre``: world point ``centre`` appears mid-screen.

    Attributes:
        centre_xz_m: the world point ``(x, z)`` at the middle of the view [m].
        distance_m: camera to the x-z plane [m].
        fov_deg: vertical field of view [deg].
    """

    centre_xz_m: tuple[float, float]
    distance_m: float
    fov_deg: float = 30.0

    @classmethod
    def fit(
        cls,
        lo_xz_m: ArrayLike,
        hi_xz_m: ArrayLike,
        *,
        aspect: float = 4 / 3,
        fov_deg: float = 30.0,
        margin: float = 1.12,
    ) -> SideCamera:
        """The camera that shows the box ``[lo, hi]`` of the x-z plane whole at ``aspect``."""
        lo, hi = np.asarray(lo_xz_m, float), np.asarray(hi_xz_m, float)
        half = 0.5 * (hi - lo) * margin
        tan = math.tan(math.radians(fov_deg) / 2)
        distance = max(half[1] / tan, half[0] / (tan * aspect))
        centre = 0.5 * (hi + lo)
        return cls((float(centre[0]), float(centre[1])), float(distance), fov_deg)

    @property
    def scene_offset(self) -> NDArray[np.float64]:
        """The 4×4 transform of the drawing: a translation by ``−centre``."""
        m = np.eye(4)
        m[0, 3], m[2, 3] = -self.centre_xz_m[0], -self.centre_xz_m[1]
        return m

    @property
    def viewer_position(self) -> list[float]:
        """The camera's ``position`` in meshcat's ``/Cameras/default/rotated`` frame.

        That frame is the world turned by +90° about ``x`` (three.js is y-up), so its ``z``
        axis is the world's ``−y``.
        """
        return [0.0, 0.0, float(self.distance_m)]

    def project(
        self, points_m: ArrayLike, width_px: int = 1024, height_px: int = 768
    ) -> NDArray[np.float64]:
        """Pixel coordinates ``(column, row)`` of world points ``(..., 3)`` in a screenshot."""
        p = np.asarray(points_m, dtype=float)
        depth = p[..., 1] + self.distance_m
        f = 0.5 * height_px / math.tan(math.radians(self.fov_deg) / 2)
        col = 0.5 * width_px + f * (p[..., 0] - self.centre_xz_m[0]) / depth
        row = 0.5 * height_px - f * (p[..., 2] - self.centre_xz_m[1]) / depth
        return np.stack([col, row], axis=-1)


# --- the URDF's visuals --------------------------------------------------------------------


@dataclass(frozen=True)
class _Visual:
    """One primitive visual of the URDF, as Pinocchio's geometry model reads it."""

    index: int
    name: str
    kind: str  # "cylinder", "sphere" or "box"
    size_m: tuple[float, ...]  # (radius, length), (radius,) or (x, y, z)
    rgba: tuple[float, float, float, float]
    is_spring: bool


def _urdf_text(mech: Mechanism) -> str:
    if mech.urdf_path is not None:
        return Path(mech.urdf_path).read_text()
    if mech.params is not None:
        from ..mechanism.urdfgen import leg_urdf

        return leg_urdf(mech.params)
    raise ParameterError(
        "the mechanism has no URDF file to draw from (urdf_path is None and it is not the leg)"
    )


def _spring_joints(mech: Mechanism) -> set[int]:
    """The spring's slide joint and its parent: the bodies of the CS (cylinder and rod)."""
    if mech.spring_joint is None:
        return set()
    jid = mech.model.getJointId(mech.spring_joint)
    return {jid, mech.model.parents[jid]}


def _visuals(mech: Mechanism, geom_model: pin.GeometryModel) -> list[_Visual]:
    spring = _spring_joints(mech)
    out = []
    for i, obj in enumerate(geom_model.geometryObjects):
        shape = type(obj.geometry).__name__
        if shape == "Cylinder":
            size: tuple[float, ...] = (obj.geometry.radius, 2.0 * obj.geometry.halfLength)
        elif shape == "Sphere":
            size = (obj.geometry.radius,)
        elif shape == "Box":
            size = tuple(float(v) for v in 2.0 * np.asarray(obj.geometry.halfSide))
        else:
            raise ParameterError(
                f"visual {obj.name!r} is a {shape}; the viewer draws cylinders, spheres and boxes"
            )
        rgba = tuple(float(c) for c in obj.meshColor)
        is_spring = obj.parentJoint in spring and shape == "Cylinder"
        out.append(_Visual(i, obj.name, shape.lower(), size, rgba, is_spring))
    return out


def _reach_m(v: _Visual) -> float:
    """How far a visual reaches from its origin [m] (a bound, for framing the camera)."""
    if v.kind == "cylinder":
        return float(np.hypot(v.size_m[0], v.size_m[1] / 2))
    if v.kind == "sphere":
        return float(v.size_m[0])
    return float(np.linalg.norm(v.size_m) / 2)


def _hex(rgb: Sequence[float]) -> int:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


# --- the animation -------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LegAnimation:
    """A closed-loop motion of a mechanism, ready to be shown in meshcat.

    Attributes:
        mech: the mechanism (its URDF gives the drawing).
        q: full configurations, shape ``(N, nq)``, every loop assembled (checked to 1 µm).
        times_s: sample times [s], shape ``(N,)``, strictly increasing.
        spring_force_N: CS spring force per sample [N] (positive = compression), or ``None``
            to draw the CS in its URDF colour without a legend.
        period_s: the motion's period [s]: the loop returns to sample 0 at
            ``times_s[0] + period_s`` (≥ the last time); ``None`` jumps from the last sample
            straight back to the first.
        force_limit_N: the force at the ends of the colour map [N]; default ``max |F|``
            (at least 1 N).
        caption: a line under the legend (e.g. the source of the motion and the stiffness).
    """

    mech: Mechanism
    q: NDArray[np.float64]
    times_s: NDArray[np.float64]
    spring_force_N: NDArray[np.float64] | None = None
    period_s: float | None = None
    force_limit_N: float | None = None
    caption: str = ""
    _visuals: tuple[_Visual, ...] = field(init=False, repr=False)
    _poses: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        q = np.array(self.q, dtype=float)
        nq = self.mech.model.nq
        if q.ndim != 2 or q.shape[1] != nq or q.shape[0] < 2:
            raise ParameterError(
                f"q must have shape (N >= 2, {nq}), however it has shape {np.shape(self.q)}"
            )
        t = np.array(self.times_s, dtype=float)
        if t.shape != (q.shape[0],):
            raise ParameterError(
                f"times_s must have shape ({q.shape[0]},) like q, however it has {t.shape}"
            )
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ParameterError("times_s must be finite and strictly increasing")
        if not np.all(np.isfinite(q)):
            raise ParameterError("q must be finite")
        data = self.mech.new_data()
        for i, qi in enumerate(q):
            err = float(np.max(np.abs(loop_residual(self.mech, qi, data))))
            if err > _ASSEMBLY_TOLERANCE_M:
                raise ParameterError(
                    f"q[{i}] is not assembled: a loop is open by {err * 1000:.3g} mm "
                    "(close it with exo_pin.mechanism.closure.solve_closure)"
                )
        f = None
        if self.spring_force_N is not None:
            f = np.array(self.spring_force_N, dtype=float)
            if f.shape != t.shape or not np.all(np.isfinite(f)):
                raise ParameterError(
                    f"spring_force_N must be finite with shape {t.shape}, however it has "
                    f"shape {f.shape}"
                )
            if self.mech.spring_joint is None:
                raise ParameterError("spring_force_N given but the mechanism has no spring")
        if self.period_s is not None and not t[-1] - t[0] <= self.period_s:
            raise ParameterError(
                f"period_s must be at least the time span {t[-1] - t[0]:g} s, however it is "
                f"{self.period_s}"
            )
        if self.force_limit_N is not None:
            _positive("force_limit_N", self.force_limit_N)
        for name, value in (("q", q), ("times_s", t), ("spring_force_N", f)):
            if value is not None:
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        geometry = pin.buildGeomFromUrdfString(
            self.mech.model, _urdf_text(self.mech), pin.GeometryType.VISUAL
        )
        visuals = tuple(_visuals(self.mech, geometry))
        if not visuals:
            raise ParameterError(
                f"{self.mech.urdf_path or 'the URDF'} has no <visual> cylinders, spheres or "
                "boxes to draw"
            )
        gdata = geometry.createData()
        poses = np.empty((q.shape[0], len(visuals), 4, 4))
        for i, qi in enumerate(q):
            pin.updateGeometryPlacements(self.mech.model, data, geometry, gdata, qi)
            for k, v in enumerate(visuals):
                poses[i, k] = gdata.oMg[v.index].homogeneous
        poses.setflags(write=False)
        object.__setattr__(self, "_visuals", visuals)
        object.__setattr__(self, "_poses", poses)

    # -- what is drawn --

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.q.shape[0])

    @property
    def limit_N(self) -> float:
        """The force at either end of the colour map [N]."""
        if self.force_limit_N is not None:
            return float(self.force_limit_N)
        if self.spring_force_N is None:
            return 1.0
        return max(float(np.max(np.abs(self.spring_force_N))), 1.0)

    @property
    def levels(self) -> NDArray[np.intp]:
        """The colour level of the CS at each sample (see :func:`force_level`)."""
        if self.spring_force_N is None:
            return np.full(self.n_samples, FORCE_LEVELS // 2)
        return force_level(self.spring_force_N, self.limit_N)

    @property
    def visual_names(self) -> tuple[str, ...]:
        """The URDF visuals drawn, as Pinocchio names them (``<link>_<k>``)."""
        return tuple(v.name for v in self._visuals)

    @property
    def visual_poses(self) -> NDArray[np.float64]:
        """World pose of every visual at every sample, shape ``(N, n_visuals, 4, 4)``."""
        return self._poses

    def frame_positions(self, frames: Sequence[str]) -> NDArray[np.float64]:
        """World positions of named Pinocchio frames at every sample, ``(N, len(frames), 3)``."""
        model, data = self.mech.model, self.mech.new_data()
        ids = [model.getFrameId(name) for name in frames]
        out = np.empty((self.n_samples, len(ids), 3))
        for i, qi in enumerate(self.q):
            pin.forwardKinematics(model, data, qi)
            for k, fid in enumerate(ids):
                out[i, k] = pin.updateFramePlacement(model, data, fid).translation
        return out

    def _extent_xz(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The x-z box swept by every visual over the motion [m]."""
        centres = self._poses[:, :, [0, 2], 3]
        reach = np.array([_reach_m(v) for v in self._visuals])
        lo = (centres - reach[None, :, None]).min(axis=(0, 1))
        hi = (centres + reach[None, :, None]).max(axis=(0, 1))
        return lo, hi

    def legend_box_m(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The legend's x-z rectangle ``(lo, hi)`` in world coordinates [m] (None: no legend)."""
        if self.spring_force_N is None:
            return None
        lo, hi = self._extent_xz()
        height = 0.55 * (hi[1] - lo[1])
        width = height * _LEGEND_PX[0] / _LEGEND_PX[1]
        x0 = hi[0] + 0.06
        zc = 0.5 * (lo[1] + hi[1])
        return np.array([x0, zc - height / 2]), np.array([x0 + width, zc + height / 2])

    @property
    def camera(self) -> SideCamera:
        """The side camera that frames the whole motion and the legend."""
        lo, hi = self._extent_xz()
        box = self.legend_box_m()
        if box is not None:
            lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
        return SideCamera.fit(lo, hi)

    def _keys_s(self) -> NDArray[np.float64]:
        t = self.times_s - self.times_s[0]
        if self.period_s is not None and self.period_s > t[-1] + 1e-12:
            t = np.append(t, self.period_s)
        return t

    # -- meshcat --

    def draw(self, vis: meshcat.Visualizer) -> None:
        """Send the scene (camera, background, leg, legend) and the looping animation."""
        import meshcat.animation as mca
        import meshcat.geometry as mcg

        cam = self.camera
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        vis["/Background"].set_property("top_color", list(BACKGROUND_TOP_RGB))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM_RGB))
        vis["/Cameras/default/rotated/<object>"].set_property("position", cam.viewer_position)
        vis["/Cameras/default/rotated/<object>"].set_property("fov", cam.fov_deg)

        root = vis["exo_leg"]
        root.set_transform(cam.scene_offset)
        visuals = self._visuals
        levels = self.levels
        coloured = self.spring_force_N is not None
        centres = level_centres_N(self.limit_N)
        used = sorted(set(levels.tolist()))
        shape_tf = _rot_x(math.pi / 2)  # meshcat cylinders lie along y, URDF ones along z

        for v in visuals:
            geometry = _meshcat_geometry(mcg, v)
            tf = shape_tf if v.kind == "cylinder" else np.eye(4)
            if v.is_spring and coloured:
                for k in used:
                    node = root[v.name][f"force_{k:02d}"]
                    colour = force_colour(centres[k], self.limit_N)
                    node.set_object(geometry, mcg.MeshPhongMaterial(color=_hex(colour)))
                    # No static "visible" here: the animation mixer re-applies a track only
                    # when its value changes, so a static property would stick.
                    node.set_transform(tf)
            else:
                node = root[v.name]["shape"]
                node.set_object(geometry, mcg.MeshPhongMaterial(color=_hex(v.rgba)))
                node.set_transform(tf)

        box = self.legend_box_m()
        if box is not None:
            lo, hi = box
            png = _legend_png(self.limit_N, self.caption)
            texture = mcg.ImageTexture(mcg.PngImage(png))
            legend = root["legend"]
            legend.set_object(
                mcg.Box([hi[0] - lo[0], 0.002, hi[1] - lo[1]]),
                mcg.MeshBasicMaterial(color=0xFFFFFF, map=texture),
            )
            m = np.eye(4)
            m[[0, 2], 3] = 0.5 * (lo + hi)
            legend.set_transform(m)

        vis.set_animation(self._animation(mca, vis), play=True, repetitions=math.inf)

    def _animation(self, mca: Any, vis: meshcat.Visualizer) -> Any:
        visuals, poses = self._visuals, self._poses
        levels = self.levels
        keys = self._keys_s()
        coloured = self.spring_force_N is not None
        used = sorted(set(levels.tolist()))
        # fps = 1: a key's "frame" is its time in seconds, so the samples need not be uniform.
        anim = mca.Animation(default_framerate=1)
        for j, t in enumerate(keys):
            i = j % self.n_samples
            frame = anim.at_frame(vis, float(t))
            for k, v in enumerate(visuals):
                frame[f"exo_leg/{v.name}"].set_transform(poses[i, k])
                if v.is_spring and coloured:
                    for lev in used:
                        node = frame[f"exo_leg/{v.name}/force_{lev:02d}"]
                        node.set_property("visible", "boolean", bool(levels[i] == lev))
        return anim

    def static_html(self) -> str:
        """The self-contained page: meshcat's ``static_html`` plus a frame-seeking script."""
        with LiveViewer.start() as viewer, answers_in_time():
            self.draw(viewer.vis)
            html = viewer.vis.static_html()
        keys = [float(t) for t in self._keys_s()[: self.n_samples]]
        script = _SEEK_SCRIPT.replace("__TIMES__", json.dumps(keys))
        return html.replace("</body>", script + "\n</body>", 1)

    def write_html(self, path: str | Path, *, overwrite: bool = False) -> Path:
        """Write the self-contained animated page; it plays offline from ``file://``.

        Args:
            path: the ``.html`` file to write.
            overwrite: replace an existing file (otherwise :class:`OutputExistsError`).

        Returns:
            The path written.
        """
        path = Path(path)
        if path.exists() and not overwrite:
            raise OutputExistsError(path)
        html = self.static_html()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(html, encoding="utf-8")
        return path

    def serve(self, port: int | None = None) -> LiveViewer:
        """Start a loopback meshcat server showing the animation; close it when done.

        Args:
            port: the web port (default: the first free one from 7000).
        """
        viewer = LiveViewer.start(port)
        try:
            with answers_in_time():
                self.draw(viewer.vis)
        except BaseException:
            viewer.close()
            raise
        return viewer

    def live(
        self,
        port: int | None = None,
        *,
        print_fn: Callable[[str], None] = print,
        stop: threading.Event | None = None,
    ) -> None:
        """Serve the animation on the loopback address, print the URL, block until Ctrl-C.

        Args:
            port: the web port (default: the first free one from 7000).
            print_fn: where the URL goes.
            stop: an event that ends the wait (for tests and embedding), besides Ctrl-C.
        """
        with self.serve(port) as viewer, interrupt_on_termination():
            print_fn(f"meshcat viewer (loopback only): {viewer.url}")
            print_fn("playing in a loop; Ctrl-C to stop")
            waiter = stop if stop is not None else threading.Event()
            with contextlib.suppress(KeyboardInterrupt):
                while viewer.alive() and not waiter.wait(0.5):
                    pass
            if not viewer.alive():
                raise ViewerError("the meshcat server stopped unexpectedly")


def _rot_x(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


def _meshcat_geometry(mcg: Any, v: _Visual) -> Any:
    if v.kind == "cylinder":
        return mcg.Cylinder(v.size_m[1], v.size_m[0])
    if v.kind == "sphere":
        return mcg.Sphere(v.size_m[0])
    return mcg.Box(list(v.size_m))


# --- the legend ----------------------------------------------------------------------------

_LEGEND_PX = (320, 480)


def _legend_png(limit_N: float, caption: str) -> bytes:
    """A PNG of the force colour bar (one box per level) with its range in N."""
    import textwrap

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(_LEGEND_PX[0] / dpi, _LEGEND_PX[1] / dpi), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.10, 0.20, 0.15, 0.66))
    edges = np.linspace(-limit_N, limit_N, FORCE_LEVELS + 1)
    for k, c in enumerate(level_centres_N(limit_N)):
        ax.axhspan(edges[k], edges[k + 1], color=force_colour(c, limit_N), lw=0)
    ax.set_xlim(0, 1)
    ax.set_ylim(-limit_N, limit_N)
    ax.set_xticks([])
    ax.yaxis.tick_right()
    ticks = np.linspace(-limit_N, limit_N, 5)
    ax.set_yticks(ticks, [f"{v:+.3g}" if abs(v) > 1e-9 else "0" for v in ticks], fontsize=13)
    fig.text(0.06, 0.955, "CS spring force [N]", fontsize=15, va="top")
    fig.text(0.50, 0.85, "compression\n(pushes A5\naway from A6)", fontsize=12, va="top")
    fig.text(0.50, 0.21, "tension", fontsize=12, va="bottom")
    if caption:
        fig.text(0.06, 0.03, "\n".join(textwrap.wrap(caption, 40)[:3]), fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


_SEEK_SCRIPT = """<script>
// exo-pin: page.html#frame=I (or #t=SECONDS) shows sample I (or time t) paused.
(function () {
  var times = __TIMES__;
  function wanted() {
    var m = /[#&](frame|t)=([-+0-9.eE]+)/.exec(window.location.hash);
    if (!m) { return null; }
    var v = parseFloat(m[2]);
    if (m[1] === "frame") {
      return times[Math.max(0, Math.min(times.length - 1, Math.round(v)))];
    }
    return v;
  }
  function seek(repeats) {
    var t = wanted();
    if (t === null) { return; }
    var a = viewer.animator;
    if (a.actions.length > 0) {
      a.pause();
      a.seek(t);
      a.display_progress(t);
    }
    // Scene commands arrive asynchronously: seek again for a while so that none lands after.
    if (repeats > 0) { setTimeout(function () { seek(repeats - 1); }, 100); }
  }
  seek(20);
  window.addEventListener("hashchange", function () { seek(0); });
})();
</script>"""


# --- a demo motion -------------------------------------------------------------------------


def leg_trajectory_demo(
    mech: Mechanism, n: int = 60, *, period_s: float = 1.1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A plausible gait-like closed-loop motion of the leg, until a measured gait is used.

    Sinusoids over one cycle with gait-like amplitudes (study conventions): waist
    ``θ1 = 2°·sin 2φ``, hip ``θ2 = 20°·cos φ`` (flexed at heel strike), knee
    ``θ3 = 30°·(1 + cos(φ − φ_k))`` in ``[0°, 60°]`` peaking at 72 % of the cycle (swing), ankle
    ``θ4 = 10°·sin φ``; ``φ = 2π·t/period``. Each sample is closed with
    :func:`~exo_pin.mechanism.closure.solve_closure`, warm-started from the previous one; the
    knee never extends past 0°, which keeps the CS inside its stroke.

    Args:
        mech: the leg (its actuated joints are ``waist, hip, knee, ankle``).
        n: samples over one cycle (the last one is one step before the cycle's end).
        period_s: the cycle's period [s].

    Returns:
        ``q`` ``(n, nq)`` and ``times_s`` ``(n,)``; the motion is periodic with ``period_s``.
    """
    if int(n) < 2:
        raise ParameterError(f"n must be at least 2 samples, however it is {n}")
    _positive("period_s", period_s)
    times = np.arange(int(n)) * (period_s / int(n))
    phi = 2 * math.pi * times / period_s
    deg = math.pi / 180
    theta = np.column_stack(
        [
            2 * deg * np.sin(2 * phi),
            20 * deg * np.cos(phi),
            30 * deg * (1 + np.cos(phi - 2 * math.pi * 0.72)),
            10 * deg * np.sin(phi),
        ]
    )
    order = [list(mech.actuated).index(j) for j in ("waist", "hip", "knee", "ankle")]
    q = np.array(mech.q_reference, dtype=float)
    out = np.empty((int(n), mech.model.nq))
    data = mech.new_data()
    for i, th in enumerate(theta):
        q_act = np.empty(len(mech.actuated))
        q_act[order] = th
        q = solve_closure(mech, q_act, q_guess=q, data=data).q
        out[i] = q
    return out, times
