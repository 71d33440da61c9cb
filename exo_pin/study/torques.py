"""The torque study over one gait cycle: gait fit → closed-loop motion → torques → summary.

This is what ``exo-pin torques`` computes; the summary is typed (:mod:`.summary`), and the
printed table and the CSV rows are :mod:`exo_pin.report.torques_table`, the figures
:mod:`exo_pin.report.plots`. The gait cycle is sampled uniformly, ``t_i = i·T/N`` for ``i < N``
(no repeated end point), so sums over the samples are exact periodic quadratures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..dynamics.inverse import Trajectory
from ..dynamics.leg_torques import TorqueResult, leg_torques
from ..dynamics.spring import SpringLaw
from ..errors import ClosureError, ParameterError
from ..gait.fourier import GaitFit
from ..gait.gait_input import GaitInput
from ..mechanism.leg import Leg, load_leg
from ..numbers import fixed
from ..selfcheck import (
    Check,
    checks_record,
    loop_residual_check,
    spring_energy_check,
    spring_force_check,
)
from ..vocabulary import HUMAN_JOINTS
from .gait_checks import gait_checks
from .summary import TorqueSummary, summarise

__all__ = [
    "DEFAULT_SAMPLES",
    "JOINTS",
    "MIN_SAMPLES",
    "TorqueStudy",
    "run_torque_study",
    "sample_cycle",
]

JOINTS = HUMAN_JOINTS
DEFAULT_SAMPLES = 100
MIN_SAMPLES = 20
"""Fewest samples per cycle: below it the quadratures (work, spring energy) are too coarse."""
"""Samples per gait cycle (the study samples every 0.02 s: ~55 per 1.1 s stride)."""


def sample_cycle(fit: GaitFit, n_samples: int = DEFAULT_SAMPLES) -> Trajectory:
    """``θ, θ̇, θ̈`` of the fit at ``n_samples`` uniform times over one period ``[0, T)``."""
    integer = isinstance(n_samples, int | np.integer) and not isinstance(n_samples, bool)
    if not integer or n_samples < MIN_SAMPLES:
        raise ParameterError(
            f"n_samples must be an integer >= {MIN_SAMPLES}, however it is {n_samples!r}",
            options=("n_samples",),
        )
    t = np.arange(int(n_samples)) * fit.period_s / int(n_samples)
    th, dth, ddth = fit.evaluate(t)
    return Trajectory(t, th, dth, ddth, source=Path(str(fit.source)).name)


CONVENTIONS = (
    "study frame: x forward, y down; torques positive in the direction of positive joint angle; "
    "pin forces: rear chain on front chain"
)
"""What the numbers of ``summary.json`` mean (its ``conventions``)."""


@dataclass(frozen=True)
class TorqueStudy:
    """Everything ``exo-pin torques`` reports."""

    gait: GaitInput
    mech: Leg
    result: TorqueResult
    summary: TorqueSummary

    def checks(self) -> list[Check]:
        """The run's self-checks: the gait's (its cycle and fit), the loops' closure at every
        sample, the spring's energy over the cycle and its peak force against its rating."""
        from ..mechanism.closure import worst_loop_residual

        q, sp = self.result.motion.q, self.summary.spring
        n = self.summary.n_samples
        return [
            *gait_checks(self.gait),
            loop_residual_check(worst_loop_residual(self.mech, q), q.shape[0]),
            spring_energy_check(sp.energy_stored_J, sp.energy_returned_J, n),
            spring_force_check(sp.peak_force_N, self.mech.params.F_max_N),
        ]

    def record(self, checks: list[Check] | None = None) -> dict[str, Any]:
        """The JSON-ready ``summary.json``: the numbers, the self-checks (``checks``, default
        :meth:`checks`), the gait, the parameters and the conventions."""
        params = self.mech.params
        return {
            **self.summary.record(),
            "self_checks": checks_record(self.checks() if checks is None else checks),
            "gait": self.gait.record(),
            "parameters": {
                "params_file": str(self.mech.params_path or ""),
                **{k: getattr(params, k) for k in params.names()},
            },
            "conventions": CONVENTIONS,
        }


def run_torque_study(
    gait: GaitInput,
    spring: SpringLaw | None = None,
    *,
    n_samples: int = DEFAULT_SAMPLES,
    mech: Leg | None = None,
    check_stroke: bool = True,
) -> TorqueStudy:
    """Sample the gait, close the loops, solve the torques with and without the spring.

    Args:
        gait: the fitted gait.
        spring: the CS spring law (default: the parameter file's ``k``, ``F0``).
        n_samples: samples per cycle.
        mech: the leg (default the committed one).
        check_stroke: stop when the CS leaves its stroke ``[l7, l6 + l7]``; with ``False`` the
            torques are computed anyway and the samples outside are reported in the summary.

    Raises:
        ClosureError, StrokeError: the gait leaves the workspace (names the time and angles).
    """
    mech = mech if mech is not None else load_leg()
    if spring is None:
        spring = SpringLaw.from_user(
            mech.params.k_N_per_mm, mech.params.F0_N, mech.reference_length_m
        )
    traj = sample_cycle(gait.fit, n_samples)
    try:
        result = leg_torques(mech, traj, spring, check_limits=check_stroke)
    except ClosureError as exc:
        raise _in_file_time(exc, gait) from None
    summary = summarise(result, gait.fit.period_s, mech.params.stroke_m)
    return TorqueStudy(gait, mech, result, summary)


def _in_file_time(exc: ClosureError, gait: GaitInput) -> ClosureError:
    """The same error, its time told in the gait file's time (the cycle starts at its start)."""
    t = getattr(exc, "time_s", None)
    if t is None or gait.cycle is None:
        return exc
    name = Path(str(gait.source)).name
    if gait.cycle.method.startswith("whole normalised"):
        where = f"at {100 * float(t) / gait.cycle.period_s:.1f} % of the cycle of {name}"
    else:
        where = f"at t = {fixed(gait.cycle.start_s + float(t))} s of {name}"
    return type(exc)(exc.angles_deg, exc.condition, where)
