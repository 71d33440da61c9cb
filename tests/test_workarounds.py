"""Library defects that exo-pin works around, pinned: each test fails once the defect is gone,
saying which workaround can then be removed."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from exo_pin.dynamics.simulate import ForwardDynamics
from exo_pin.mechanism.closure import solve_closure


def test_constraint_dynamics_with_mu_zero_still_returns_nan(leg):
    """pin 4.1: a planar 3-D point loop has a zero out-of-plane row; with mu = 0 the proximal
    solver returns NaN silently. exo_pin.dynamics.simulate.ForwardDynamics uses mu = 1e-12
    for that."""
    q = solve_closure(leg, np.radians([2.0, 10.0, 20.0, 5.0])).q
    v = np.zeros(leg.model.nv)
    tau = np.zeros(leg.model.nv)
    data = leg.model.createData()
    cdatas = pin.StdVec_RigidConstraintData()
    for cm in leg.constraint_models:
        cdatas.append(cm.createData())
    pin.initConstraintDynamics(leg.model, data, leg.constraint_models, cdatas)
    ddq = pin.constraintDynamics(
        leg.model,
        data,
        q,
        v,
        tau,
        leg.constraint_models,
        cdatas,
        pin.ProximalSettings(1e-12, 0.0, 10),
    )
    assert np.isnan(ddq).any(), (
        f"pin {pin.__version__} now solves the singular planar loop with mu = 0: the mu > 0 "
        "workaround in exo_pin/simulate.py can go"
    )
    # ...and the workaround gives finite accelerations that satisfy the loops.
    fd = ForwardDynamics(leg)
    assert np.all(np.isfinite(fd(q, v, tau)))


def test_constraint_jacobian_is_stale_without_calc(leg):
    """pin 4.1: getConstraintJacobian does not refresh the constraint data: without
    constraint_model.calc (after computeJointJacobians) it uses stale anchor placements and
    returns a wrong Jacobian, silently. exo_pin computes its loop Jacobian from frame
    Jacobians instead (exo_pin.mechanism.closure.loop_jacobian), and its tests call calc first."""
    q = solve_closure(leg, np.radians([2.0, 10.0, 20.0, 5.0])).q
    data = leg.model.createData()
    cm = leg.constraint_models[0]
    cd = cm.createData()
    pin.computeJointJacobians(leg.model, data, q)
    stale = pin.getConstraintJacobian(leg.model, data, cm, cd).copy()
    cm.calc(leg.model, data, cd)
    fresh = pin.getConstraintJacobian(leg.model, data, cm, cd)
    message = "getConstraintJacobian now refreshes itself: the calc-first rule can be dropped"
    assert np.max(np.abs(stale - fresh)) > 1e-3, message
