"""The batched marker kinematics of inverse kinematics against Pinocchio, frame by frame.

:class:`~exo_pin.lab.ik_model.MarkerKinematics` places the markers of many frames at once
(NumPy over the joints from :data:`~exo_pin.lab.ik_model.TREE_FRAMES` frames on, Pinocchio per
frame below) and forms their Jacobians over the OpenSim coordinates through the coupling map
(a knee's translations are splines of its angle). Both routes must give Pinocchio's marker
positions and Jacobians (``getFrameJacobian`` in ``LOCAL_WORLD_ALIGNED``, moved to the marker,
times ``∂q_pin/∂q``) to rounding on both shared models; the gradient it forms without the
Jacobian must equal ``Jᵀ (s e)``. The solver's schedule (a level's frames going on in the
next level's batch once settled) must reach the minimum the level-by-level route reaches.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.human.osim import load_osim
from exo_pin.lab.ik import _markers_in_use
from exo_pin.lab.ik_model import TREE_FRAMES, MarkerKinematics
from exo_pin.lab.ik_run import task_functions
from exo_pin.lab.ik_setup import read_ik_setup
from exo_pin.lab.ik_solver import SETTLED, Frames, between
from exo_pin.lab.markers import read_markers
from exo_pin.lab.trc import read_trc

from . import conftest

DATA = conftest.SHARED / "data" / "opensim"
MODELS = {
    "Gait10dof18musc": DATA / "Gait10dof18musc" / "subject01.osim",
    "Gait2354": DATA / "Gait2354_Simbody" / "subject01_simbody.osim",
}
SETUPS = {
    "Gait10dof18musc": DATA / "Gait10dof18musc" / "IK" / "walk_Setup_IK.xml",
    "Gait2354": DATA / "Gait2354_Simbody" / "subject01_Setup_IK.xml",
}


def _model(name: str):
    path = MODELS[name]
    if not path.exists():
        pytest.skip(f"shared OpenSim data not found at {path}")
    hm = load_osim(path, ("All",))
    return hm, read_markers(path)


def _pinocchio(hm, markers, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Marker positions (T, M, 3) and ∂p/∂q (T, M, 3, n), Pinocchio one frame at a time."""
    m = hm.model
    d = m.createData()
    Qp, _, _, dq_pin = hm.pin_states(Q)
    P = np.empty((len(Q), len(markers), 3))
    J = np.empty((len(Q), len(markers), 3, hm.n))
    for t, qp in enumerate(Qp):
        pin.computeJointJacobians(m, d, qp)
        pin.updateFramePlacements(m, d)
        for k, mk in enumerate(markers):
            if mk.body == "ground":
                P[t, k], J[t, k] = mk.location, 0.0
                continue
            f = hm.body_frame[mk.body]
            oMf = d.oMf[f]
            P[t, k] = oMf.act(mk.location)
            Jf = pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)  # at the frame origin
            r = P[t, k] - oMf.translation
            lin = Jf[:3] + np.cross(Jf[3:].T, r).T  # v + ω × r, column by column
            J[t, k] = lin @ dq_pin[t]
    return P, J


