"""The batched routes (all frames at once) against Pinocchio frame by frame: the human model's
inverse dynamics and body poses, the wearer's combined tree (its kinematics at (q, v, a), RNEA
with the ground loads) and the added bodies' wrench, on both shared human models."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.dynamics.tree_batch import TreeBatch
from exo_pin.human.osim import HumanModel, PointLoad, load_osim
from exo_pin.human.tree_dynamics import batched_tree
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.device import build_wearer
from exo_pin.wearer.inverse import external_wrenches
from exo_pin.wearer.loads import added_wrench, added_wrench_loop
from exo_pin.wearer.motion import follow
from exo_pin.wearer.mount import load_mount

from .conftest import SHARED

MODELS = {
    "Gait10dof18musc": SHARED / "data/opensim/Gait10dof18musc/subject01.osim",
    "Gait2354": SHARED / "data/opensim/Gait2354_Simbody/subject01_simbody.osim",
}
REL = 1e-10


@pytest.fixture(scope="module", params=sorted(MODELS))
def human(request) -> HumanModel:
    path = MODELS[request.param]
    if not path.exists():
        pytest.skip(f"shared OpenSim data not found at {path} (../shared beside the project)")
    return load_osim(path)


def _motion(hm: HumanModel, rng: np.random.Generator, T: int = 8):
    """A smooth random motion near standing, knees flexed (the CS stays in its stroke)."""
    t = np.linspace(0.0, 1.0, T)
    amp = np.array([0.2 if c.motion_type == "rotational" else 0.04 for c in hm.coordinates])
    q0 = np.zeros(hm.n)
    for i, c in enumerate(hm.coordinates):
        if c.name.startswith("knee_angle"):
            q0[i], amp[i] = -0.6, 0.3
        if c.name == "pelvis_ty":
            q0[i] = 0.95
    w, ph = rng.uniform(3.0, 9.0, hm.n), rng.uniform(0.0, 2 * np.pi, hm.n)
    q = q0 + amp * np.sin(w * t[:, None] + ph)
    return t, q, amp * w * np.cos(w * t[:, None] + ph), -amp * w**2 * np.sin(w * t[:, None] + ph)


def _loads(t: np.ndarray, rng: np.random.Generator) -> list[list[PointLoad]]:
    up = np.array([0.0, 400.0, 0.0])
    bodies = ("calcn_r", "calcn_l", "pelvis")
    return [
        [
            PointLoad(b, rng.normal(0, 50, 3) + up, rng.normal(0, 0.2, 3), rng.normal(0, 2, 3))
            for b in bodies
        ]
        for _ in t
    ]


def _assert_close(a: np.ndarray, ref: np.ndarray, what: str) -> None:
    scale = max(1.0, float(np.abs(ref).max()))
    assert np.abs(a - ref).max() <= REL * scale, what


def test_both_human_models_are_batched(human) -> None:
    """Both shared models have one-dof joints only: the ID tool's route runs batched on them."""
    assert batched_tree(human.model) is not None


def test_human_inverse_dynamics_equals_pinocchio_frame_by_frame(human, rng) -> None:
    t, q, v, a = _motion(human, rng)
    loads = _loads(t, rng)
    u = human.inverse_dynamics_trajectory(q, v, a, loads)
    Qp, Vp, Ap, J = human.pin_states(q, v, a)
    m, d = human.model, human.model.createData()
    for i in range(len(t)):
        pin.forwardKinematics(m, d, Qp[i])
        fext = [pin.Force.Zero() for _ in range(m.njoints)]
        for ld in loads[i]:
            j = m.frames[human.body_frame[ld.body]].parentJoint
            w = pin.Force(ld.force, ld.torque + np.cross(ld.point, ld.force))
            fext[j] = fext[j] + d.oMi[j].actInv(w)
        ref = J[i].T @ pin.rnea(m, d, Qp[i], Vp[i], Ap[i], fext)
        _assert_close(u[i], ref, f"frame {i}")


def test_human_body_poses_equal_pinocchio_frame_by_frame(human, rng) -> None:
    _, q, _, _ = _motion(human, rng)
    bodies = sorted(human.body_frame)
    poses = human.body_poses(q, bodies)
    Qp = human.pin_states(q)[0]
    m, d = human.model, human.model.createData()
    for i in range(len(q)):
        pin.framesForwardKinematics(m, d, Qp[i])
        for b in bodies:
            X = d.oMf[human.body_frame[b]]
            _assert_close(poses[b][0][i], X.rotation, b)
            _assert_close(poses[b][1][i], X.translation, b)


