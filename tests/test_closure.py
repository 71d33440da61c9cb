"""The numeric closure's Jacobian, null space and drift against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.mechanism.closure import dependent_motion, loop_jacobian, loop_residual, solve_closure

from .conftest import central_difference


def _assembled(mech, rng, spread):
    q_act = rng.uniform(-spread, spread, size=len(mech.actuated))
    return solve_closure(mech, q_act).q


@pytest.mark.parametrize("mech_name", ["leg", "fourbar"])
def test_jacobian_matches_finite_differences_and_pinocchio(mech_name, request, rng):
    mech = request.getfixturevalue(mech_name)
    q = _assembled(mech, rng, 0.4)
    J = loop_jacobian(mech, q)
    J_fd = central_difference(lambda x: loop_residual(mech, x), q)
    np.testing.assert_allclose(J, J_fd, atol=1e-8)
    # Pinocchio's own constraint Jacobian (in-plane rows) is the same matrix.
    data = mech.model.createData()
    cdata = pin.StdVec_RigidConstraintData()
    for cm in mech.constraint_models:
        cdata.append(cm.createData())
    pin.computeJointJacobians(mech.model, data, q)
    for cm, cd in zip(mech.constraint_models, cdata, strict=True):
        cm.calc(mech.model, data, cd)
    J_pin = pin.getConstraintsJacobian(mech.model, data, mech.constraint_models, cdata)
    rows = [3 * k + r for k in range(len(mech.loops)) for r in mech.plane_rows]
    np.testing.assert_allclose(J, J_pin[rows], atol=1e-12)
    # The out-of-plane row is identically zero (why only the in-plane rows are kept).
    off = [3 * k + 1 for k in range(len(mech.loops))]
    assert np.max(np.abs(J_pin[off])) < 1e-14


@pytest.mark.parametrize("mech_name", ["leg", "fourbar"])
def test_dependent_velocity_and_acceleration_match_finite_differences(mech_name, request, rng):
    """Along a path q_act(t) = q0 + v0 t + a0 t²/2, differentiate the position solution."""
    mech = request.getfixturevalue(mech_name)
    n = len(mech.actuated)
    q0 = rng.uniform(-0.3, 0.3, size=n)
    v0 = rng.uniform(-2.0, 2.0, size=n)
    a0 = rng.uniform(-10.0, 10.0, size=n)
    base = solve_closure(mech, q0).q

    def q_at(t):
        return solve_closure(mech, q0 + v0 * t + 0.5 * a0 * t * t, q_guess=base, tol_m=1e-14).q

    h = 1e-4
    qm, qc, qp = q_at(-h), q_at(0.0), q_at(h)
    v_fd = (qp - qm) / (2 * h)
    a_fd = (qp - 2 * qc + qm) / h**2
    motion = dependent_motion(mech, qc, v0, a0)
    np.testing.assert_allclose(motion.v, v_fd, atol=1e-7 * (1 + np.abs(v_fd).max()))
    np.testing.assert_allclose(motion.a, a_fd, atol=2e-4 * (1 + np.abs(a_fd).max()))
    # The motion satisfies the velocity and acceleration constraints exactly.
    J = loop_jacobian(mech, qc)
    assert np.max(np.abs(J @ motion.v)) < 1e-12
    assert np.max(np.abs(J @ motion.a + motion.drift)) < 1e-10
    assert np.max(np.abs(J @ motion.G)) < 1e-12


def test_fourbar_rocker_angle_matches_freudenstein(fourbar):
    """Crank-rocker four-bar: the rocker angle from the two-circle intersection, by hand."""
    a, b, c, d = 0.1, 0.3, 0.25, 0.3
    q = fourbar.q_reference.copy()
    for phi in np.linspace(0.0, 2 * np.pi, 25):
        q = solve_closure(fourbar, [phi], q_guess=q).q
        # The crank end B and rocker pivot D in the x-z plane (rotation about +y).
        B = np.array([a * np.cos(phi), -a * np.sin(phi)])
        D = np.array([d, 0.0])
        r = np.linalg.norm(D - B)
        ex = (D - B) / r
        ey = np.array([-ex[1], ex[0]])
        x = (b * b - c * c + r * r) / (2 * r)
        h = np.sqrt(b * b - x * x)
        C_candidates = [B + x * ex + s * h * ey for s in (1, -1)]
        psi = q[fourbar.idx_q("rocker")]
        C_num = D + c * np.array([np.cos(psi), -np.sin(psi)])
        assert min(np.linalg.norm(C_num - C) for C in C_candidates) < 1e-10
        assert abs(q[fourbar.idx_q("crank")] - phi) < 1e-15