@pytest.mark.parametrize("frames", [3, TREE_FRAMES + 5])
@pytest.mark.parametrize("name", list(MODELS))
def test_batched_markers_and_jacobians_equal_pinocchio_frame_by_frame(
    name: str, frames: int, rng
) -> None:
    hm, markers = _model(name)
    kin = MarkerKinematics(hm, markers)
    q0 = np.array([c.default_value for c in hm.coordinates])
    Q = q0 + rng.normal(scale=0.4, size=(frames, hm.n))
    P_ref, J_ref = _pinocchio(hm, markers, Q)
    P, J = kin.batch(Q)
    assert J is not None
    np.testing.assert_allclose(P, P_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-12)
    cols = rng.permutation(hm.n)[: hm.n // 2]  # some columns, in another order, scaled rows
    scale = rng.uniform(0.5, 2.0, size=(frames, len(markers)))
    _, Js = kin.batch(Q, columns=cols, scale=scale)
    assert Js is not None
    np.testing.assert_allclose(Js, J_ref[..., cols] * scale[:, :, None, None], rtol=0, atol=1e-12)
    P_only, none = kin.batch(Q, jacobians=False)
    assert none is None
    np.testing.assert_allclose(P_only, P_ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("frames", [2, TREE_FRAMES + 3])
@pytest.mark.parametrize("name", list(MODELS))
def test_the_gradient_without_the_jacobian_equals_jt_times_the_errors(
    name: str, frames: int, rng
) -> None:
    hm, markers = _model(name)
    kin = MarkerKinematics(hm, markers)
    Q = np.array([c.default_value for c in hm.coordinates]) + rng.normal(
        scale=0.4, size=(frames, hm.n)
    )
    P_ref, J_ref = _pinocchio(hm, markers, Q)
    measured = P_ref + rng.normal(scale=0.02, size=P_ref.shape)
    s = rng.uniform(0.0, 1.0, size=(frames, len(markers)))
    cols = np.arange(hm.n)[::-1]
    cost, g = kin.gradient(Q, measured, s, cols)
    e = P_ref - measured
    np.testing.assert_allclose(cost, 0.5 * np.einsum("tm,tmk,tmk->t", s, e, e), rtol=1e-12)
    g_ref = np.einsum("tmkc,tmk->tc", J_ref[..., cols], s[:, :, None] * e)
    np.testing.assert_allclose(g, g_ref, rtol=0, atol=1e-12 * np.abs(g_ref).max())


def test_starts_between_solved_frames_follow_a_cubic(rng) -> None:
    """A cubic in time is met exactly inside; near the ends, the line (or the last frame)."""
    t = np.arange(20.0)
    X = np.column_stack([0.1 + 0.2 * t - 0.03 * t**2 + 0.001 * t**3, np.cos(0.0 * t)])
    known = np.array([0, 4, 8, 12, 16])
    idx = np.array([1, 6, 9, 14, 18])
    out = between(X, known, idx)
    np.testing.assert_allclose(out[1:3], X[[6, 9]], rtol=0, atol=1e-12)  # two solved each side
    np.testing.assert_allclose(out[0], 0.75 * X[0] + 0.25 * X[4], atol=1e-15)  # the line
    np.testing.assert_allclose(out[3], 0.5 * X[12] + 0.5 * X[16], atol=1e-15)
    np.testing.assert_allclose(out[4], X[16], atol=0)  # beyond the last solved frame


@pytest.mark.parametrize("name", list(SETUPS))
def test_settled_levels_reach_the_minimum_of_the_level_by_level_route(name: str) -> None:
    """Frames going on in the next level's batch once their steps are below SETTLED end where
    each level solved to the accuracy before the next ends: at accuracy 1e-9, within 1e-6
    degree (or 1e-8 m), with every frame's last step below the accuracy."""
    if not SETUPS[name].exists():
        pytest.skip(f"shared OpenSim data not found at {SETUPS[name]}")
    setup = read_ik_setup(SETUPS[name])
    hm = load_osim(setup.model_file, ("All",))
    table = read_trc(setup.marker_file)
    used, w, meas = _markers_in_use(read_markers(setup.model_file), table, setup.marker_weights)
    problem = Frames(
        hm, MarkerKinematics(hm, used), meas, w, task_functions(setup, hm), table.times
    )
    x0 = problem.q0[problem.free]
    X_ref, _, step_ref, _ = problem.solve_all(x0, 1e-9, settled=0.0)
    X, its, step, _ = problem.solve_all(x0, 1e-9, settled=SETTLED)
    assert step.max() < 1e-9 and step_ref.max() < 1e-9 and its.min() >= 1
    rotational = np.array([hm.coordinates[i].motion_type == "rotational" for i in problem.free])
    diff = np.abs(X - X_ref).max(axis=0)
    assert np.all(np.where(rotational, np.degrees(diff) <= 1e-6, diff <= 1e-8)), diff


def _finite_difference_hessian(kin, Q, measured, s, h: float = 1e-6) -> np.ndarray:
    """∂g/∂q by central differences of :meth:`MarkerKinematics.gradient`, (T, n, n)."""
    cols = np.arange(Q.shape[1])
    out = np.empty((len(Q), Q.shape[1], Q.shape[1]))
    for c in cols:
        up, down = Q.copy(), Q.copy()
        up[:, c] += h
        down[:, c] -= h
        g_up = kin.gradient(up, measured, s, cols)[1]
        out[:, :, c] = (g_up - kin.gradient(down, measured, s, cols)[1]) / (2 * h)
    return out


@pytest.mark.parametrize("frames", [3, 7, TREE_FRAMES + 3])
@pytest.mark.parametrize("name", list(MODELS))
def test_the_hessians_are_jt_j_and_the_gradients_derivative(name: str, frames: int, rng) -> None:
    """From the per-body sums: Gauss–Newton's matrix equals Σ s JᵀJ of the Jacobians to
    rounding, and the exact Hessian the finite differences of the gradient (the knees'
    translations follow splines of the knee angle: the φ'' terms and the order of a group's
    dofs are in it). Markers 2 cm off, random weights, poses far from the default."""
    hm, markers = _model(name)
    kin = MarkerKinematics(hm, markers)
    assert kin.hessians is not None
    Q = np.array([c.default_value for c in hm.coordinates]) + rng.normal(
        scale=0.4, size=(frames, hm.n)
    )
    P, J = kin.batch(Q)
    assert J is not None
    measured = P + rng.normal(scale=0.02, size=P.shape)
    s = rng.uniform(0.0, 1.0, size=(frames, len(markers)))
    gn, exact = kin.placed(Q).hessians(kin.hessians, kin.hessians.frame_sums(measured, s))
    jtj = np.einsum("tmkc,tm,tmkd->tcd", J, s, J)
    np.testing.assert_allclose(gn, jtj, rtol=0, atol=1e-12 * np.abs(jtj).max())
    fd = _finite_difference_hessian(kin, Q, measured, s)
    np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    assert np.abs(exact - jtj).max() > 1e-3 * np.abs(jtj).max()  # the curvature is not nil


@pytest.mark.parametrize("name", list(SETUPS))
def test_newton_and_gauss_newton_steps_reach_the_same_minimum(name: str) -> None:
    """At accuracy 1e-9, the solves with Newton's steps and with Gauss–Newton's only end
    within 1e-5 degree (or 1e-7 m) of each other (Gauss–Newton's stop short of the minimum by
    ~1e-8 in the flattest direction, where it gains little a step), in fewer iterations with
    Newton's."""
    if not SETUPS[name].exists():
        pytest.skip(f"shared OpenSim data not found at {SETUPS[name]}")
    setup = read_ik_setup(SETUPS[name])
    hm = load_osim(setup.model_file, ("All",))
    table = read_trc(setup.marker_file)
    used, w, meas = _markers_in_use(read_markers(setup.model_file), table, setup.marker_weights)
    kin, tasks = MarkerKinematics(hm, used), task_functions(setup, hm)
    runs = {}
    for newton in (True, False):
        problem = Frames(hm, kin, meas, w, tasks, table.times, newton=newton)
        assert problem.newton is newton
        runs[newton] = problem.solve_all(problem.q0[problem.free], 1e-9)
    (X, its, step, _), (X_gn, its_gn, step_gn, _) = runs[True], runs[False]
    assert step.max() < 1e-9 and step_gn.max() < 1e-9
    rotational = np.array([hm.coordinates[i].motion_type == "rotational" for i in problem.free])
    diff = np.abs(X - X_gn).max(axis=0)
    assert np.all(np.where(rotational, np.degrees(diff) <= 1e-5, diff <= 1e-7)), diff
    assert its.sum() < 0.8 * its_gn.sum(), (its.sum(), its_gn.sum())
