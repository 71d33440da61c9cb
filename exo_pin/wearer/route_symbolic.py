"""The wearer route of one frame in CasADi ``SX``: what :mod:`exo_pin.wearer.compiled_route`
compiles.

The combined tree's kinematics and RNEA by :mod:`exo_pin.symbolic`; the pins' constraint
``c(q) = Pᵀ·R_bᵀ·(p_device − p_body)``, its Jacobian ``C = ∂c/∂q`` and its drift (``c̈`` at zero
acceleration) by automatic differentiation, not by the closed formulas of
:mod:`~exo_pin.wearer.motion`; the closure in the same closed form as there (``A6`` on its two
circles); the velocity, acceleration and pin-reaction solves by each leg's 4 × 4 block of ``C``
(a leg's pins hold only its own passive joints). The added bodies' wrench is the sum of their
inertial wrenches about the ground origin; each foot carries its share of it, as
:func:`~exo_pin.wearer.loads.augment` shares it.

What of a combined model is baked into the code and what is a parameter is
:class:`RouteLayout`'s business: a design, a load or a part list changes only the parameters.
"""

from __future__ import annotations

import hashlib

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import WearerError
from ..symbolic.rnea import backward_pass, body_force, forward_motions
from ..symbolic.spatial import JointSpec, SXPair, compose, joint_transform, read_joints
from .device import WearerModel
from .motion import PIN_FRAMES

__all__ = ["RouteLayout", "route_function"]

Array = NDArray[np.float64]


def _world_force(m: SXPair, f: SXPair) -> tuple[ca.SX, ca.SX]:
    """A force in a joint's frame as force and moment about the ground origin."""
    rf = m[0] @ f[0]
    return rf, m[0] @ f[1] + ca.cross(m[1], rf)


def _pose_numbers(X: pin.SE3) -> list[float]:
    return [*np.asarray(X.rotation).reshape(-1, order="F"), *np.asarray(X.translation)]


def _inertia_numbers(inertia: pin.Inertia) -> list[float]:
    I3 = np.asarray(inertia.inertia)
    return [float(inertia.mass), *np.asarray(inertia.lever), *I3.reshape(-1, order="F")]


_ALIGNED = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelPX", "JointModelPY",
            "JointModelPZ"}  # fmt: skip
_HUMAN_KEYS: dict[int, tuple[pin.Model, str]] = {}


def _human_key(hm: pin.Model) -> str:
    """What of the human model is baked into the route: its joints (type, axis, parent,
    placement) and inertias, once per model."""
    hit = _HUMAN_KEYS.get(id(hm))
    if hit is not None and hit[0] is hm:
        return hit[1]
    joints = read_joints(hm)
    text = repr([
        (j.id, j.shortname, j.parent, j.idx_q, j.idx_v, j.axis.tobytes(), j.armature,
         j.placement_rotation.tobytes(), j.placement_translation.tobytes(),
         hm.inertias[j.id].matrix().tobytes())
        for j in joints
    ])  # fmt: skip
    key = hashlib.sha256(text.encode()).hexdigest()
    if len(_HUMAN_KEYS) > 16:
        _HUMAN_KEYS.clear()
    _HUMAN_KEYS[id(hm)] = (hm, key)
    return key


