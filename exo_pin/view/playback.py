"""What every scene that meshcat plays in a loop shares: framing, legend, page, live server.

A scene (:class:`~exo_pin.view.animation.LegAnimation`, :class:`~exo_pin.view.wearer_scene.
WearerScene`) derives from :class:`Playback` and provides ``draw(vis)`` (objects and animation),
``_extent_xz()`` (the x-z box its motion sweeps in the viewer's axes [m]) and
``_seek_times_s()`` (the frames' times for the page's seek script); its ``spring_force_N`` is
``None`` when there is no force legend. The rest is here, once.
"""

from __future__ import annotations

import contextlib
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import OutputExistsError
from .camera import SideCamera
from .colours import BACKGROUND_BOTTOM_RGB, BACKGROUND_TOP_RGB, LEGEND_PX
from .page import with_seek_script
from .server import LiveViewer, ViewerError, answers_in_time, interrupt_on_termination

if TYPE_CHECKING:
    import meshcat

__all__ = ["Playback", "draw_legend", "set_stage"]

Box = tuple[NDArray[np.float64], NDArray[np.float64]]


def set_stage(vis: meshcat.Visualizer, cam: SideCamera) -> None:
    """No grid or axes, the background gradient, and the side camera."""
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", list(BACKGROUND_TOP_RGB))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM_RGB))
    vis["/Cameras/default/rotated/<object>"].set_property("position", cam.viewer_position)
    vis["/Cameras/default/rotated/<object>"].set_property("fov", cam.fov_deg)


def draw_legend(node: Any, box: Box, png: bytes, transform: NDArray[np.float64]) -> None:
    """The legend image on a thin white board filling ``box`` (x-z, [m]), placed by
    ``transform`` (the board's centre is added to its translation)."""
    import meshcat.geometry as mcg

    lo, hi = box
    node.set_object(
        mcg.Box([hi[0] - lo[0], 0.002, hi[1] - lo[1]]),
        mcg.MeshBasicMaterial(color=0xFFFFFF, map=mcg.ImageTexture(mcg.PngImage(png))),
    )
    m = np.array(transform, dtype=float, copy=True)
    m[[0, 2], 3] += 0.5 * (lo + hi)
    node.set_transform(m)


class Playback(ABC):
    """The shared half of a looping meshcat scene (see the module text).

    Class attributes: ``LEGEND_HEIGHT`` (the legend's height as a fraction of the motion's)
    and ``LEGEND_GAP_M`` (its distance from the motion [m]).
    """

    LEGEND_HEIGHT = 0.5
    LEGEND_GAP_M = 0.1
    spring_force_N: Any

    @abstractmethod
    def draw(self, vis: meshcat.Visualizer) -> None:
        """Send the scene's objects and its looping animation to ``vis``."""

    @abstractmethod
    def _extent_xz(self) -> Box:
        """The x-z box the motion sweeps, in the viewer's axes [m]."""

    @abstractmethod
    def _seek_times_s(self) -> NDArray[np.float64]:
        """The frames' times for the page's seek script [s], from 0."""

    def legend_box_m(self) -> Box | None:
        """The legend's x-z rectangle ``(lo, hi)`` in the viewer's axes [m] (None: no legend),
        to the right of the motion and centred on it."""
        if self.spring_force_N is None:
            return None
        lo, hi = self._extent_xz()
        height = self.LEGEND_HEIGHT * (hi[1] - lo[1])
        width = height * LEGEND_PX[0] / LEGEND_PX[1]
        x0 = hi[0] + self.LEGEND_GAP_M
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

    def static_html(self) -> str:
        """The self-contained page: meshcat's ``static_html`` plus a frame-seeking script."""
        with LiveViewer.start() as viewer, answers_in_time():
            self.draw(viewer.vis)
            html = viewer.vis.static_html()
        return with_seek_script(html, self._seek_times_s())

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
