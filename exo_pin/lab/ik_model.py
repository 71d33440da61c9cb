"""The kinematics inverse kinematics needs, fast: markers and their Jacobians over coordinates.

:class:`MarkerKinematics` places the model's markers at OpenSim coordinates ``q`` for many
frames at once and gives ``∂p/∂q`` through the coupling map ``q_pin = f(q)`` (joints whose axes
are functions of a coordinate, e.g. a knee's translations). From :data:`TREE_FRAMES` frames on,
the joints are placed for all frames together (:class:`~exo_pin.dynamics.tree_batch.TreeBatch`,
NumPy over the joints), below that by Pinocchio frame by frame. Each coordinate's dofs form a
group whose motion (the velocity at the world origin and the angular velocity, per unit rate
of the coordinate) moves a marker at ``p`` with ``v + ω × p``; :meth:`MarkerKinematics.gradient`
gives ``Jᵀ (s e)`` from the same motions without forming ``J``, and
:attr:`MarkerKinematics.hessians` the cost's Hessians (:mod:`exo_pin.lab.ik_hessian`, from the
placement's joints and motions and the map's second derivatives). The map is evaluated per
coordinate (:mod:`exo_pin.lab.ik_functions`; equal splines of two coordinates at once), not
through :meth:`HumanModel.pin_states` (built for whole trajectories, ~1 ms a call). The tests
compare positions and Jacobians with Pinocchio's, frame by frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..dynamics.tree_batch import TreeBatch
from ..errors import OsimModelError, ParameterError
from ..human.osim import HumanModel
from .ik_functions import function_key, scalar_function, vector_function
from .ik_hessian import FrameSums, MarkerHessians
from .markers import ModelMarker

__all__ = ["MarkerKinematics", "Placement"]

TREE_FRAMES = 12
"""From this many frames on, the kinematics of all frames at once (NumPy over the joints) is
faster than Pinocchio frame by frame."""


class Placement(NamedTuple):
    """:meth:`MarkerKinematics.placed` at T frames.

    Attributes:
        P: (T, M, 3) marker positions [m].
        motion: (T, 6, G) each dof group's motion per unit rate of its coordinate (or None).
        dofs: (T, 6, D) each mapped dof's motion per unit rate of the dof (or None).
        slopes, bends: (T, D) ``∂q_pin/∂q`` and ``∂²q_pin/∂q²`` of each mapped dof.
        R, o: (T, K, 3, 3), (T, K, 3) the orientations and origins of the markers' joints.
    """

    P: np.ndarray
    motion: np.ndarray | None
    dofs: np.ndarray | None = None
    slopes: np.ndarray | None = None
    bends: np.ndarray | None = None
    R: np.ndarray | None = None
    o: np.ndarray | None = None

    def take(self, frames: np.ndarray) -> Placement:
        """The placement at some of its frames (an index or a mask)."""
        return Placement(*(None if a is None else a[frames] for a in self))

    def hessians(self, hs: MarkerHessians, sums: FrameSums) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`MarkerHessians.at` here (the placement with motion)."""
        parts = (self.R, self.o, self.motion, self.dofs, self.slopes, self.bends)
        assert all(x is not None for x in parts)
        return hs.at(*parts, sums)  # type: ignore[arg-type]


