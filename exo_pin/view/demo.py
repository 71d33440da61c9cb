"""A plausible gait-like closed-loop motion of the leg, for when no gait is at hand."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..checks import positive
from ..errors import ParameterError
from ..mechanism.closure import solve_closure
from ..mechanism.leg import Leg

__all__ = ["leg_trajectory_demo"]


def leg_trajectory_demo(
    mech: Leg, n: int = 60, *, period_s: float = 1.1
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A plausible gait-like closed-loop motion of the leg, until a measured gait is used.

    Sinusoids over one cycle with gait-like amplitudes (study conventions): waist
    ``θ1 = 2°·sin 2φ``, hip ``θ2 = 20°·cos φ`` (flexed at heel strike), knee
    ``θ3 = 30°·(1 + cos(φ − φ_k))`` in ``[0°, 60°]`` peaking at 72 % of the cycle (swing), ankle
    ``θ4 = 10°·sin φ``; ``φ = 2π·t/period``. Each sample is closed with
    :func:`~exo_pin.mechanism.closure.solve_closure`, warm-started from the previous one; the
    knee never extends past 0°, which keeps the CS inside its stroke.

    Args:
        mech: the leg (its actuated joints are ``waist, hip, knee, ankle``).
        n: samples over one cycle (the last one is one step before the cycle's end).
        period_s: the cycle's period [s].

    Returns:
        ``q`` ``(n, nq)`` and ``times_s`` ``(n,)``; the motion is periodic with ``period_s``.
    """
    if int(n) < 2:
        raise ParameterError(f"n must be at least 2 samples, however it is {n}")
    positive("period_s", period_s)
    times = np.asarray(np.arange(int(n)) * (period_s / int(n)), dtype=np.float64)
    phi = 2 * math.pi * times / period_s
    deg = math.pi / 180
    theta = np.column_stack(
        [
            2 * deg * np.sin(2 * phi),
            20 * deg * np.cos(phi),
            30 * deg * (1 + np.cos(phi - 2 * math.pi * 0.72)),
            10 * deg * np.sin(phi),
        ]
    )
    order = [list(mech.actuated).index(j) for j in mech.names.human]
    q = np.array(mech.q_reference, dtype=float)
    out = np.empty((int(n), mech.model.nq))
    data = mech.new_data()
    for i, th in enumerate(theta):
        q_act = np.empty(len(mech.actuated))
        q_act[order] = th
        q = solve_closure(mech, q_act, q_guess=q, data=data).q
        out[i] = q
    return out, times