def test_the_wearer_route_equals_pinocchio_frame_by_frame(human, rng) -> None:
    """The combined tree's kinematics that ``follow`` keeps (at the solved ``(q, v, a)``), its
    RNEA with the ground loads (what ``wearer_moments`` uses) and the added bodies' wrench."""
    t, q, v, a = _motion(human, rng)
    wm = build_wearer(human, load_mount(), load_params(), load_kg=20.0)
    mo = follow(wm, t, q, v, a, stroke_check=False)
    kin, tb = mo.kinematics, TreeBatch.of(wm.model)
    assert kin is not None and kin.pdd is not None and kin.alpha is not None
    loads = _loads(t, rng)
    F, M = external_wrenches(wm.model, human.body_frame, loads)
    tau = tb.rnea(kin, (F, M))
    m, d = wm.model, wm.model.createData()
    for i in range(len(t)):
        pin.forwardKinematics(m, d, mo.q[i], mo.v[i], mo.a[i])
        for j in range(1, m.njoints):
            _assert_close(kin.R[i, j], d.oMi[j].rotation, f"R of joint {j}")
            _assert_close(kin.p[i, j], d.oMi[j].translation, f"p of joint {j}")
        fext = [d.oMi[j].actInv(pin.Force(F[i, j], M[i, j])) for j in range(m.njoints)]
        _assert_close(tau[i], pin.rnea(m, d, mo.q[i], mo.v[i], mo.a[i], fext), f"rnea, frame {i}")
    _assert_close(added_wrench(wm, mo), added_wrench_loop(wm, mo), "added wrench")


def test_placements_from_a_base_equal_the_full_pass(human, rng) -> None:
    """``kinematics(base=, from_joint=)`` (the passive joints recomputed only) and
    ``accelerate`` (only the acceleration's share added) equal the full passes."""
    t, q, v, a = _motion(human, rng)
    wm = build_wearer(human, load_mount(), load_params(), load_kg=20.0)
    mo = follow(wm, t, q, v, a, stroke_check=False)
    tb = TreeBatch.of(wm.model)
    Q0 = mo.q.copy()
    first = 1 + wm.nv_human  # the device's joints come after the wearer's
    Q0[:, wm.passive_idx] = 0.0
    part = tb.kinematics(mo.q, base=tb.kinematics(Q0), from_joint=first)
    full = tb.kinematics(mo.q, mo.v, mo.a)
    for x, y in ((part.R, full.R), (part.p, full.p), (part.w, full.w)):
        _assert_close(x, y, "placements")
    acc = tb.accelerate(tb.motion(part, mo.v), mo.a)
    for x, y in ((acc.alpha, full.alpha), (acc.pdd, full.pdd)):
        assert x is not None and y is not None
        _assert_close(x, y, "accelerations")


def test_the_id_tools_frame_states_equal_the_frame_by_frame_route(human, rng) -> None:
    """``FrameStates`` (one kinematics pass for the poses and the ID, loads as arrays) equals
    the model's own route frame by frame (``inverse_dynamics`` with PointLoads, the poses of
    ``updateFramePlacement``)."""
    from exo_pin.human.frame_states import FrameStates

    t, q, v, a = _motion(human, rng)
    loads = _loads(t, rng)
    fields = ("force", "point", "torque")
    arrays = [
        (ld.body, *(np.array([getattr(fr[k], x) for fr in loads]) for x in fields))
        for k, ld in enumerate(loads[0])
    ]
    states = FrameStates(human, q, v, a)
    u = states.inverse_dynamics(arrays)
    for i in range(len(t)):
        _assert_close(u[i], human.inverse_dynamics(q[i], v[i], a[i], loads[i]), f"frame {i}")
    poses = states.poses(["calcn_r", "pelvis"])
    for i in range(len(t)):
        placed = human.body_placements(q[i])
        for b in ("calcn_r", "pelvis"):
            _assert_close(poses[b][0][i], placed[b].rotation, b)
            _assert_close(poses[b][1][i], placed[b].translation, b)


def test_one_segment_search_equals_the_three_calls(human, rng) -> None:
    """``value_d1_d2`` (the coupling functions' value and derivatives from one search) equals
    ``value``, ``d1``, ``d2`` exactly, at random points, at the knots and beyond the ends."""
    from exo_pin.human.osim_functions import value_d1_d2

    maps = [s for s in human.scalar_maps if not s.identity]
    assert maps
    for s in maps:
        knots = np.asarray(getattr(getattr(s.function, "function", s.function), "x", [0.0]))
        x = np.concatenate([rng.uniform(-3.0, 3.0, 50), knots, knots[[0, -1]] + [-1.0, 1.0]])
        f0, d1, d2 = value_d1_d2(s.function, x)
        np.testing.assert_array_equal(f0, s.function.value(x))
        np.testing.assert_array_equal(d1, s.function.d1(x))
        np.testing.assert_array_equal(d2, s.function.d2(x))


def test_the_sorted_segment_search_is_opensims_binary_search(rng) -> None:
    """``_segment`` (a sorted search, OpenSim's binary search only at knots) returns the
    binary search's segment everywhere: between knots, at each knot (where two segments hold
    it), a rounding step beside it, beyond both ends, at repeated knots and at NaN/inf."""
    from exo_pin.human.osim_functions import _binary_search, _segment

    for trial in range(300):
        n = int(rng.integers(2, 15))
        xk = np.sort(rng.normal(size=n))
        if trial % 4 == 0:
            xk = np.sort(np.append(xk[:-1], xk[0]))  # a knot twice
        x = np.concatenate(
            [
                rng.normal(scale=2.0, size=40),
                xk,
                np.nextafter(xk, np.inf),
                np.nextafter(xk, -np.inf),
                [xk[0] - 1.0, xk[-1] + 1.0, np.nan, np.inf, -np.inf],
            ]
        )
        np.testing.assert_array_equal(_segment(xk, x), _binary_search(xk, x))
        assert int(_segment(xk, np.asarray(x[0]))) == int(_binary_search(xk, np.asarray(x[0])))