class MarkerKinematics:
    """Positions (M, 3) [m] and Jacobians (M, 3, n) of ``markers`` at coordinates q (n,).

    Args:
        hm: the human model.
        markers: the markers to place (bodies of ``hm`` or ``ground``).
    """

    def __init__(self, hm: HumanModel, markers: Sequence[ModelMarker]) -> None:
        if hm.rotation_maps:
            joints = ", ".join(r.pin_joint for r in hm.rotation_maps)
            raise OsimModelError(
                hm.path,
                f"joints {joints}",
                "BallJoint/FreeJoint; inverse kinematics supports CustomJoint, PinJoint, "
                "SliderJoint, UniversalJoint and WeldJoint",
                hint="Model the joint as a CustomJoint with three rotation axes.",
            )
        self.hm = hm
        self.model = m = hm.model
        self.data = m.createData()
        self.n = hm.n
        # each marker in its body's parent joint's frame (ground: joint 0, the universe)
        self.location = np.array([mk.location for mk in markers], dtype=float).reshape(-1, 3)
        joint = np.zeros(len(markers), dtype=int)
        in_joint = self.location.copy()
        for k, mk in enumerate(markers):
            if mk.body != "ground":
                frame = m.frames[hm.body_frame[mk.body]]
                joint[k] = frame.parentJoint
                in_joint[k] = frame.placement.act(self.location[k])
        self._joints = sorted(set(joint.tolist()))
        self._slot = np.searchsorted(self._joints, joint)  # each marker's joint in _joints
        self._in_joint = in_joint
        try:
            self.tree: TreeBatch | None = TreeBatch.of(m)  # built once per model
        except ParameterError:  # a joint of more than one dof: Pinocchio frame by frame
            self.tree = None
        self._qp = pin.neutral(m)
        ident = [s for s in hm.scalar_maps if s.identity]
        self._id_iq = np.array([s.iq for s in ident], dtype=int)
        self._id_c = np.array([s.coordinate for s in ident], dtype=int)
        coupled = [s for s in hm.scalar_maps if not s.identity]
        self._funcs = [(s.iq, s.iv, s.coordinate, scalar_function(s.function)) for s in coupled]
        same: dict[object, list] = {}  # equal functions (a left and a right knee) evaluated once
        for sm in coupled:
            same.setdefault(function_key(sm.function), []).append(sm)
        self._funcs_vec = [
            (
                np.array([m.iq for m in ms]),
                np.array([m.iv for m in ms]),
                np.array([m.coordinate for m in ms]),
                vector_function(ms[0].function),
            )
            for ms in same.values()
        ]
        # the dofs' groups: one coordinate's dofs that move the same markers (a joint's chain)
        supports = [list(m.supports[j]) for j in range(m.njoints)]  # read once from Pinocchio
        moved = np.zeros((m.njoints, m.nv), dtype=bool)  # dof v moves what joint j carries
        for j in range(1, m.njoints):
            for sj in supports[j][1:]:
                jm = m.joints[sj]
                moved[j, jm.idx_v : jm.idx_v + jm.nv] = True
        moves = moved[joint]  # dof v moves marker k
        keys = sorted({(s.coordinate, moves[:, s.iv].tobytes()) for s in hm.scalar_maps})
        group = {key: g for g, key in enumerate(keys)}
        maps = sorted(hm.scalar_maps, key=lambda s: group[(s.coordinate, moves[:, s.iv].tobytes())])
        self._dofs = np.array([s.iv for s in maps], dtype=int)  # the dofs, group after group
        gof = [group[(s.coordinate, moves[:, s.iv].tobytes())] for s in maps]
        self._starts = np.searchsorted(gof, np.arange(len(keys)))  # each group's first dof
        self._gmask = np.array([moves[:, maps[s].iv] for s in self._starts]).T.astype(float)
        self._dof_group = np.eye(len(keys))[gof]  # (D, G): each dof's group
        gcoord = np.array([c for c, _ in keys], dtype=int)
        self._coords = np.unique(gcoord)  # the coordinates that move some dof
        self._cstarts = np.searchsorted(gcoord, self._coords)  # their first group
        self._plain = bool(np.array_equal(gcoord, np.arange(self.n)))  # a group a coordinate
        # the Hessians: which dof supports which (a dof of joint j supports those of the joints
        # j supports), which follow a function of their coordinate
        joint_of = {m.joints[j].idx_v: j for j in range(1, m.njoints) if m.joints[j].nv == 1}
        jd = [joint_of.get(int(d), -1) for d in self._dofs]
        self.hessians: MarkerHessians | None = None
        """The Hessians of the markers' cost (None: Gauss–Newton's ``JᵀJ`` from :meth:`batch`
        only)."""
        if -1 not in jd and len(markers):
            before = np.array([[a in supports[b] for b in jd] for a in jd], dtype=bool)
            curved = np.array([not s.identity for s in maps], dtype=bool)
            turning = np.array([not m.joints[j].shortname().startswith("JointModelP") for j in jd])
            hs = MarkerHessians(
                self._slot, in_joint, self._gmask, self._starts, before, gcoord, self.n, curved,
                turning,
            )  # fmt: skip
            self.hessians = hs if hs.known else None

    def placed(self, Q: np.ndarray, motion: bool = True) -> Placement:
        """Marker positions (T, M, 3) and, if ``motion``, each dof group's motion (T, 6, G):
        the velocity of the point at the world origin and the angular velocity per unit
        rate of its coordinate (the group's dofs' motions times their slopes, summed)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        T = len(Q)
        QP = np.tile(self._qp, (T, 1))
        QP[:, self._id_iq] = Q[:, self._id_c]
        slopes = np.ones((T, self.model.nv))  # ∂q_pin/∂q of each Pinocchio dof
        bends = np.zeros((T, self.model.nv))  # ∂²q_pin/∂q²
        if T <= 4:  # a frame or a few: the scalar functions are faster
            for t in range(T):
                for iq, iv, c, f in self._funcs:
                    QP[t, iq], slopes[t, iv], bends[t, iv] = f(float(Q[t, c]))
        else:
            for iqs, ivs, cs, fv in self._funcs_vec:
                v, d1, d2 = fv(Q[:, cs].ravel())
                QP[:, iqs], slopes[:, ivs] = v.reshape(T, -1), d1.reshape(T, -1)
                bends[:, ivs] = d2.reshape(T, -1)
        if self.tree is not None and T >= TREE_FRAMES:
            R, o, dof_motion = self._tree_poses(QP, motion)
        else:
            R, o, dof_motion = self._pinocchio_poses(QP, motion)
        Rs, loc = R[:, self._slot], self._in_joint  # (T, M, 3, 3), (M, 3)
        P = o[:, self._slot] + Rs[..., 0] * loc[:, None, 0]
        P += Rs[..., 1] * loc[:, None, 1]
        P += Rs[..., 2] * loc[:, None, 2]
        if dof_motion is None:
            return Placement(P, None)
        d = self._dofs
        dofs = dof_motion[:, :, d]
        Vg = (dofs * slopes[:, None, d]) @ self._dof_group
        return Placement(P, Vg, dofs, slopes[:, d], bends[:, d], R, o)

    def batch(
        self,
        Q: np.ndarray,
        jacobians: bool = True,
        columns: np.ndarray | None = None,
        scale: np.ndarray | None = None,
        placed: Placement | None = None,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Over T frames: marker positions (T, M, 3) [m] and ``∂p/∂q`` (T, M, 3, n) (or None).

        Args:
            Q: (T, n) coordinates [rad or m].
            jacobians: whether to compute ``∂p/∂q``.
            columns: only these coordinates' columns of ``∂p/∂q``, in this order.
            scale: (T, M) factors of each marker's rows of ``∂p/∂q`` (e.g. √weight).
            placed: :meth:`placed` at Q, when known.
        """
        P, Vg = (self.placed(Q, jacobians) if placed is None else placed)[:2]
        if Vg is None:
            return P, None
        T = len(P)
        G = self._gmask  # (M, G): whether the group moves the marker
        if self._plain and columns is not None:  # group c is coordinate c
            Vg, G = Vg[:, :, columns], G[:, columns]
        if self._plain and scale is not None:
            G, scale = G * scale[:, :, None], None  # (T, M, G)
        # a point p moves with v + ω × p
        v, w = Vg[:, None, :3], Vg[:, None, 3:]  # (T, 1, 3, G)
        px, py, pz = (P[:, :, k, None] for k in range(3))  # (T, M, 1)
        Jg = np.empty((T, len(self._slot), 3, G.shape[-1]))
        Jg[:, :, 0] = (v[:, :, 0] + w[:, :, 1] * pz - w[:, :, 2] * py) * G
        Jg[:, :, 1] = (v[:, :, 1] + w[:, :, 2] * px - w[:, :, 0] * pz) * G
        Jg[:, :, 2] = (v[:, :, 2] + w[:, :, 0] * py - w[:, :, 1] * px) * G
        if self._plain:
            return P, Jg
        J = np.zeros((*Jg.shape[:3], self.n))
        J[..., self._coords] = np.add.reduceat(Jg, self._cstarts, axis=3)
        J = J if columns is None else J[..., columns]
        return P, J if scale is None else J * scale[:, :, None, None]

    def gradient(
        self,
        Q: np.ndarray,
        measured: np.ndarray,
        s: np.ndarray,
        columns: np.ndarray,
        placed: Placement | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Half the weighted squared errors ``½ Σ sᵢ ‖pᵢ(q) − mᵢ‖²`` (T,) and their gradient
        over the coordinates ``columns`` (T, C), without the Jacobian: each coordinate's
        motion against the markers' weighted errors ``sᵢ eᵢ`` as forces at the markers
        (``Σ v·f + ω·(p × f)``).

        Args:
            Q: (T, n) coordinates [rad or m]; measured: (T, M, 3) [m]; s: (T, M) weights.
            placed: :meth:`placed` at Q, when known.
        """
        P, Vg = (self.placed(Q) if placed is None else placed)[:2]
        assert Vg is not None
        e = P - measured
        f = s[:, :, None] * e
        cost = 0.5 * np.einsum("tmk,tmk->t", f, e)
        wrench = np.empty((*f.shape[:2], 6))
        wrench[..., :3] = f
        wrench[..., 3] = P[..., 1] * f[..., 2] - P[..., 2] * f[..., 1]
        wrench[..., 4] = P[..., 2] * f[..., 0] - P[..., 0] * f[..., 2]
        wrench[..., 5] = P[..., 0] * f[..., 1] - P[..., 1] * f[..., 0]
        per_group = wrench.transpose(0, 2, 1) @ self._gmask  # (T, 6, G): the markers it moves
        g = np.einsum("txg,txg->tg", Vg, per_group)
        if not self._plain:
            full = np.zeros((len(g), self.n))
            full[:, self._coords] = np.add.reduceat(g, self._cstarts, axis=1)
            g = full
        return cost, g[:, columns]

    def _pinocchio_poses(
        self, QP: np.ndarray, jacobians: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The marker joints' orientations (T, K, 3, 3), origins (T, K, 3) and the dofs'
        motions (T, 6, nv) (linear at the world origin, angular; or None), one Pinocchio call
        per frame."""
        m, d = self.model, self.data
        H = np.empty((len(QP), len(self._joints), 4, 4))
        motions = np.empty((len(QP), 6, m.nv)) if jacobians else None
        for t, qp in enumerate(QP):
            if motions is not None:
                pin.computeJointJacobians(m, d, qp)
                motions[t] = d.J
            else:
                pin.forwardKinematics(m, d, qp)
            for k, j in enumerate(self._joints):
                H[t, k] = d.oMi[j].homogeneous
        return H[:, :, :3, :3], H[:, :, :3, 3], motions

    def _tree_poses(
        self, QP: np.ndarray, jacobians: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """As :meth:`_pinocchio_poses`, every frame at once (:class:`TreeBatch`)."""
        tree = self.tree
        assert tree is not None
        kin = tree.kinematics(QP)
        R, o = kin.R[:, self._joints], kin.p[:, self._joints]
        if not jacobians:
            return R, o, None
        w, p = kin.w[:, 1:], kin.p[:, 1:]  # (T, nj - 1, 3): each joint's axis and origin
        rev = tree.revolute[1:, None]
        motions = np.zeros((len(QP), 6, self.model.nv))
        cols = tree.idx_v[1:]
        pxw = np.empty_like(w)  # p × w: the velocity at the origin of a turn about the axis
        pxw[..., 0] = p[..., 1] * w[..., 2] - p[..., 2] * w[..., 1]
        pxw[..., 1] = p[..., 2] * w[..., 0] - p[..., 0] * w[..., 2]
        pxw[..., 2] = p[..., 0] * w[..., 1] - p[..., 1] * w[..., 0]
        motions[:, :3, cols] = np.where(rev, pxw, w).transpose(0, 2, 1)
        motions[:, 3:, cols] = np.where(rev, w, 0.0).transpose(0, 2, 1)
        return R, o, motions

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Marker positions in ground (M, 3) [m] at coordinates q."""
        return self.batch(q, jacobians=False)[0][0]

    def positions_and_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Marker positions (M, 3) [m] and ``∂p/∂q`` (M, 3, n) at coordinates q."""
        P, J = self.batch(q)
        assert J is not None
        return P[0], J[0]
