"""Vicon ``.gcd`` normative curves: mean and SD at every 2 % of the gait cycle.

A ``.gcd`` file is a list of ``!Key`` blocks, one ``mean SD`` row each; keys may carry a
``Right``/``Left`` prefix. The project's default gait is such a file (gaitutils' ``normal.gcd``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .measured import (
    CHECK_ORDER,
    QUANTITY_WORDS,
    MeasuredGait,
    check_range,
    checked_side,
    gait_error,
)

__all__ = ["GCD_KEYS", "read_gcd"]

#: The ``.gcd`` keys of the four quantities (Plug-in Gait conventions: pelvic tilt positive
#: anterior, hip and knee positive in flexion, ankle positive in dorsiflexion).
GCD_KEYS: dict[str, str] = {
    "pelvis": "PelvicTilt",
    "hip": "HipFlexExt",
    "knee": "KneeFlexExt",
    "ankle": "DorsiPlanFlex",
}
_GCD_EVENTS = {
    "FootOff": "toe_off_{s}",
    "OppositeFootOff": "toe_off_{o}",
    "OppositeFootContact": "heel_strike_{o}",
}


def _parse_gcd(path: Path) -> dict[str, tuple[int, np.ndarray]]:
    """``!Key`` blocks of a ``.gcd`` file → (line of the key, (rows, columns) numbers)."""
    try:
        lines = path.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise gait_error(path, "file", f"cannot be read ({exc.strerror})") from exc
    blocks: dict[str, tuple[int, list[list[float]]]] = {}
    key: str | None = None
    for i, raw in enumerate(lines):
        s = raw.strip().strip("\x1a").strip()  # DOS files may end with a ^Z
        if not s or s.startswith(("#", "$")):
            continue
        if s.startswith("!"):
            key = s[1:].split()[0] if s[1:].split() else ""
            blocks[key] = (i + 1, [])
            continue
        if key is None:
            continue  # the $PREFIXES list and other preamble
        try:
            row = [float(x) for x in s.split()]
        except ValueError as exc:
            raise gait_error(
                path, f"line {i + 1} (!{key})", f"{s!r} where numbers (mean SD) were expected"
            ) from exc
        if not all(math.isfinite(v) for v in row):
            raise gait_error(path, f"line {i + 1} (!{key})", f"{s!r}: expected finite numbers")
        blocks[key][1].append(row)
    if not blocks:
        raise gait_error(
            path, "header", "no '!Variable' blocks: expected a Vicon GCD file (e.g. !KneeFlexExt)"
        )
    out: dict[str, tuple[int, np.ndarray]] = {}
    for k, (line, rows) in blocks.items():
        width = max((len(r) for r in rows), default=0)
        out[k] = (line, np.array([r + [math.nan] * (width - len(r)) for r in rows], dtype=float))
    return out


def _gcd_block(
    blocks: Mapping[str, tuple[int, np.ndarray]], key: str, side: str
) -> tuple[str, int, np.ndarray] | None:
    prefix = "Right" if side == "r" else "Left"
    for name in (prefix + key, key):
        if name in blocks:
            line, values = blocks[name]
            return name, line, values
    return None


def _stride_time_from_cadence(path: Path, name: str, cadence: float) -> tuple[float, str]:
    """Stride time [s] from a ``.gcd`` cadence, whose unit the format leaves open."""
    if 0.3 <= cadence <= 3.0:
        return 1.0 / cadence, f"{cadence:g} read as strides per second"
    if 30.0 <= cadence <= 300.0:
        return 120.0 / cadence, f"{cadence:g} read as steps per minute"
    raise gait_error(
        path,
        f"!{name}",
        f"cadence {cadence:g} is neither strides per second (0.3…3) nor steps per minute "
        "(30…300): give the stride time instead",
    )


def read_gcd(path: str | Path, side: str = "r") -> MeasuredGait:
    """Read Vicon ``.gcd`` normative curves (mean and SD at every 2 % of the cycle).

    Uses ``!PelvicTilt`` (if present), ``!HipFlexExt``, ``!KneeFlexExt`` and
    ``!DorsiPlanFlex`` (or their ``Right``/``Left``-prefixed forms) in degrees, Plug-in Gait
    signs; the stride time from ``!Cadence`` when present; the foot-off and opposite-foot
    events as cycle fractions.

    Args:
        path: the file.
        side: ``"r"`` or ``"l"`` (chooses ``Right…``/``Left…`` keys when the file has them).

    Raises:
        GaitFileError: a key missing, a non-numeric row, blocks of different lengths, or an
            implausible range.
    """
    side = checked_side(side)
    path = Path(path)
    blocks = _parse_gcd(path)
    assumptions: list[str] = []
    angles: dict[str, np.ndarray] = {}
    sds: dict[str, np.ndarray] = {}
    columns: dict[str, str] = {}
    lines_of: dict[str, int] = {}
    sided = False
    for q, key in GCD_KEYS.items():
        found = _gcd_block(blocks, key, side)
        if found is None:
            if q == "pelvis":
                assumptions.append(f"θ1 = 0: the file has no pelvis (!{key})")
                continue
            raise gait_error(
                path,
                f"!{key}",
                f"missing (needed for {QUANTITY_WORDS[q]}); the file has "
                f"{', '.join('!' + k for k in blocks)}",
            )
        name, line, values = found
        sided = sided or name != key
        if values.shape[0] < 2 or values.shape[1] < 1 or np.isnan(values[:, 0]).any():
            raise gait_error(path, f"!{name} (line {line})", "expected one 'mean SD' row per 2 %")
        angles[q] = np.radians(values[:, 0])
        if values.shape[1] >= 2 and not np.isnan(values[:, 1]).any():
            sds[q] = np.radians(values[:, 1])
        columns[q] = name
        lines_of[q] = line
    counts = {q: a.size for q, a in angles.items()}
    if len(set(counts.values())) != 1:
        shown = ", ".join(f"!{columns[q]} {n}" for q, n in counts.items())
        raise gait_error(path, "rows", f"the curves have different lengths ({shown})")
    n = counts["hip"]
    step = 100.0 / (n - 1)
    assumptions.append(
        f"{n} rows per curve: read as 0…100 % of one gait cycle in steps of {step:.3g} %"
    )
    if not sided:
        assumptions.append(f"normative curves without side prefix: used for side {side}")
    assumptions.append(
        "signs (Plug-in Gait): p = +PelvicTilt (positive anterior), hip flexion = +HipFlexExt, "
        "knee flexion = +KneeFlexExt, ankle dorsiflexion = +DorsiPlanFlex"
    )
    row_lines = {q: np.arange(n) + lines_of[q] + 1 for q in angles}
    for q in CHECK_ORDER:
        if q in angles:
            deg = np.degrees(angles[q])
            check_range(path, q, "!" + columns[q], angles[q], deg, row_lines[q], "degrees")
    stride_time_s = None
    found = _gcd_block(blocks, "Cadence", side)
    if found is not None and found[2].size:
        name, _, values = found
        stride_time_s, how = _stride_time_from_cadence(path, name, float(values[0, 0]))
        text = f"!{name} {how}: stride time {stride_time_s:.4g} s"
        length = _gcd_block(blocks, "StrideLength", side)
        if length is not None and length[2].size:
            stride_m = float(length[2][0, 0]) / 1000.0
            text += f" (with !{length[0]} {stride_m:.4g} m: {stride_m / stride_time_s:.3g} m/s)"
        assumptions.append(text)
    events: dict[str, tuple[float, ...]] = {}
    other = "l" if side == "r" else "r"
    for key, template in _GCD_EVENTS.items():
        found = _gcd_block(blocks, key, side)
        if found is not None and found[2].size:
            events[template.format(s=side, o=other)] = (float(found[2][0, 0]) / 100.0,)
    return MeasuredGait(
        source=str(path),
        side=side,
        time=np.linspace(0.0, 1.0, n),
        time_is_cycle=True,
        angles_rad=angles,
        columns=columns,
        assumptions=tuple(assumptions),
        sd_rad=sds,
        stride_time_s=stride_time_s,
        events_cycle=events,
    )
