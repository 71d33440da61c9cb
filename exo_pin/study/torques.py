"""The torque study over one gait cycle: gait fit → closed-loop motion → torques → summary.

This is what ``exo-pin torques`` computes; the writers (CSV, JSON, PNG) live in the CLI and
:mod:`exo_pin.report.plots`. The gait cycle is sampled uniformly, ``t_i = i·T/N`` for ``i < N``
(no repeated end point), so sums over the samples are exact periodic quadratures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics.inverse import TorqueResult, Trajectory, leg_torques, work_per_joint
from ..dynamics.spring import SpringLaw
from ..errors import ClosureError, ParameterError
from ..gait import GaitCycle, GaitFit, GaitTrial, fit_gait, load_default_gait, load_gait
from ..mechanism.leg import load_leg
from ..mechanism.model import Mechanism

__all__ = [
    "CSV_COLUMNS",
    "DEFAULT_SAMPLES",
    "JOINTS",
    "MIN_SAMPLES",
    "GaitInput",
    "TorqueStudy",
    "csv_table",
    "format_summary",
    "load_gait_input",
    "run_torque_study",
    "sample_cycle",
    "summarise",
]

JOINTS = ("waist", "hip", "knee", "ankle")
DEFAULT_SAMPLES = 100
MIN_SAMPLES = 20
"""Fewest samples per cycle: below it the quadratures (work, spring energy) are too coarse."""
"""Samples per gait cycle (the study samples every 0.02 s: ~55 per 1.1 s stride)."""

CSV_COLUMNS = (
    "time_s",
    *(f"theta_{j}_rad" for j in JOINTS),
    *(f"dtheta_{j}_rad_s" for j in JOINTS),
    *(f"ddtheta_{j}_rad_s2" for j in JOINTS),
    "alpha_rad",
    "beta_rad",
    "beta1_rad",
    "spring_length_m",
    "spring_compression_m",
    "spring_force_N",
    *(f"tau_{j}_Nm" for j in JOINTS),
    *(f"tau_{j}_nospring_Nm" for j in JOINTS),
    "knee_pin_force_x_N",
    "knee_pin_force_y_N",
    "cs_pin_force_x_N",
    "cs_pin_force_y_N",
)


@dataclass(frozen=True)
class GaitInput:
    """A measured gait and its Fourier fit (eq. 21)."""

    trial: GaitTrial
    cycle: GaitCycle
    fit: GaitFit

    @property
    def source(self) -> str:
        return str(self.trial.source)


def load_gait_input(path: str | Path | None = None, side: str = "r") -> GaitInput:
    """The default gait (``gaitutils``' normative ``normal.gcd``) or a gait file, fitted."""
    trial, cycle = load_default_gait() if path is None else load_gait(path, side=side)
    return GaitInput(trial, cycle, fit_gait(trial, cycle))


def sample_cycle(fit: GaitFit, n_samples: int = DEFAULT_SAMPLES) -> Trajectory:
    """``θ, θ̇, θ̈`` of the fit at ``n_samples`` uniform times over one period ``[0, T)``."""
    integer = isinstance(n_samples, int | np.integer) and not isinstance(n_samples, bool)
    if not integer or n_samples < MIN_SAMPLES:
        raise ParameterError(
            f"--samples must be an integer >= {MIN_SAMPLES}, however it is {n_samples!r}"
        )
    t = np.arange(int(n_samples)) * fit.period_s / int(n_samples)
    th, dth, ddth = fit.evaluate(t)
    return Trajectory(t, th, dth, ddth, source=Path(str(fit.source)).name)


@dataclass(frozen=True)
class TorqueStudy:
    """Everything ``exo-pin torques`` reports."""

    gait: GaitInput
    mech: Mechanism
    result: TorqueResult
    summary: dict[str, Any]


def run_torque_study(
    gait: GaitInput,
    spring: SpringLaw | None = None,
    *,
    n_samples: int = DEFAULT_SAMPLES,
    mech: Mechanism | None = None,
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
        assert mech.params is not None
        spring = SpringLaw.from_user(
            mech.params.k_N_per_mm, mech.params.F0_N, float(mech.spring_reference_length_m)
        )
    traj = sample_cycle(gait.fit, n_samples)
    try:
        result = leg_torques(mech, traj, spring, check_limits=check_stroke)
    except ClosureError as exc:
        raise _in_file_time(exc, gait) from None
    summary = summarise(result, gait.fit.period_s)
    assert mech.params is not None
    lo, hi = mech.params.stroke_m
    outside = (result.spring_length_m < lo) | (result.spring_length_m > hi)
    summary["spring"]["out_of_stroke_fraction"] = float(np.mean(outside))
    summary["spring"]["out_of_stroke_times_s"] = [float(v) for v in traj.time_s[outside]]
    return TorqueStudy(gait, mech, result, summary)


def _in_file_time(exc: ClosureError, gait: GaitInput) -> ClosureError:
    """The same error, its time told in the gait file's time (the cycle starts at its start)."""
    t = getattr(exc, "time_s", None)
    if t is None:
        return exc
    name = Path(str(gait.source)).name
    file_t = gait.cycle.start_s + float(t)
    if gait.trial.time_s.size and gait.cycle.method.startswith("whole normalised"):
        where = f"at {100 * float(t) / gait.cycle.period_s:.1f} % of the cycle of {name}"
    else:
        where = f"at t = {file_t:.4f} s of {name}"
    return type(exc)(exc.angles_deg, exc.condition, where)


def _change_pct(new: float, old: float) -> float | None:
    return None if old == 0 else 100.0 * (new - old) / old


def summarise(result: TorqueResult, period_s: float) -> dict[str, Any]:
    """Per joint: peak and RMS torque with/without the spring, change [%], work; the spring."""
    tau, tau0 = result.tau_Nm, result.tau_nospring_Nm
    t = result.trajectory.time_s
    pos, neg = work_per_joint(result.power_W, t, period_s)
    pos0, neg0 = work_per_joint(result.power_nospring_W, t, period_s)
    joints = {}
    for i, name in enumerate(JOINTS):
        peak, peak0 = float(np.max(np.abs(tau[:, i]))), float(np.max(np.abs(tau0[:, i])))
        rms, rms0 = (
            float(np.sqrt(np.mean(tau[:, i] ** 2))),
            float(np.sqrt(np.mean(tau0[:, i] ** 2))),
        )
        joints[name] = {
            "peak_Nm": peak,
            "peak_nospring_Nm": peak0,
            "peak_change_pct": _change_pct(peak, peak0),
            "rms_Nm": rms,
            "rms_nospring_Nm": rms0,
            "rms_change_pct": _change_pct(rms, rms0),
            "positive_work_J": float(pos[i]),
            "negative_work_J": float(neg[i]),
            "positive_work_nospring_J": float(pos0[i]),
            "negative_work_nospring_J": float(neg0[i]),
        }
    p_s = result.spring_power_W
    w = period_s / t.size
    f = result.spring_force_N
    x = result.spring_compression_m
    sp = result.spring
    return {
        "joints": joints,
        "spring": {
            "k_N_per_mm": sp.k_N_per_mm,
            "F0_N": sp.F0_N,
            "compression_only": sp.compression_only,
            "reference_length_m": sp.reference_length_m,
            "peak_force_N": float(np.max(np.abs(f))),
            "min_force_N": float(np.min(f)),
            "max_force_N": float(np.max(f)),
            "length_min_m": float(np.min(result.spring_length_m)),
            "length_max_m": float(np.max(result.spring_length_m)),
            "stroke_used_m": float(np.ptp(result.spring_length_m)),
            "compression_min_m": float(np.min(x)),
            "compression_max_m": float(np.max(x)),
            "energy_stored_J": float(np.sum(np.maximum(-p_s, 0)) * w),
            "energy_returned_J": float(np.sum(np.maximum(p_s, 0)) * w),
            "slack_fraction": float(np.mean(result.spring_slack)),
            "slack_times_s": [float(v) for v in t[result.spring_slack]],
        },
        "n_samples": int(t.size),
        "period_s": float(period_s),
        "pin_forces": {
            "knee_pin_peak_N": float(np.max(np.linalg.norm(result.knee_pin_force_N, axis=1))),
            "cs_pin_peak_N": float(np.max(np.linalg.norm(result.cs_pin_force_N, axis=1))),
        },
    }


def csv_table(result: TorqueResult) -> NDArray[np.float64]:
    """The rows of ``torques.csv`` in :data:`CSV_COLUMNS` order, shape ``(N, 31)``."""
    tr = result.trajectory
    cols: list[NDArray[np.float64]] = [
        tr.time_s[:, None],
        tr.q_act,
        tr.v_act,
        tr.a_act,
        result.alpha_rad[:, None],
        result.beta_rad[:, None],
        result.beta1_rad[:, None],
        result.spring_length_m[:, None],
        result.spring_compression_m[:, None],
        result.spring_force_N[:, None],
        result.tau_Nm,
        result.tau_nospring_Nm,
        result.knee_pin_force_N,
        result.cs_pin_force_N,
    ]
    table = np.hstack(cols)
    assert table.shape[1] == len(CSV_COLUMNS)
    return table


def format_summary(study: TorqueStudy, progress: Callable[[str], None] | None = None) -> str:
    """The printed table of ``exo-pin torques``."""
    s = study.summary
    sp = s["spring"]
    lines = [
        f"gait: {study.gait.source} (side {study.gait.trial.side}), period {s['period_s']:.3f} s, "
        f"{s['n_samples']} samples",
        f"spring: k = {sp['k_N_per_mm']:g} N/mm, F0 = {sp['F0_N']:g} N"
        + (", compression-only" if sp["compression_only"] else "")
        + f", L_ref = {sp['reference_length_m'] * 1000:.2f} mm",
        "",
        "torque the wearer supplies; change = with the spring against without; "
        "W+/W- = positive/negative work per cycle (with the spring)",
        f"{'joint':<7} {'peak [N·m]':>11} {'no spring':>10} {'change':>8}"
        f" {'RMS [N·m]':>11} {'no spring':>10} {'change':>8} {'W+ [J]':>8} {'W- [J]':>8}",
    ]
    for name, j in s["joints"].items():

        def pct(v: float | None) -> str:
            return "n/a" if v is None else f"{v:+.1f}%"

        lines.append(
            f"{name:<7} {j['peak_Nm']:>11.3f} {j['peak_nospring_Nm']:>10.3f}"
            f" {pct(j['peak_change_pct']):>8}"
            f" {j['rms_Nm']:>11.3f} {j['rms_nospring_Nm']:>10.3f} {pct(j['rms_change_pct']):>8}"
            f" {j['positive_work_J']:>8.3f} {j['negative_work_J']:>8.3f}"
        )
    lines += [
        "",
        f"spring force {sp['min_force_N']:.1f} … {sp['max_force_N']:.1f} N (peak |F| "
        f"{sp['peak_force_N']:.1f} N); length {sp['length_min_m'] * 1000:.1f} … "
        f"{sp['length_max_m'] * 1000:.1f} mm (stroke used {sp['stroke_used_m'] * 1000:.1f} mm, "
        f"compression {sp['compression_min_m'] * 1000:.1f} … "
        f"{sp['compression_max_m'] * 1000:.1f} mm)",
        f"spring energy per cycle: stored {sp['energy_stored_J']:.3f} J, returned "
        f"{sp['energy_returned_J']:.3f} J",
    ]
    if sp["compression_only"]:
        lines.append(
            f"compression-only spring slack over {sp['slack_fraction']:.1%} of the cycle"
            + (
                f" (t = {sp['slack_times_s'][0]:.3f} … {sp['slack_times_s'][-1]:.3f} s)"
                if sp["slack_times_s"]
                else ""
            )
        )
    if sp.get("out_of_stroke_fraction"):
        times = sp["out_of_stroke_times_s"]
        lines.append(
            f"WARNING: the CS is outside its stroke over {sp['out_of_stroke_fraction']:.1%} "
            f"of the cycle (t = {times[0]:.3f} … {times[-1]:.3f} s): this gait does not "
            "fit the exoskeleton as built (stroke check disabled)"
        )
    pf = s["pin_forces"]
    lines.append(
        f"peak pin loads: knee pin {pf['knee_pin_peak_N']:.1f} N, CS pin "
        f"{pf['cs_pin_peak_N']:.1f} N"
    )
    return "\n".join(lines)
