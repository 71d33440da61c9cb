"""The leg in a browser: a meshcat animation of a closed-loop motion, live or as one HTML file.

:class:`LegAnimation` takes a trajectory of full configurations ``q`` of a
:class:`~exo_pin.mechanism.model.Mechanism` (every loop assembled), its times and, optionally, the
CS spring force per sample. It draws the URDF's primitive visuals (cylinders, spheres, boxes) with
meshcat geometry, posed from Pinocchio's geometry placements, looks at the sagittal x-z plane from
the side, colours the CS by its spring force (:func:`~.colours.force_colour`, with a legend in the
scene) and plays the motion in a loop:

- :meth:`LegAnimation.live` serves it on the loopback address until Ctrl-C;
- :meth:`LegAnimation.write_html` writes one self-contained page (meshcat's ``static_html``)
  that plays from ``file://`` with no server. ``page.html#frame=12`` (or ``#t=0.4`` [s]) opens
  it paused at one sample.

:func:`~.demo.leg_trajectory_demo` makes a plausible gait-like motion for when no gait is at hand.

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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..checks import positive
from ..errors import ParameterError
from ..mechanism.closure import loop_residual
from ..mechanism.model import Mechanism
from .colours import (
    FORCE_LEVELS,
    force_colour,
    force_level,
    legend_png,
    level_centres_N,
)
from .playback import Playback, draw_legend, set_stage
from .scene import Visual, hex_colour, meshcat_geometry, reach_m, rot_x, urdf_text, visuals_of

if TYPE_CHECKING:
    import meshcat

__all__ = ["LegAnimation"]

_ASSEMBLY_TOLERANCE_M = 1e-6


# --- the animation -------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LegAnimation(Playback):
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
    _visuals: tuple[Visual, ...] = field(init=False, repr=False)
    _poses: NDArray[np.float64] = field(init=False, repr=False)
    LEGEND_HEIGHT = 0.55  # of the motion's height, beside it (Playback.legend_box_m)
    LEGEND_GAP_M = 0.06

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
            positive("force_limit_N", self.force_limit_N)
        for name, value in (("q", q), ("times_s", t), ("spring_force_N", f)):
            if value is not None:
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        geometry = pin.buildGeomFromUrdfString(
            self.mech.model, urdf_text(self.mech), pin.GeometryType.VISUAL
        )
        visuals = tuple(visuals_of(self.mech, geometry))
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
        reach = np.array([reach_m(v) for v in self._visuals])
        lo = (centres - reach[None, :, None]).min(axis=(0, 1))
        hi = (centres + reach[None, :, None]).max(axis=(0, 1))
        return lo, hi

    def _seek_times_s(self) -> NDArray[np.float64]:
        return self._keys_s()[: self.n_samples]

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
        set_stage(vis, cam)
        root = vis["exo_leg"]
        root.set_transform(cam.scene_offset)
        visuals = self._visuals
        levels = self.levels
        coloured = self.spring_force_N is not None
        centres = level_centres_N(self.limit_N)
        used = sorted(set(levels.tolist()))
        shape_tf = rot_x(math.pi / 2)  # meshcat cylinders lie along y, URDF ones along z

        for v in visuals:
            geometry = meshcat_geometry(mcg, v)
            tf = shape_tf if v.kind == "cylinder" else np.eye(4)
            if v.is_spring and coloured:
                for k in used:
                    node = root[v.name][f"force_{k:02d}"]
                    colour = force_colour(centres[k], self.limit_N)
                    node.set_object(geometry, mcg.MeshPhongMaterial(color=hex_colour(colour)))
                    # No static "visible" here: the animation mixer re-applies a track only
                    # when its value changes, so a static property would stick.
                    node.set_transform(tf)
            else:
                node = root[v.name]["shape"]
                node.set_object(geometry, mcg.MeshPhongMaterial(color=hex_colour(v.rgba)))
                node.set_transform(tf)

        box = self.legend_box_m()
        if box is not None:
            draw_legend(root["legend"], box, legend_png(self.limit_N, self.caption), np.eye(4))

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
