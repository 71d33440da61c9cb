"""The batched tree (all frames at once in NumPy) against Pinocchio, frame by frame."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.dynamics.tree_batch import TreeBatch, rnea_frames
from exo_pin.errors import ParameterError
from exo_pin.mechanism.leg import load_leg

from .conftest import SHARED

W = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
WEARERS = {
    "Gait10dof18musc": SHARED / "data/opensim/Gait10dof18musc/ID/walk_Setup_ID.xml",
    "Gait2354": SHARED / "data/opensim/Gait2354_Simbody/subject01_Setup_InverseDynamics.xml",
}


def _random_tree(rng: np.random.Generator) -> pin.Model:
    """Twelve one-dof joints of every kind Pinocchio has, on random branches and placements."""
    model = pin.Model()
    model.gravity.linear = np.array([0.3, -9.81, 0.2])
    kinds = [
        lambda: pin.JointModelRX(),
        lambda: pin.JointModelRY(),
        lambda: pin.JointModelRZ(),
        lambda: pin.JointModelPX(),
        lambda: pin.JointModelPY(),
        lambda: pin.JointModelPZ(),
        lambda: pin.JointModelRevoluteUnaligned(*(rng.normal(size=3) / 2 + 0.1)),
        lambda: pin.JointModelPrismaticUnaligned(*(rng.normal(size=3) / 2 + 0.1)),
    ]
    for i in range(12):
        parent = int(rng.integers(0, i + 1))
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(0.0, 0.3, 3))
        j = model.addJoint(parent, kinds[i % len(kinds)](), placement, f"j{i}")
        A = rng.normal(size=(3, 3))
        inertia = pin.Inertia(rng.uniform(0.5, 3.0), rng.normal(0.0, 0.2, 3), A @ A.T + np.eye(3))
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
        frame = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        model.addFrame(pin.Frame(f"b{i}", j, frame, pin.FrameType.OP_FRAME))
    return model


def _models(rng: np.random.Generator) -> dict[str, pin.Model]:
    models = {"random tree": _random_tree(rng), "leg": load_leg().model}
    if all(p.exists() for p in WEARERS.values()):
        from exo_pin.mechanism.params import load_params
        from exo_pin.wearer.device import build_wearer
        from exo_pin.wearer.mount import load_mount
        from exo_pin.wearer.trial import load_trial

        for name, setup in WEARERS.items():
            human = load_trial(setup).human
            models[name] = build_wearer(human, load_mount(), load_params(), load_kg=20.0).model
    return models


def test_batched_kinematics_and_dynamics_equal_pinocchio(rng) -> None:
    """Joint placements, frame placements, world-aligned frame Jacobians, frame velocities and
    classical accelerations, and RNEA with external forces: every frame of a random batch of
    states equals Pinocchio's, on a random tree of every one-dof joint kind, the leg, and (with
    ../shared) both wearers with the device."""
    for name, model in _models(rng).items():
        tb, data, T = TreeBatch(model), model.createData(), 12
        Q = rng.normal(0.0, 0.6, (T, model.nq))
        V, A = rng.normal(size=(T, model.nv)), rng.normal(size=(T, model.nv))
        kin = tb.kinematics(Q, V, A)
        fw = rng.normal(0.0, 20.0, (T, model.njoints, 3))
        mw = rng.normal(0.0, 20.0, (T, model.njoints, 3))
        tau = tb.rnea(kin, (fw, mw))
        frames = range(0, len(model.frames))
        for i in range(T):
            pin.forwardKinematics(model, data, Q[i], V[i], A[i])
            pin.updateFramePlacements(model, data)
            for j in range(1, model.njoints):
                np.testing.assert_allclose(kin.R[i, j], data.oMi[j].rotation, atol=1e-14)
                np.testing.assert_allclose(kin.p[i, j], data.oMi[j].translation, atol=1e-13)
            for f in frames:
                Rf, pf = tb.frame_placements(kin, f)
                np.testing.assert_allclose(Rf[i], data.oMf[f].rotation, atol=1e-14)
                np.testing.assert_allclose(pf[i], data.oMf[f].translation, atol=1e-13)
                np.testing.assert_allclose(
                    tb.frame_origin(kin, f)[i], data.oMf[f].translation, atol=1e-13
                )
                om, v, a = tb.frame_motion(kin, f)
                vel = pin.getFrameVelocity(model, data, f, W)
                acc = pin.getFrameClassicalAcceleration(model, data, f, W)
                np.testing.assert_allclose(om[i], vel.angular, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(v[i], vel.linear, atol=1e-12, err_msg=name)
                np.testing.assert_allclose(a[i], acc.linear, atol=1e-11, err_msg=name)
            fext = [data.oMi[j].actInv(pin.Force(fw[i, j], mw[i, j])) for j in range(model.njoints)]
            ref = pin.rnea(model, data, Q[i], V[i], A[i], fext)
            scale = max(1.0, float(np.abs(ref).max()))
            np.testing.assert_allclose(tau[i], ref, atol=1e-12 * scale, err_msg=name)
            pin.computeJointJacobians(model, data, Q[i])
            for f in frames:
                J = tb.frame_jacobian(kin, f)[i]
                np.testing.assert_allclose(
                    J, pin.getFrameJacobian(model, data, f, W)[:3], atol=1e-13
                )


def test_rnea_of_every_frame_equals_the_loop(rng) -> None:
    model = _random_tree(rng)
    data, T = model.createData(), 25
    Q, V, A = (rng.normal(size=(T, model.nv)) for _ in range(3))
    ref = np.array([pin.rnea(model, data, Q[i], V[i], A[i]) for i in range(T)])
    np.testing.assert_array_equal(rnea_frames(model, Q, V, A), ref)
    np.testing.assert_array_equal(rnea_frames(model, Q[:1], V[:1], A[:1]), ref[:1])  # one frame


def test_pinocchio_still_has_rnea_in_parallel() -> None:
    """``rnea_frames`` uses it, with a loop where a build lacks it: this says which is used."""
    assert hasattr(pin, "rneaInParallel") and hasattr(pin, "ModelPool")


def test_joints_of_more_than_one_dof_are_refused() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ParameterError, match="'ball' .*is not a one-dof revolute or prismatic"):
        TreeBatch(model)
