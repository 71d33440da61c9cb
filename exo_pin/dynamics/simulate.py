"""Forward dynamics of a closed-loop mechanism: Pinocchio's ``constraintDynamics`` + RK4.

Used to verify the inverse dynamics: torques computed for a gait, fed back here, must
reproduce the gait. Pinocchio's convention is ``M·ddq + h = τ + Jᵀλ`` with the loop
constraints enforced at the acceleration level (``J·ddq + γ = 0``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ExoPinError, ParameterError
from ..mechanism.model import Mechanism

__all__ = ["ForwardDynamics", "SimulationResult", "simulate"]


class ForwardDynamics:
    """``ddq = f(q, v, τ)`` of a mechanism with its loops closed (one reusable workspace).

    The 3-D point constraints of a planar mechanism have an identically zero out-of-plane
    row; Pinocchio's ``constraintDynamics`` returns NaN for that with ``mu = 0``, so a tiny
    proximal regularisation (``mu = 1e-12``) is used: it converges in a few iterations to the
    rigid solution.
    """

    def __init__(
        self, mech: Mechanism, mu: float = 1e-12, accuracy: float = 1e-10, max_iter: int = 20
    ) -> None:
        self.mech = mech
        self.model = mech.model
        self.data = mech.new_data()
        self.cmodels = mech.constraint_models
        self.cdatas = pin.StdVec_RigidConstraintData()
        for cm in self.cmodels:
            self.cdatas.append(cm.createData())
        pin.initConstraintDynamics(self.model, self.data, self.cmodels, self.cdatas)
        self.settings = pin.ProximalSettings(accuracy, mu, max_iter)

    def __call__(
        self, q: NDArray[np.float64], v: NDArray[np.float64], tau: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        ddq = pin.constraintDynamics(
            self.model, self.data, q, v, tau, self.cmodels, self.cdatas, self.settings
        )
        out = np.array(ddq, copy=True)
        if not np.all(np.isfinite(out)):
            raise ExoPinError("constraintDynamics returned non-finite accelerations")
        return out


@dataclass(frozen=True)
class SimulationResult:
    """A simulated motion: times [s], ``q`` and ``v`` of every joint, shape ``(N, nv)``."""

    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]


def simulate(
    mech: Mechanism,
    q0: NDArray[np.float64],
    v0: NDArray[np.float64],
    generalized_force: Callable[
        [float, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]
    ],
    t_end_s: float,
    dt_s: float = 1e-3,
    t0_s: float = 0.0,
) -> SimulationResult:
    """Integrate the constrained dynamics with classical RK4 at a fixed step.

    Args:
        mech: the mechanism.
        q0, v0: an assembled initial state (consistent with the loops).
        generalized_force: ``τ(t, q, v)`` on every joint, shape ``(nv,)`` (actuated torques
            placed on their joints plus passive forces such as the spring).
        t_end_s: end time [s].
        dt_s: step [s] (the last step is shortened to land on ``t_end_s``).
        t0_s: start time [s].
    """
    if not (dt_s > 0 and t_end_s > t0_s):
        raise ParameterError(
            f"need dt_s > 0 and t_end_s > t0_s, got dt_s={dt_s}, [{t0_s}, {t_end_s}]"
        )
    fd = ForwardDynamics(mech)
    n_steps = int(np.ceil((t_end_s - t0_s) / dt_s - 1e-9))
    times = np.empty(n_steps + 1)
    Q = np.empty((n_steps + 1, mech.model.nv))
    V = np.empty_like(Q)
    t, q, v = t0_s, np.array(q0, float), np.array(v0, float)
    times[0], Q[0], V[0] = t, q, v

    def f(t_: float, q_: NDArray[np.float64], v_: NDArray[np.float64]) -> NDArray[np.float64]:
        return fd(q_, v_, generalized_force(t_, q_, v_))

    for i in range(1, n_steps + 1):
        h = min(dt_s, t_end_s - t)
        k1v = f(t, q, v)
        k1q = v
        k2q = v + 0.5 * h * k1v
        k2v = f(t + 0.5 * h, q + 0.5 * h * k1q, k2q)
        k3q = v + 0.5 * h * k2v
        k3v = f(t + 0.5 * h, q + 0.5 * h * k2q, k3q)
        k4q = v + h * k3v
        k4v = f(t + h, q + h * k3q, k4q)
        q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        t = t + h
        times[i], Q[i], V[i] = t, q, v
    return SimulationResult(times, Q, V)
