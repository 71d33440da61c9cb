"""At the edge: the torque study as the printed table of ``exo-pin torques`` and the rows of
``torques.csv``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..vocabulary import HUMAN_JOINTS

if TYPE_CHECKING:
    from ..dynamics.leg_torques import TorqueResult
    from ..study.torques import TorqueStudy

__all__ = ["CSV_COLUMNS", "csv_table", "format_summary"]

JOINTS = HUMAN_JOINTS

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
    return np.hstack(cols)


def format_summary(study: TorqueStudy) -> str:
    """The printed table of ``exo-pin torques``."""
    s = study.summary
    sp = s.spring
    lines = [
        f"gait: {study.gait.source} (side {study.gait.side}), period {s.period_s:.3f} s, "
        f"{s.n_samples} samples",
        f"spring: k = {sp.k_N_per_mm:g} N/mm, F0 = {sp.F0_N:g} N"
        + (", compression-only" if sp.compression_only else "")
        + f", L_ref = {sp.reference_length_m * 1000:.2f} mm",
        "",
        "torque the wearer supplies; change = with the spring against without; "
        "W+/W- = positive/negative work per cycle (with the spring)",
        f"{'joint':<7} {'peak [N·m]':>11} {'no spring':>10} {'change':>8}"
        f" {'RMS [N·m]':>11} {'no spring':>10} {'change':>8} {'W+ [J]':>8} {'W- [J]':>8}",
    ]

    def pct(v: float | None) -> str:
        return "n/a" if v is None else f"{v:+.1f}%"

    for name, j in s.joints.items():
        lines.append(
            f"{name:<7} {j.peak_Nm:>11.3f} {j.peak_nospring_Nm:>10.3f} {pct(j.peak_change_pct):>8}"
            f" {j.rms_Nm:>11.3f} {j.rms_nospring_Nm:>10.3f} {pct(j.rms_change_pct):>8}"
            f" {j.positive_work_J:>8.3f} {j.negative_work_J:>8.3f}"
        )
    lines += [
        "",
        f"spring force {sp.min_force_N:.1f} … {sp.max_force_N:.1f} N (peak |F| "
        f"{sp.peak_force_N:.1f} N); length {sp.length_min_m * 1000:.1f} … "
        f"{sp.length_max_m * 1000:.1f} mm (stroke used {sp.stroke_used_m * 1000:.1f} mm, "
        f"compression {sp.compression_min_m * 1000:.1f} … "
        f"{sp.compression_max_m * 1000:.1f} mm)",
        f"spring energy per cycle: stored {sp.energy_stored_J:.3f} J, returned "
        f"{sp.energy_returned_J:.3f} J",
    ]
    if sp.compression_only:
        lines.append(
            f"compression-only spring slack over {sp.slack_fraction:.1%} of the cycle"
            + (
                f" (t = {sp.slack_times_s[0]:.3f} … {sp.slack_times_s[-1]:.3f} s)"
                if sp.slack_times_s
                else ""
            )
        )
    if sp.out_of_stroke_fraction:
        times = sp.out_of_stroke_times_s
        lines.append(
            f"WARNING: the CS is outside its stroke over {sp.out_of_stroke_fraction:.1%} "
            f"of the cycle (t = {times[0]:.3f} … {times[-1]:.3f} s): this gait does not "
            "fit the exoskeleton as built (stroke check disabled)"
        )
    lines.append(
        f"peak pin loads: knee pin {s.knee_pin_peak_N:.1f} N, CS pin {s.cs_pin_peak_N:.1f} N"
    )
    return "\n".join(lines)