class RouteLayout:
    """What of a combined model (and the joints carrying its ground loads) is baked into the
    generated code: the human's joints and inertias, every joint's type and axis, the frames'
    parents; and what is a parameter: the device joints' and the pins' placements, the added
    bodies' inertias, the rear chain's ``l4, l5``. A design, a load or a part list changes the
    parameters only, so one compiled function serves a whole sweep (``key`` names the layout).

    Raises:
        WearerError: the combined tree's inertias are not the human's plus the added ones.
    """

    def __init__(self, wm: WearerModel, load_joints: tuple[int, ...]) -> None:
        model, added, hm = wm.model, wm.added, wm.human.model
        self.load_joints = load_joints
        self.pas = np.asarray(wm.passive_idx, dtype=np.intp)
        self.act = np.setdiff1d(np.arange(model.nv), self.pas)
        self.first_device = int(hm.njoints)
        self.frames = (wm.base_frame, *(f for leg in wm.legs.values() for f in (
            leg.frames[a] for pin_ in PIN_FRAMES for a in pin_)))  # fmt: skip
        n = model.njoints
        kinds = [model.joints[j].shortname() for j in range(1, n)]
        same = added.njoints == n and list(added.parents) == list(model.parents)
        same = same and kinds == [added.joints[j].shortname() for j in range(1, n)]
        for j in range(1, n if same else 0):
            X = model.jointPlacements[j].homogeneous
            same = same and np.array_equal(added.jointPlacements[j].homogeneous, X)
            if j < self.first_device:  # the human's joints are baked from the human's model
                same = same and np.array_equal(hm.jointPlacements[j].homogeneous, X)
        if not same:
            raise WearerError(
                "the combined model's joints are not the human's followed by the device's, the "
                "same in the added bodies' tree"
            )
        # the combined tree's inertias are the human's (baked) plus the added ones (parameters)
        self.added = tuple(j for j in range(1, n) if added.inertias[j].mass > 0.0)
        total = [
            (hm.inertias[j] if j < self.first_device else pin.Inertia.Zero())
            + (added.inertias[j] if j in self.added else pin.Inertia.Zero())
            for j in range(1, n)
        ]
        have = np.stack([model.inertias[j].matrix() for j in range(1, n)])
        want = np.stack([i.matrix() for i in total])
        if not np.allclose(want, have, rtol=1e-12, atol=1e-12):
            j = 1 + int(np.argmax(np.abs(want - have).max(axis=(1, 2))))
            raise WearerError(
                f"joint {model.names[j]}: the combined model's inertia is not the human's "
                "plus the added bodies'"
            )
        device: list[tuple[object, ...]] = [
            (j, kinds[j - 1], int(model.parents[j]), model.joints[j].idx_q,
             model.joints[j].idx_v, float(model.armature[model.joints[j].idx_v]))
            for j in range(self.first_device, n)
        ]  # fmt: skip
        for j in range(self.first_device, n):
            if kinds[j - 1] not in _ALIGNED:
                device.append((j, np.asarray(model.joints[j].extract().axis).tobytes()))
        parents = [int(model.frames[f].parentJoint) for f in self.frames]
        gravity = np.asarray(model.gravity.linear).tobytes()
        legs = [(tuple(leg.q_idx), tuple(leg.v_idx)) for leg in wm.legs.values()]
        key = repr((_human_key(hm), device, parents, load_joints, self.added, gravity, legs))
        self.key = hashlib.sha256(key.encode()).hexdigest()
        self._model = model

    @property
    def joints(self) -> tuple[JointSpec, ...]:
        """Every joint of the combined model, read (only when the function is built)."""
        return read_joints(self._model)

    def numbers(self, wm: WearerModel) -> Array:
        """The parameter vector of ``wm``."""
        model = wm.model
        out: list[float] = []
        for j in range(self.first_device, model.njoints):
            out += _pose_numbers(model.jointPlacements[j])
        for f in self.frames:
            out += _pose_numbers(model.frames[f].placement)
        for j in self.added:
            out += _inertia_numbers(wm.added.inertias[j])
        for leg in wm.legs.values():
            out += [leg.lengths["l4"], leg.lengths["l5"]]
        return np.asarray(out, dtype=float)

    def size(self, njoints: int, nlegs: int) -> int:
        return (
            12 * (njoints - self.first_device + len(self.frames)) + 13 * len(self.added) + 2 * nlegs
        )


class _Symbols:
    """The parameter vector split into placements, frames, inertias and lengths (SX)."""

    def __init__(self, layout: RouteLayout, par: ca.SX, njoints: int, nlegs: int) -> None:
        k = 0

        def take(n: int) -> ca.SX:
            nonlocal k
            out = par[k : k + n]
            k += n
            return out

        def pose() -> SXPair:
            x = take(12)
            return ca.reshape(x[:9], 3, 3), x[9:]

        self.placements = {j: pose() for j in range(layout.first_device, njoints)}
        self.frames = {f: pose() for f in layout.frames}
        self.inertias: dict[int, tuple[ca.SX, ca.SX, ca.SX]] = {}
        for j in layout.added:
            x = take(13)
            self.inertias[j] = (x[0], x[1:4], ca.reshape(x[4:13], 3, 3))
        self.lengths = [(take(1), take(1)) for _ in range(nlegs)]


