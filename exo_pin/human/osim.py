"""An OpenSim 4 model as a Pinocchio model, seen through OpenSim's coordinates.

``load_osim`` reads a ``.osim`` file (:mod:`exo_pin.human.osim_xml`), builds a ``pin.Model``
(:mod:`exo_pin.human.osim_model`) and returns a :class:`HumanModel` whose inputs and outputs are
OpenSim's coordinates, speeds and generalized forces, in OpenSim's multibody-tree order (the order
of the columns the InverseDynamicsTool writes). The coupling map ``q_pin = f(q)`` gives
``v_pin = J v`` and ``a_pin = J a + J̇ v``; generalized forces come back as ``τ = Jᵀ τ_pin``.

Supported: ``Ground``, ``Body``, ``PhysicalOffsetFrame`` (in joints, bodies, ground or the
ComponentSet; chains of them), ``WeldJoint``, ``PinJoint``, ``SliderJoint``, ``UniversalJoint``,
``BallJoint``, ``FreeJoint``, ``CustomJoint`` (any axes, one coordinate per TransformAxis), the
functions of :mod:`exo_pin.human.osim_functions`, and ``CoordinateCouplerConstraint`` (read,
exposed as ``couplers``; ID ignores constraints as OpenSim does). Forces: excluded as the ID tool
would (``exclude``), actuators without a controller (zero in inverse dynamics), and the passive
elements of :mod:`exo_pin.human.passive_forces` (``HumanModel.passive``). Not supported (clear
errors): reversed joints, closed loops, other joint, function, constraint, force or component
types, OpenSim 3 files.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from exo_pin.errors import OsimModelError, ParameterError
from exo_pin.human.joint_map import joint_index_map
from exo_pin.human.osim_functions import value_d1_d2
from exo_pin.human.osim_model import BuiltModel, RotationMap, ScalarMap, build_model, frame_in_body
from exo_pin.human.osim_xml import CoordinateCoupler, HumanCoordinate, OsimDocument, read_osim
from exo_pin.human.tree_dynamics import batched_tree, poses_batched, rnea_batched

from .passive_xml import BoundFrame, BushingForce, PassiveForces, PathSpring, PointToPointSpring

__all__ = ["HumanCoordinate", "HumanModel", "PointLoad", "load_osim"]


@dataclass(frozen=True)
class PointLoad:
    """A force [N] applied at a point [m] of a body, plus a torque [N·m]; all in ground."""

    body: str
    force: np.ndarray
    point: np.ndarray
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class HumanModel:
    """A wearer's model: the pin.Model, OpenSim's coordinates and the map between them."""

    path: Path
    name: str
    model: pin.Model
    coordinates: tuple[HumanCoordinate, ...]
    body_frame: dict[str, int]
    total_mass: float
    gravity: np.ndarray
    ignored: tuple[str, ...]
    couplers: tuple[CoordinateCoupler, ...]
    scalar_maps: tuple[ScalarMap, ...]
    rotation_maps: tuple[RotationMap, ...]
    data: pin.Data = field(repr=False, compare=False)
    passive: PassiveForces = field(default_factory=PassiveForces)
    child_bodies: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Each body's child bodies through the model's joints (welded ones included)."""

    @property
    def n(self) -> int:
        """Number of OpenSim coordinates."""
        return len(self.coordinates)

    def index(self, name: str) -> int:
        """Position of coordinate ``name`` in :attr:`coordinates`."""
        for i, c in enumerate(self.coordinates):
            if c.name == name:
                return i
        raise ParameterError(
            f"{self.path}: no coordinate '{name}'; the model has "
            f"{', '.join(c.name for c in self.coordinates)}"
        )

    # -- the coupling map ---------------------------------------------------------------------
    def _frames(self, x: np.ndarray, what: str, frames: int | None = None) -> np.ndarray:
        """``x`` as a (T, n) float array; ParameterError naming the shape otherwise."""
        arr = np.asarray(x, dtype=float)
        arr = arr.reshape(1, -1) if arr.ndim == 1 else arr
        if arr.ndim != 2 or arr.shape[1] != self.n or (frames is not None and len(arr) != frames):
            raise ParameterError(
                f"{what} must have {self.n} columns (one per coordinate of {self.path.name})"
                f"{'' if frames is None else f' and {frames} rows'}, got shape {np.shape(x)}"
            )
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{what} holds NaN or infinite values")
        return arr

    def pin_states(
        self, Q: np.ndarray, V: np.ndarray | None = None, A: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Over T frames: (Q_pin (T, nq), V_pin (T, nv), A_pin (T, nv), J (T, nv, n))."""
        Q = self._frames(Q, "q")
        T = Q.shape[0]
        V = self._frames(V, "v", T) if V is not None else np.zeros_like(Q)
        A = self._frames(A, "a", T) if A is not None else np.zeros_like(Q)
        m = self.model
        Qp = np.tile(pin.neutral(m), (T, 1))
        Vp = np.zeros((T, m.nv))
        Ap = np.zeros((T, m.nv))
        J = np.zeros((T, m.nv, self.n))
        for s in self.scalar_maps:
            x, xd, xdd = Q[:, s.coordinate], V[:, s.coordinate], A[:, s.coordinate]
            if s.identity:
                Qp[:, s.iq], Vp[:, s.iv], Ap[:, s.iv] = x, xd, xdd
                J[:, s.iv, s.coordinate] = 1.0
                continue
            f0, d1, d2 = value_d1_d2(s.function, x)
            Qp[:, s.iq] = f0
            Vp[:, s.iv] = d1 * xd
            Ap[:, s.iv] = d1 * xdd + d2 * xd * xd
            J[:, s.iv, s.coordinate] = d1
        for r in self.rotation_maps:
            c = list(r.coordinates)
            R = Rotation.from_euler("XYZ", Q[:, c[:3]])
            Rt = np.transpose(R.as_matrix(), (0, 2, 1))
            w_m = np.einsum("tij,tj->ti", Rt, V[:, c[:3]])
            dw_m = np.einsum("tij,tj->ti", Rt, A[:, c[:3]])
            if r.kind == "ball":
                Qp[:, r.iq : r.iq + 4] = R.as_quat()
                Vp[:, r.iv : r.iv + 3], Ap[:, r.iv : r.iv + 3] = w_m, dw_m
                J[:, r.iv : r.iv + 3, c[0] : c[0] + 3] = Rt
                continue
            v_m = np.einsum("tij,tj->ti", Rt, V[:, c[3:]])
            Qp[:, r.iq : r.iq + 3] = Q[:, c[3:]]
            Qp[:, r.iq + 3 : r.iq + 7] = R.as_quat()
            Vp[:, r.iv : r.iv + 3], Vp[:, r.iv + 3 : r.iv + 6] = v_m, w_m
            Ap[:, r.iv : r.iv + 3] = np.einsum("tij,tj->ti", Rt, A[:, c[3:]]) - np.cross(w_m, v_m)
            Ap[:, r.iv + 3 : r.iv + 6] = dw_m
            J[:, r.iv : r.iv + 3, c[3] : c[3] + 3] = Rt
            J[:, r.iv + 3 : r.iv + 6, c[0] : c[0] + 3] = Rt
        return Qp, Vp, Ap, J

    def pin_state(
        self, q: np.ndarray, v: np.ndarray | None = None, a: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One frame: (q_pin, v_pin = J v, a_pin = J a + J̇ v, J (nv, n))."""
        Qp, Vp, Ap, J = self.pin_states(q, v, a)
        return Qp[0], Vp[0], Ap[0], J[0]

    def pin_state_into(
        self,
        model: pin.Model,
        q: np.ndarray,
        v: np.ndarray | None = None,
        a: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Like :meth:`pin_state` for a model holding the human joints by name plus extras.

        The extra joints are left at their neutral configuration and zero velocity; J has
        ``model.nv`` rows.
        """
        Q, V, A, J = self.pin_states_into(model, q, v, a)
        return Q[0], V[0], A[0], J[0]

    def pin_states_into(
        self,
        model: pin.Model,
        Q: np.ndarray,
        V: np.ndarray | None = None,
        A: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`pin_states` over T frames for a model holding the human joints by name plus
        extras (left neutral, at rest): ``(Q (T, nq), V (T, nv), A (T, nv), J (T, nv, n))``."""
        Qh, Vh, Ah, Jh = self.pin_states(Q, V, A)
        dq, sq, dv, sv = joint_index_map(self.model, model, self.path.name)
        T = Qh.shape[0]
        Qx = np.tile(pin.neutral(model), (T, 1))
        Vx, Ax = np.zeros((T, model.nv)), np.zeros((T, model.nv))
        Jx = np.zeros((T, model.nv, self.n))
        Qx[:, dq] = Qh[:, sq]
        Vx[:, dv], Ax[:, dv], Jx[:, dv] = Vh[:, sv], Ah[:, sv], Jh[:, sv]
        return Qx, Vx, Ax, Jx

    # -- kinematics and dynamics ----------------------------------------------------------------
    def body_placements(self, q: np.ndarray) -> dict[str, pin.SE3]:
        """Every body's pose in ground at coordinates ``q``."""
        qp = self.pin_state(q)[0]
        pin.framesForwardKinematics(self.model, self.data, qp)
        return {b: self.data.oMf[f].copy() for b, f in self.body_frame.items()}

    def body_poses(
        self, Q: np.ndarray, bodies: Sequence[str]
    ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Over T frames, the pose in ground of each of ``bodies``: (R (T, 3, 3), p (T, 3))."""
        unknown = [b for b in bodies if b not in self.body_frame]
        if unknown:
            raise ParameterError(f"{self.path.name} has no bodies {unknown}")
        Qp = self.pin_states(Q)[0]
        m, d = self.model, self.data
        if (tb := batched_tree(m)) is not None:  # all frames at once
            return poses_batched(tb, Qp, {b: self.body_frame[b] for b in bodies})
        out = {b: (np.empty((len(Qp), 3, 3)), np.empty((len(Qp), 3))) for b in bodies}
        for t, qp in enumerate(Qp):
            pin.forwardKinematics(m, d, qp)
            for b in bodies:
                fid = self.body_frame[b]
                X = pin.updateFramePlacement(m, d, fid)
                out[b][0][t], out[b][1][t] = X.rotation, X.translation
        return out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The (n, n) mass matrix in OpenSim's coordinates, Jᵀ M_pin J."""
        qp, _, _, J = self.pin_state(q)
        M = pin.crba(self.model, self.data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        return J.T @ M @ J

    def inverse_dynamics(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        loads: Sequence[PointLoad] = (),
    ) -> np.ndarray:
        """Generalized forces (n,) [N·m or N], gravity and the external ``loads`` included."""
        return self.inverse_dynamics_trajectory(q, v, a, [loads])[0]

    def _world_wrenches(
        self, loads_per_frame: Sequence[Sequence[PointLoad]] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The loads as (frame, pin joint, wrench [f, n] about the ground origin), summed per
        (frame, joint) and sorted by frame."""
        if not loads_per_frame:
            return np.zeros(0, int), np.zeros(0, int), np.zeros((0, 6))
        joint_of = {b: self.model.frames[f].parentJoint for b, f in self.body_frame.items()}
        rows, fpt = [], []
        for t, loads in enumerate(loads_per_frame):
            for ld in loads:
                if ld.body not in joint_of:
                    raise ParameterError(
                        f"a load is applied to body '{ld.body}', which {self.path.name} does "
                        f"not have (bodies: {', '.join(sorted(joint_of))})"
                    )
                rows.append((t, joint_of[ld.body]))
                fpt.append(np.concatenate([ld.force, ld.point, ld.torque]))
        if not rows:
            return np.zeros(0, int), np.zeros(0, int), np.zeros((0, 6))
        key = np.array(rows, dtype=int)
        v = np.asarray(fpt, dtype=float).reshape(-1, 9)
        w = np.hstack([v[:, :3], v[:, 6:] + np.cross(v[:, 3:6], v[:, :3])])
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        summed = np.zeros((len(uniq), 6))
        np.add.at(summed, inv.ravel(), w)
        return uniq[:, 0], uniq[:, 1], summed

    def inverse_dynamics_trajectory(
        self,
        Q: np.ndarray,
        V: np.ndarray,
        A: np.ndarray,
        loads_per_frame: Sequence[Sequence[PointLoad]] | None = None,
    ) -> np.ndarray:
        """Generalized forces (T, n) over T frames; ``loads_per_frame[t]`` are frame t's loads."""
        Qp, Vp, Ap, J = self.pin_states(Q, V, A)
        T = Qp.shape[0]
        if loads_per_frame is not None and len(loads_per_frame) != T:
            raise ParameterError(
                f"loads_per_frame has {len(loads_per_frame)} entries for " f"{T} frames"
            )
        m, d = self.model, self.data
        tau_pin = np.empty((T, m.nv))
        frames, joints, wrench = self._world_wrenches(loads_per_frame)
        if (tb := batched_tree(m)) is not None:  # all frames at once
            tau_pin = rnea_batched(tb, Qp, Vp, Ap, frames, joints, wrench)
            return np.einsum("tvn,tv->tn", J, tau_pin)
        fext = pin.StdVec_Force()
        for _ in range(m.njoints):
            fext.append(pin.Force.Zero())
        zero = pin.Force.Zero()
        bounds = np.searchsorted(frames, np.arange(T + 1)).tolist()
        jl = joints.tolist()
        for t in range(T):
            k0, k1 = bounds[t], bounds[t + 1]
            if k0 == k1:
                tau_pin[t] = pin.rnea(m, d, Qp[t], Vp[t], Ap[t])
                continue
            pin.forwardKinematics(m, d, Qp[t])
            for k in range(k0, k1):
                fext[jl[k]] = d.oMi[jl[k]].actInv(pin.Force(wrench[k]))
            tau_pin[t] = pin.rnea(m, d, Qp[t], Vp[t], Ap[t], fext)
            for k in range(k0, k1):
                fext[jl[k]] = zero
        return np.einsum("tvn,tv->tn", J, tau_pin)


def load_osim(
    path: str | Path, exclude: Sequence[str] = ("Muscles",), root: ET.Element | None = None
) -> HumanModel:
    """Read an OpenSim 4 model.

    Args:
        path: the ``.osim`` file.
        exclude: forces left out of the dynamics, as the ID tool's ``forces_to_exclude``: the
            keywords ``Muscles``, ``Actuators``, ``All`` (any case), ForceSet group names or
            force names. Any other force raises :class:`~exo_pin.errors.OsimModelError`.
        root: the file's XML, when the caller has parsed it already (one parse for the model
            and, e.g., its markers).

    Raises:
        OsimModelError: unreadable file, OpenSim 3 file, unknown or unsupported element.
    """
    doc = read_osim(path, (exclude,) if isinstance(exclude, str) else tuple(exclude), root)
    built: BuiltModel = build_model(doc)
    names = {c.name for c in built.coordinates}
    for e in doc.passive:
        coordinate = getattr(e, "coordinate", None)
        if coordinate is not None and coordinate not in names:
            raise OsimModelError(
                doc.path,
                f"ForceSet: {type(e).__name__} {e.name} <coordinate>",
                f"'{coordinate}' is not a coordinate of the model "
                f"(its coordinates: {', '.join(sorted(names))})",
            )
    return HumanModel(
        path=doc.path,
        name=doc.name,
        model=built.model,
        coordinates=built.coordinates,
        body_frame=built.body_frame,
        total_mass=float(sum(b.mass for b in doc.bodies)),
        gravity=np.asarray(doc.gravity, float),
        ignored=doc.ignored,
        couplers=doc.couplers,
        scalar_maps=built.scalar_maps,
        rotation_maps=built.rotation_maps,
        data=built.model.createData(),
        passive=_bind_passive(doc, built),
        child_bodies=_child_bodies(doc),
    )


def _child_bodies(doc: OsimDocument) -> dict[str, tuple[str, ...]]:
    out: dict[str, list[str]] = {}
    for j in doc.joints:
        parent = frame_in_body(doc, j.parent_frame)[0]
        out.setdefault(parent, []).append(frame_in_body(doc, j.child_frame)[0])
    return {b: tuple(c) for b, c in out.items()}


def _bind_passive(doc: OsimDocument, built: BuiltModel) -> PassiveForces:
    """The passive elements with their frames placed on the pin model's bodies."""
    frames: dict[str, BoundFrame] = {}
    coordinates = {c.name for c in built.coordinates}
    for e in doc.passive:
        if isinstance(e, PathSpring):
            for pt in e.points:
                if pt.body != "ground" and pt.body not in built.body_frame:
                    raise OsimModelError(
                        doc.path,
                        f"ForceSet: PathSpring {e.name}: {pt.kind} {pt.name}",
                        f"is on body '{pt.body}', which the model does not have",
                    )
                if pt.coordinate is not None and pt.coordinate not in coordinates:
                    raise OsimModelError(
                        doc.path,
                        f"ForceSet: PathSpring {e.name}: {pt.kind} {pt.name}",
                        f"depends on coordinate '{pt.coordinate}', which the model does not have",
                    )
        if not isinstance(e, PointToPointSpring | BushingForce):
            continue
        for ref in (e.frame1, e.frame2):
            if ref not in frames:
                body, x = frame_in_body(doc, ref)
                fid = built.body_frame.get(body, 0)
                joint = built.model.frames[fid].parentJoint if body != "ground" else 0
                frames[ref] = BoundFrame(ref, body, fid, joint, x)
        if frames[e.frame1].body == frames[e.frame2].body:
            raise OsimModelError(
                doc.path,
                f"ForceSet: {type(e).__name__} {e.name}",
                f"both of its frames are on the body '{frames[e.frame1].body}', which OpenSim "
                "does not permit",
            )
    return PassiveForces(doc.passive, frames)
