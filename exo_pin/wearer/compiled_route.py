"""The wearer route compiled: the device following the wearer, the added load and the wearer's
moments of every frame in one generated C function.

The same quantities as :func:`~exo_pin.wearer.motion.follow`,
:func:`~exo_pin.wearer.loads.added_wrench`, :func:`~exo_pin.wearer.loads.augment` and
:func:`~exo_pin.wearer.inverse.wearer_moments` (the NumPy route), by a second route: the combined
tree's kinematics and RNEA in CasADi ``SX`` (:mod:`exo_pin.symbolic`), the pins' constraint
Jacobian ``C = ∂c/∂q`` and drift ``Ċ·v`` by automatic differentiation of ``c(q) = Pᵀ·R_bᵀ·
(p_device − p_body)`` (not by the closed formulas of :mod:`~exo_pin.wearer.motion`), the closure
in the same closed form, and the velocity, acceleration and pin-reaction solves as symbolic
linear solves. Per frame it returns the passive joints' motion, the added bodies' wrench, the
wearer's generalized forces through the pins without a spring and their slope per newton of CS
force per side (the moments are affine in the CS forces), so that springs, clutches and end stops
cost nothing more.

The function is generated for a chunk of frames (``Function.map``), compiled once per model to
C (:func:`~exo_pin.symbolic.codegen.compile_function`, cached on disk) and evaluated chunk by
chunk through CasADi's buffer interface, which reads and writes the NumPy arrays in place.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..dynamics.spring import SpringLaw
from ..errors import ParameterError, WearerError
from ..human.osim import PointLoad
from ..symbolic.codegen import bind_buffer, compile_function
from .device import WearerModel
from .inverse import WearerMoments, end_stop_forces
from .loads import CONTACT_N, _vertical_axis
from .motion import WearerMotion, follow
from .route_symbolic import RouteLayout, route_function

__all__ = ["CompiledRoute", "RouteInput", "RouteResult", "load_bodies", "prepared_route"]

Array = NDArray[np.float64]

CHUNK = 32
"""Frames per call of the compiled function (the last chunk is padded)."""


@dataclass(frozen=True)
class RouteInput:
    """A trial made ready for the route: everything that does not depend on the device, so that
    one preparation serves every design, load and spring on the same combined layout.

    Attributes:
        time_s: ``(T,)`` [s]; coords_q, coords_v, coords_a: the wearer's coordinates
            (OpenSim order) ``(T, n)``.
        q, v, a: the combined model's states with the human's joints set (the passive joints'
            entries still neutral) ``(T, nq|nv)``; coupling: ``v_pin = J·v`` ``(T, nv, n)``.
        wrenches: ``(T, 6·loads)`` each load body's measured wrench about the ground origin.
        shares: ``(T, loads)`` each load body's share of the added bodies' wrench.
        source: where the motion comes from (for errors).
        made_from: the arrays it was made from (:func:`prepared_route` reuses it only for the
            very same objects).
    """

    time_s: Array
    coords_q: Array
    coords_v: Array
    coords_a: Array
    q: Array
    v: Array
    a: Array
    coupling: Array
    wrenches: Array
    shares: Array
    source: str = "the motion"
    made_from: tuple[object, ...] = field(default=(), repr=False, compare=False)


@dataclass(frozen=True)
class RouteResult:
    """The route's outputs over ``T`` frames, for every spring at once (the moments are affine
    in the CS forces).

    Attributes:
        motion: the combined model's motion (:class:`~exo_pin.wearer.motion.WearerMotion`,
            its kinematics computed when a consumer needs them).
        added_wrench: ``(T, 6)`` the added bodies' wrench about the ground origin [N, N·m].
        u_base: ``(T, n)`` the wearer's generalized forces without a CS force [N·m or N].
        u_slope: ``{side: (T, n)}`` their change per newton of that side's CS force.
        pin_base, pin_slope: the same for the pin reactions λ ``(T, 4·sides)`` [N].
    """

    motion: WearerMotion
    added_wrench: Array
    u_base: Array
    u_slope: dict[str, Array]
    pin_base: Array
    pin_slope: dict[str, Array]

    def moments(
        self,
        wm: WearerModel,
        spring: dict[str, SpringLaw] | None = None,
        *,
        forces: dict[str, Array] | None = None,
    ) -> WearerMoments:
        """The wearer's moments with ``spring`` (or the CS ``forces`` per side, as
        :func:`~exo_pin.wearer.inverse.wearer_moments`), the end stops of ``wm`` included."""
        T = len(self.motion.time_s)
        stops = end_stop_forces(wm, self.motion)
        u, lam = self.u_base.copy(), self.pin_base.copy()
        F = {s: np.zeros(T) for s in wm.legs}
        for s in wm.legs:
            if forces is not None and s in forces:
                F[s] = np.asarray(forces[s], dtype=float).reshape(T)
            elif spring is not None and s in spring:
                F[s] = np.asarray(spring[s].force(self.motion.cs_length_m[s]), dtype=float)
            f = F[s] + stops.get(s, 0.0)
            u += f[:, None] * self.u_slope[s]
            lam += f[:, None] * self.pin_slope[s]
        return WearerMoments(u=u, pin_forces=lam, spring_force_N=F, stop_force_N=stops)


_FUNCTIONS: dict[str, tuple[ca.Function, tuple[int, ...], tuple[int, ...]]] = {}
"""The compiled functions of this process and their parts' sizes (in, out), by layout."""


