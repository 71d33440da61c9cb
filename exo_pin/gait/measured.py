"""What every gait reader returns, and the checks they share.

:class:`MeasuredGait` holds the four sagittal angles *as anatomy defines them* (anterior pelvic
tilt, hip flexion, knee flexion, ankle dorsiflexion) in radians, before the mapping onto the
model's ``θ1…θ4`` (:mod:`exo_pin.gait.trial`). The checks refuse values that cannot be right
with a :class:`~exo_pin.errors.GaitFileError` naming the file, the line or column, and what was
expected (:data:`PLAUSIBLE_RANGE_DEG`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import GaitFileError

__all__ = [
    "CHECK_ORDER",
    "MIN_KNEE_EXCURSION_DEG",
    "PLAUSIBLE_RANGE_DEG",
    "QUANTITIES",
    "QUANTITY_WORDS",
    "MeasuredGait",
    "check_knee_excursion",
    "check_range",
    "checked_side",
    "checked_time",
    "detect_cycle_time",
    "gait_error",
]

QUANTITIES: tuple[str, ...] = ("pelvis", "hip", "knee", "ankle")

QUANTITY_WORDS = {
    "pelvis": "anterior pelvic tilt",
    "hip": "hip flexion",
    "knee": "knee flexion",
    "ankle": "ankle dorsiflexion",
}

#: Ranges outside which an angle cannot be a human joint angle in walking [deg] (generous:
#: they catch radians read as degrees, degrees read as radians and flipped conventions).
PLAUSIBLE_RANGE_DEG: dict[str, tuple[float, float]] = {
    "pelvis": (-60.0, 60.0),
    "hip": (-90.0, 150.0),
    "knee": (-30.0, 160.0),
    "ankle": (-90.0, 90.0),
}

CHECK_ORDER = ("knee", "hip", "ankle", "pelvis")  # the knee's range is the most telling

#: A walking knee moves by ~60°; less than this excursion over a whole file [deg] means
#: the numbers are radians labelled as degrees (or not a walking trial).
MIN_KNEE_EXCURSION_DEG = 5.0


def gait_error(
    path: object, where: str, problem: str, options: tuple[str, ...] = ()
) -> GaitFileError:
    """Build the one shape of message every gait error has: ``file: where: problem``.

    Args:
        path: the file at fault.
        where: the line, row, column or key inside it.
        problem: what is wrong and what was expected.
        options: the keyword options of :func:`~exo_pin.gait.load_gait` that would fix it.
    """
    return GaitFileError(f"{path}: {where}: {problem}", options=options)


@dataclass(frozen=True)
class MeasuredGait:
    """Sagittal angles as measured, before the mapping onto the model.

    Attributes:
        source: the file read.
        side: ``"r"`` or ``"l"``.
        time: (N,) the file's time column: seconds, or the cycle fraction 0…1 when
            ``time_is_cycle`` (percent columns are already divided by 100).
        time_is_cycle: whether ``time`` is a fraction of one gait cycle.
        angles_rad: quantity (see :data:`QUANTITIES`) → (N,) angle [rad]; ``"pelvis"`` may
            be absent.
        sd_rad: quantity → (N,) standard deviation [rad] (normative curves only), else empty.
        columns: quantity → the file column (or key) it was read from.
        assumptions: every assumption and sign rule used, in words.
        stride_time_s: the stride time the file itself gives (``.gcd`` cadence) [s], if any.
        events_cycle: event name → cycle fractions (``.gcd`` foot-off/contact), if any.
    """

    source: str
    side: str
    time: np.ndarray
    time_is_cycle: bool
    angles_rad: Mapping[str, np.ndarray]
    columns: Mapping[str, str]
    assumptions: tuple[str, ...]
    sd_rad: Mapping[str, np.ndarray] = field(default_factory=dict)
    stride_time_s: float | None = None
    events_cycle: Mapping[str, tuple[float, ...]] = field(default_factory=dict)


def checked_time(
    path: Path, time: np.ndarray, lines: Sequence[int] | np.ndarray, column: str
) -> np.ndarray:
    """Check a time column is strictly increasing; name the first offending line if not.

    Args:
        path: the file (for the message).
        time: (N,) the column.
        lines: (N,) the 1-based file line of each value.
        column: the column's name.

    Raises:
        GaitFileError: two successive times do not increase.
    """
    steps = np.diff(time)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise gait_error(
            path,
            f"line {lines[k]}, column '{column}'",
            f"time {time[k]:g} does not increase after {time[k - 1]:g} on line {lines[k - 1]} "
            "(expected strictly increasing times)",
        )
    return time


def detect_cycle_time(
    time: np.ndarray, time_is_cycle: bool | None, assumptions: list[str]
) -> tuple[np.ndarray, bool]:
    """Decide whether a time column is a cycle fraction (0…1) or a percentage (0…100).

    Args:
        time: (N,) the file's time column.
        time_is_cycle: None to detect (starts at 0 and ends at exactly 1 or 100), True to
            force a cycle (rescaled to 0…1), False for seconds.
        assumptions: the list the decision is recorded in (appended to).

    Returns:
        The time (seconds, or the cycle fraction 0…1) and whether it is a cycle fraction.
    """
    if time_is_cycle is False:
        return time, False
    starts_at_zero = abs(time[0]) < 1e-9
    if starts_at_zero and abs(time[-1] - 100.0) < 1e-6:
        assumptions.append("time column runs 0…100: read as percent of one gait cycle")
        return time / 100.0, True
    if starts_at_zero and abs(time[-1] - 1.0) < 1e-9:
        assumptions.append("time column runs 0…1: read as the fraction of one gait cycle")
        return time, True
    if time_is_cycle:
        span = time[-1] - time[0]
        assumptions.append(
            f"time column ({time[0]:g}…{time[-1]:g}) read as one gait cycle, as asked"
        )
        return (time - time[0]) / span, True
    return time, False


def check_range(
    path: Path,
    quantity: str,
    column: str,
    values_rad: np.ndarray,
    file_values: np.ndarray,
    lines: Sequence[int] | np.ndarray,
    hint: str,
) -> None:
    """Refuse an angle outside :data:`PLAUSIBLE_RANGE_DEG`, naming the worst cell.

    Args:
        path: the file.
        quantity: which of :data:`QUANTITIES`.
        column: the column (or key) it came from.
        values_rad: (N,) the angle as read and converted [rad].
        file_values: (N,) the numbers as written in the file.
        lines: (N,) the 1-based file line of each value.
        hint: how the file's numbers were interpreted (units).
    """
    lo, hi = PLAUSIBLE_RANGE_DEG[quantity]
    deg = np.degrees(values_rad)
    outside = np.flatnonzero((deg < lo) | (deg > hi))
    if outside.size:
        k = int(outside[np.argmax(np.abs(deg[outside]))])
        raise gait_error(
            path,
            f"line {lines[k]}, column '{column}'",
            f"{QUANTITY_WORDS[quantity]} of {deg[k]:.4g}° (file value {file_values[k]:g}, "
            f"{hint}) is implausible: expected {lo:g}° to {hi:g}°; check the units and the "
            "sign convention",
        )


def check_knee_excursion(path: Path, column: str, knee_rad: np.ndarray, in_degrees: bool) -> None:
    """Refuse a knee that barely moves in a file said to be in degrees: radians mislabelled.

    Args:
        path: the file.
        column: the knee column.
        knee_rad: (N,) knee flexion as read [rad].
        in_degrees: whether the file's numbers were read as degrees.
    """
    excursion_deg = float(np.degrees(knee_rad.max() - knee_rad.min()))
    if in_degrees and excursion_deg < MIN_KNEE_EXCURSION_DEG:
        raise gait_error(
            path,
            f"column '{column}'",
            f"knee flexion spans only {excursion_deg:.3g}° over the file (a walking knee "
            f"moves ~60°, expected at least {MIN_KNEE_EXCURSION_DEG:g}°): are the values "
            "radians labelled as degrees?",
        )


def checked_side(side: str) -> str:
    """``side`` if it is ``"r"`` or ``"l"``, else a :class:`GaitFileError`."""
    if side not in ("r", "l"):
        raise GaitFileError(f"side must be 'r' or 'l', however it is {side!r}")
    return side