def _placements(
    joints: tuple[JointSpec, ...], sym: _Symbols, q: ca.SX
) -> tuple[list[SXPair], list[SXPair]]:
    """``λMi`` and ``ᵒMi`` of every joint at ``q``."""
    limi: list[SXPair] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]
    omi: list[SXPair] = [(ca.SX.eye(3), ca.SX.zeros(3, 1))]
    for joint in joints:
        placement = sym.placements.get(joint.id) or (
            ca.DM(joint.placement_rotation), ca.DM(joint.placement_translation))  # fmt: skip
        lmi = compose(placement, joint_transform(joint, q[joint.idx_q]))
        limi.append(lmi)
        omi.append(compose(omi[joint.parent], lmi))
    return limi, omi


def route_function(
    wm: WearerModel, layout: RouteLayout
) -> tuple[ca.Function, tuple[int, ...], tuple[int, ...]]:
    """The route of one frame as a CasADi function (see the module text):
    ``(frame, parameters) -> out`` with ``frame = (q, v, a, wrenches, shares, J)`` and ``out =
    (q_p, v_p, a_p, gaps, W, u_0, λ_0, u_s, λ_s, C)`` each stacked in one vector (one buffer each
    way), and the sizes of their parts: ``u = Jᵀ·(τ − Cᵀ·λ)`` the wearer's generalized forces
    through the pins without CS force, ``_s`` their slope per side and newton of CS force."""
    model = wm.model
    joints = layout.joints
    nq, nv, pas, act = model.nq, model.nv, layout.pas, layout.act
    n = wm.human.n
    legs = list(wm.legs.values())
    par = ca.SX.sym("parameters", layout.size(model.njoints, len(legs)))
    sym = _Symbols(layout, par, model.njoints, len(legs))
    qh = ca.SX.sym("q", nq)  # the human's joints (passive entries unused)
    vh, ah = ca.SX.sym("v", nv), ca.SX.sym("a", nv)
    nl = len(layout.load_joints)
    fl = ca.SX.sym("fext", 6, nl)  # measured loads about the ground origin (force, moment)
    share = ca.SX.sym("share", max(nl, 1))
    neg_g = np.concatenate([-np.array(model.gravity.linear), -np.array(model.gravity.angular)])

    def frame(omi: list[SXPair], fid: int) -> SXPair:
        return compose(omi[int(model.frames[fid].parentJoint)], sym.frames[fid])

    # the closure, closed form, from the human's pose (the passive joints move none of it)
    q_pose = ca.SX(qh)
    for leg in legs:
        for i in leg.q_idx:
            q_pose[int(i)] = 0.0
    _, omi0 = _placements(joints, sym, q_pose)
    Pt = frame(omi0, wm.base_frame)[0].T[:2, :]
    q = ca.SX(q_pose)
    for leg, (L4, L5) in zip(legs, sym.lengths, strict=True):
        hip = int(model.parents[int(model.frames[leg.frames["knee_device"]].parentJoint)])
        O = omi0[hip][1]
        u3 = Pt @ (frame(omi0, leg.frames["knee_body"])[1] - O)
        u5 = Pt @ (frame(omi0, leg.frames["cs_body"])[1] - O)
        d = ca.norm_2(u3)
        am = (L4**2 - L5**2 + d**2) / (2 * d)
        h = ca.sqrt(L4**2 - am**2)  # NaN where the circles do not meet
        A6 = u3 * (am / d) - h * ca.vertcat(-u3[1], u3[0]) / d
        r, c = u3 - A6, u5 - A6
        phi = ca.atan2(A6[1], A6[0])
        vals = (phi, ca.atan2(r[1], r[0]) - phi, ca.atan2(c[1], c[0]) - phi, ca.norm_2(c))
        for idx, val in zip(leg.q_idx, vals, strict=True):
            q[int(idx)] = val

    # the pins' constraint c(q), its Jacobian and drift by automatic differentiation
    qs, vs = ca.SX.sym("qs", nq), ca.SX.sym("vs", nv)
    _, omis = _placements(joints, sym, qs)
    Rs = frame(omis, wm.base_frame)[0]
    gaps = []
    for leg in legs:
        for a_, b_ in PIN_FRAMES:
            dp = frame(omis, leg.frames[a_])[1] - frame(omis, leg.frames[b_])[1]
            gaps.append((Rs.T @ dp)[:2])
    c_s = ca.vertcat(*gaps) if gaps else ca.SX.zeros(0, 1)
    C_s = ca.jacobian(c_s, qs)
    drift_s = ca.jtimes(ca.jtimes(c_s, qs, vs), qs, vs)  # (d/dt)² c at a = 0
    cfun = ca.Function("c", [qs, par], [c_s, C_s])
    dfun = ca.Function("drift", [qs, vs, par], [drift_s])
    gap, C = cfun(q, par)
    v = ca.SX(vh)
    a = ca.SX(ah)
    ip, ia = [int(i) for i in pas], [int(i) for i in act]
    # each leg's pins hold only its own passive joints: C_p is block diagonal, 4 × 4 a leg
    blocks = []
    for k, leg in enumerate(legs):
        rows, cols = list(range(4 * k, 4 * k + 4)), [int(i) for i in leg.v_idx]
        blocks.append((rows, cols, ca.inv_minor(C[rows, cols])))
    for rows, cols, inv in blocks:
        vp = -inv @ (C[rows, ia] @ vh[ia])
        for k, i in enumerate(cols):
            v[i] = vp[k]
    drift = dfun(q, v, par) if ip else ca.SX.zeros(0, 1)
    for rows, cols, inv in blocks:
        ap = -inv @ (C[rows, ia] @ ah[ia] + drift[rows])
        for k, i in enumerate(cols):
            a[i] = ap[k]

    def lam_of(tau: ca.SX) -> tuple[ca.SX, ca.SX]:
        """``τ − Cᵀ·λ`` with the pin reactions ``λ`` that hold the passive rows."""
        lam = ca.SX.zeros(len(ip), 1)
        for rows, cols, inv in blocks:
            lam[rows] = inv.T @ tau[cols]
        return tau - C.T @ lam, lam

    # the added bodies' wrench, then the loads they add to the feet, then the moments
    limi, omi = _placements(joints, sym, q)
    vels, accs = forward_motions(joints, limi, v, a, neg_g)
    hm = wm.human.model
    own: list[SXPair] = [(ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))]
    W_f, W_m = ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
    for j in joints:
        f = (ca.SX.zeros(3, 1), ca.SX.zeros(3, 1))
        if j.id < layout.first_device:
            f = body_force(hm.inertias[j.id], vels[j.id], accs[j.id])
        if j.id in sym.inertias:  # an added body: its wrench is carried by the ground
            fa = body_force(sym.inertias[j.id], vels[j.id], accs[j.id])
            wf, wm_ = _world_force(omi[j.id], fa)
            W_f, W_m = W_f + wf, W_m + wm_
            f = (f[0] + fa[0], f[1] + fa[1])
        own.append(f)
    for k, jid in enumerate(layout.load_joints):
        F = fl[:3, k] + share[k] * W_f
        M = fl[3:, k] + share[k] * W_m
        R, p = omi[jid]
        fo = own[jid]
        own[jid] = (fo[0] - R.T @ F, fo[1] - R.T @ (M - ca.cross(p, F)))
    tau, _ = backward_pass(joints, limi, own, a)
    Jt = ca.SX.sym("coupling", n, nv)  # Jᵀ, frame-major: the coupling's rows are its columns
    outs = [q[ip], v[ip], a[ip], gap, ca.vertcat(W_f, W_m)]
    if legs:
        tau0, lam0 = lam_of(tau)
        resp_u, resp_l = [], []
        for leg in legs:
            unit = ca.SX.zeros(nv, 1)
            unit[int(leg.v_idx[3])] = -1.0
            t_s, l_s = lam_of(unit)
            resp_u.append(Jt @ t_s)
            resp_l.append(l_s)
        Ct = ca.densify(C).T  # vec(Cᵀ): each frame's C row by row
        outs += [Jt @ tau0, lam0, ca.vertcat(*resp_u), ca.vertcat(*resp_l), ca.vec(Ct)]
    else:
        outs += [Jt @ tau] + [ca.SX.zeros(0, 1)] * 4
    parts_in = [qh, vh, ah, ca.vec(fl), share, ca.vec(Jt)]
    outs = [ca.densify(o) for o in outs]
    fun = ca.Function(
        "wearer_route", [ca.vertcat(*parts_in), par], [ca.vertcat(*outs)], {"cse": True}
    )
    return fun, tuple(int(x.numel()) for x in parts_in), tuple(int(o.numel()) for o in outs)