class CompiledRoute:
    """The route of one combined model, compiled (see the module text).

    Args:
        wm: the combined model (with or without device legs).
        load_bodies: the bodies that carry ground loads (the feet; any others pass unchanged).
        cache_dir: where the compiled library is kept (default: the user cache).
        progress: told when the function is built and compiled (the first time per layout).

    Raises:
        WearerError: the combined model is not the human's joints followed by the device's (as
            :func:`~exo_pin.wearer.device.build_wearer` makes it).
    """

    def __init__(
        self,
        wm: WearerModel,
        load_bodies: Sequence[str],
        cache_dir: str | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        model = wm.model
        self.wm = wm
        self.load_bodies = tuple(load_bodies)
        body_frame = wm.human.body_frame
        self._load_joints = tuple(
            int(model.frames[body_frame[b]].parentJoint) for b in self.load_bodies
        )
        self._pas = np.asarray(wm.passive_idx, dtype=np.intp)
        layout = RouteLayout(wm, self._load_joints)
        self.key = layout.key
        self.parameters = layout.numbers(wm)
        hit = _FUNCTIONS.get(layout.key)
        if hit is None:
            if progress is not None:
                progress("building the compiled wearer route (once per model layout; the C "
                         "library is cached in the user cache folder)")  # fmt: skip
            one, sizes_in, sizes_out = route_function(wm, layout)
            mapped = one.map("wearer_route_map", "serial", CHUNK, [1], [])
            hit = _FUNCTIONS[layout.key] = (
                compile_function(mapped, cache_dir=cache_dir).function,
                sizes_in,
                sizes_out,
            )
        self.function, self._sizes_in, self._sizes_out = hit
        self._buffer, self._trigger = self.function.buffer()
        bind_buffer(self._buffer, 1, self.parameters)

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self, inputs: list[Array]) -> list[Array]:
        """Every frame of ``inputs`` (each ``(T, k)``) through the compiled chunks: the parts
        packed in one array each way, so that a chunk binds two buffers."""
        T = inputs[0].shape[0]
        n_chunks = -(-T // CHUNK)
        frames = np.empty((n_chunks * CHUNK, sum(self._sizes_in)))
        at = np.cumsum((0, *self._sizes_in))
        for x, lo, hi in zip(inputs, at[:-1], at[1:], strict=True):
            frames[:T, lo:hi] = x.reshape(T, hi - lo)
        if T < n_chunks * CHUNK:
            frames[T:] = frames[T - 1] if T else 0.0  # a repeated frame keeps the padding finite
        out = np.empty((n_chunks * CHUNK, sum(self._sizes_out)))
        for c in range(n_chunks):  # each chunk's rows are contiguous: read and written in place
            rows = slice(c * CHUNK, (c + 1) * CHUNK)
            bind_buffer(self._buffer, 0, frames[rows])
            bind_buffer(self._buffer, 0, out[rows], result=True)
            self._trigger()
        at = np.cumsum((0, *self._sizes_out))
        return [out[:T, lo:hi] for lo, hi in pairwise(at)]

    def prepare(
        self,
        time_s: Array,
        coords_q: Array,
        coords_v: Array,
        coords_a: Array,
        loads: Sequence[Sequence[PointLoad]],
        *,
        source: str = "the motion",
    ) -> RouteInput:
        """A trial (the wearer's coordinates in OpenSim order, the measured loads per frame)
        made ready for :meth:`run`."""
        T = len(time_s)
        Q, V, A, J = self.wm.human.pin_states_into(self.wm.model, coords_q, coords_v, coords_a)
        fl, share = self._load_arrays(loads, T)
        return RouteInput(
            time_s=np.asarray(time_s, float), coords_q=np.asarray(coords_q, float),
            coords_v=np.asarray(coords_v, float), coords_a=np.asarray(coords_a, float),
            q=Q, v=V, a=A, coupling=J, wrenches=fl, shares=share, source=source,
            made_from=(time_s, coords_q, coords_v, coords_a, loads),
        )  # fmt: skip

    def run(self, inp: RouteInput, *, stroke_check: bool = True) -> RouteResult:
        """The route over the frames of ``inp``.

        Raises:
            WearerError: at a frame where a rear chain cannot close (or, with
                ``stroke_check``, a CS would leave its stroke), as
                :func:`~exo_pin.wearer.motion.follow` words it.
        """
        wm, model = self.wm, self.wm.model
        hm = wm.human
        T, nv, npas = len(inp.time_s), model.nv, len(self._pas)
        if inp.q.shape[1] != model.nq or inp.wrenches.shape[1] != self._sizes_in[3]:
            raise ParameterError("the prepared trial was made for another combined model")
        outs = self._evaluate([inp.q, inp.v, inp.a, inp.wrenches, inp.shares, inp.coupling])
        qp, vp, ap, gap, W, u_base, lam0, us, rl, Cv = outs
        sides = list(wm.legs)
        L = {s: qp[:, 4 * k + 3].copy() for k, s in enumerate(sides)}
        bad = ~np.all(np.isfinite(qp), axis=1)
        if stroke_check:
            for s, leg in wm.legs.items():
                lo, hi = leg.lengths["l7"], leg.lengths["l6"] + leg.lengths["l7"]
                bad |= ~((lo - 1e-12 <= L[s]) & (L[s] <= hi + 1e-12))
        if bad.any():  # the NumPy route names the frame, the side and what to do
            follow(wm, inp.time_s, inp.coords_q, inp.coords_v, inp.coords_a,
                   source=inp.source, stroke_check=stroke_check)  # fmt: skip
            raise WearerError(f"the rear chain cannot follow {inp.source}")
        Q, V, A = inp.q.copy(), inp.v.copy(), inp.a.copy()
        Q[:, self._pas], V[:, self._pas], A[:, self._pas] = qp, vp, ap
        J = inp.coupling
        nc = 4 * len(sides)
        C = Cv.reshape(T, nc, nv) if sides else np.zeros((T, 0, nv))
        motion = WearerMotion(
            time_s=inp.time_s, q=Q, v=V, a=A, coords_q=inp.coords_q, coords_v=inp.coords_v,
            coords_a=inp.coords_a, cs_length_m=L,
            cs_rate_m_s={s: vp[:, 4 * k + 3].copy() for k, s in enumerate(sides)},
            residual_m=float(np.max(np.abs(gap), initial=0.0)), constraint_jacobians=C,
            coupling=J,
        )  # fmt: skip
        if hm.passive:  # the model's own passive elements act on the wearer, as in its ID
            from ..human.passive_forces import passive_generalized_forces

            u_base = u_base - passive_generalized_forces(hm, inp.coords_q, inp.coords_v)
        n = hm.n
        slope = {s: us[:, k * n : (k + 1) * n] for k, s in enumerate(sides)}
        return RouteResult(
            motion=motion, added_wrench=W, u_base=u_base, u_slope=slope,
            pin_base=lam0, pin_slope={s: rl[:, k * npas : (k + 1) * npas]
                                      for k, s in enumerate(sides)},
        )  # fmt: skip

    def _load_arrays(self, loads: Sequence[Sequence[PointLoad]], T: int) -> tuple[Array, Array]:
        """Per frame, each load body's measured wrench about the ground origin (force, moment;
        as :func:`~exo_pin.wearer.inverse.external_wrenches`) and its share of the added
        wrench (as :func:`~exo_pin.wearer.loads.augment`: in proportion to the measured
        vertical force of the feet carrying more than ``CONTACT_N``)."""
        col = {b: k for k, b in enumerate(self.load_bodies)}
        flat = [ld for frame in loads for ld in frame]
        nl = len(self.load_bodies)
        fl = np.zeros((T, max(nl, 1), 6))
        vert = np.zeros((T, max(nl, 1)))
        if flat:
            unknown = sorted({ld.body for ld in flat} - set(col))
            if unknown:
                raise ParameterError(
                    f"loads on {unknown}, which this compiled route was not built for "
                    f"(its load bodies: {list(self.load_bodies)})"
                )
            at = (
                np.repeat(np.arange(len(loads)), [len(frame) for frame in loads]),
                np.array([col[ld.body] for ld in flat]),
            )
            f = np.array([ld.force for ld in flat], dtype=float)
            p = np.array([ld.point for ld in flat], dtype=float)
            t = np.array([ld.torque for ld in flat], dtype=float)
            wrench = np.concatenate([f, t + np.cross(p, f)], axis=1)
            up = _vertical_axis(np.asarray(self.wm.human.gravity))
            feet = [col[b] for b in {sm.foot for sm in self.wm.mount.sides.values()} if b in col]
            fz = np.where(np.isin(at[1], feet), np.maximum(f[:, up], 0.0), 0.0)
            fz = np.where(fz < CONTACT_N, 0.0, fz)  # a plate's threshold, as augment's
            cell = at[0] * max(nl, 1) + at[1]
            if np.unique(cell).size == cell.size:  # one load per body and frame: the usual
                fl[at], vert[at] = wrench, fz
            else:  # several plates under one body: summed
                np.add.at(fl, at, wrench)
                np.add.at(vert, at, fz)
        total = vert.sum(axis=1, keepdims=True)
        share = np.divide(vert, total, out=np.zeros_like(vert), where=total > 0.0)
        return fl[:, :nl].reshape(T, -1), share


def load_bodies(loads: Sequence[Sequence[PointLoad]]) -> list[str]:
    """The bodies that carry a load at some frame."""
    return sorted({ld.body for frame in loads for ld in frame})


def prepared_route(
    wm: WearerModel,
    time_s: Array,
    coords_q: Array,
    coords_v: Array,
    coords_a: Array,
    loads: Sequence[Sequence[PointLoad]],
    prepared: dict[str, RouteInput],
    *,
    source: str = "the motion",
    progress: Callable[[str], None] | None = None,
) -> tuple[CompiledRoute, RouteInput]:
    """The compiled route of ``wm`` and the trial prepared for it, prepared once per layout
    (``prepared`` keeps them across the designs of a loop)."""
    route = CompiledRoute(wm, load_bodies(loads), progress=progress)
    inp = prepared.get(route.key)
    sources = (time_s, coords_q, coords_v, coords_a, loads)
    if (
        inp is None
        or len(inp.made_from) != 5
        or any(a is not b for a, b in zip(inp.made_from, sources, strict=True))
    ):
        inp = prepared[route.key] = route.prepare(
            time_s, coords_q, coords_v, coords_a, loads, source=source
        )
    return route, inp
