"""Plain CSV gait files, read with a user-given column mapping, units and sign flips."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import GaitFileError
from .measured import (
    CHECK_ORDER,
    QUANTITIES,
    QUANTITY_WORDS,
    MeasuredGait,
    check_knee_excursion,
    check_range,
    checked_side,
    checked_time,
    detect_cycle_time,
    gait_error,
)

__all__ = ["CsvLayout", "read_csv"]


@dataclass(frozen=True)
class CsvLayout:
    """How to read a plain CSV gait file.

    Attributes:
        columns: quantity (``"pelvis"``, ``"hip"``, ``"knee"``, ``"ankle"``) → column name;
            ``"pelvis"`` may be left out (then θ1 = 0).
        time_column: the time column: seconds, or a cycle fraction/percentage.
        units: ``"deg"`` or ``"rad"``.
        flip: quantities whose column has the opposite sign (e.g. ``("knee",)`` for a knee
            angle negative in flexion, ``("pelvis",)`` for a tilt positive posterior).
    """

    columns: Mapping[str, str]
    time_column: str = "time"
    units: str = "deg"
    flip: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.columns) - set(QUANTITIES))
        if unknown:
            raise GaitFileError(
                f"CSV column mapping: unknown quantity {unknown[0]!r}; expected some of "
                f"{', '.join(QUANTITIES)}"
            )
        missing = [q for q in ("hip", "knee", "ankle") if q not in self.columns]
        if missing:
            raise GaitFileError(
                f"CSV column mapping: no column for {missing[0]!r}; hip, knee and ankle "
                "are required (pelvis is optional)"
            )
        if self.units not in ("deg", "rad"):
            raise GaitFileError(
                f"CSV units must be 'deg' or 'rad', however they are {self.units!r}"
            )
        used: dict[str, str] = {}
        for quantity, col in self.columns.items():
            if col in used:
                raise GaitFileError(
                    f"CSV column mapping: column '{col}' is mapped to both {used[col]} and "
                    f"{quantity}: each quantity needs its own column",
                    options=("csv_layout",),
                )
            used[col] = quantity
        bad = sorted(set(self.flip) - set(QUANTITIES))
        if bad:
            raise GaitFileError(
                f"CSV flip: unknown quantity {bad[0]!r}; expected some of {', '.join(QUANTITIES)}"
            )


def read_csv(
    path: str | Path,
    layout: CsvLayout,
    side: str = "r",
    *,
    time_is_cycle: bool | None = None,
) -> MeasuredGait:
    """Read a plain CSV (comma, semicolon or tab separated) with a user column mapping.

    Args:
        path: the file; its first row holds the column names.
        layout: which columns, units and sign flips.
        side: ``"r"`` or ``"l"`` (recorded; the columns already are one side's).
        time_is_cycle: None to detect a normalised cycle, True/False to force it.

    Raises:
        GaitFileError: a missing column, an empty or non-numeric cell, non-increasing time,
            implausible ranges.
    """
    side = checked_side(side)
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise gait_error(path, "file", "not a text file (binary?): expected a CSV") from None
    except OSError as exc:
        raise gait_error(path, "file", f"cannot be read ({exc.strerror})") from exc
    raw_lines = text.splitlines()
    first = next((i for i, s in enumerate(raw_lines) if s.strip()), None)
    if first is None:
        raise gait_error(path, "line 1", "empty file: expected a header row of column names")
    head = raw_lines[first]
    delimiter = max((",", ";", "\t"), key=head.count)
    reader = csv.reader(raw_lines[first:], delimiter=delimiter)
    names = [s.strip() for s in next(reader)]
    rows = [(first + 2 + k, r) for k, r in enumerate(reader) if any(c.strip() for c in r)]
    if not rows:
        raise gait_error(path, f"line {first + 2}", "no data rows after the header")

    def column(name: str, purpose: str) -> np.ndarray:
        if names.count(name) > 1:
            where = " and ".join(str(i + 1) for i, n in enumerate(names) if n == name)
            raise gait_error(
                path,
                f"column '{name}'",
                f"the header names {names.count(name)} columns '{name}' (columns {where}): "
                "which one is meant is ambiguous; rename them so that each name is unique",
            )
        if name not in names:
            raise gait_error(
                path,
                f"column '{name}'",
                f"missing (needed for {purpose}); the file has columns {', '.join(names)}",
            )
        j = names.index(name)
        out = np.empty(len(rows))
        for k, (line, row) in enumerate(rows):
            cell = row[j].strip() if j < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                shown = repr(cell) if cell else "an empty cell"
                raise gait_error(
                    path,
                    f"line {line}, column '{name}'",
                    f"{shown} where a finite number was expected",
                )
            out[k] = value
        return out

    lines = [line for line, _ in rows]
    assumptions: list[str] = []
    time = checked_time(path, column(layout.time_column, "the time"), lines, layout.time_column)
    time, is_cycle = detect_cycle_time(time, time_is_cycle, assumptions)
    scale = math.pi / 180.0 if layout.units == "deg" else 1.0
    angles: dict[str, np.ndarray] = {}
    raw: dict[str, np.ndarray] = {}
    rules = []
    for q in QUANTITIES:
        if q not in layout.columns:
            assumptions.append("θ1 = 0: no pelvis column given")
            continue
        name = layout.columns[q]
        sign = -1.0 if q in layout.flip else 1.0
        raw[q] = column(name, QUANTITY_WORDS[q])
        angles[q] = sign * raw[q] * scale
        rules.append(f"{QUANTITY_WORDS[q]} = {'−' if sign < 0 else '+'}{name}")
    assumptions.append(f"user column mapping in {layout.units}: " + "; ".join(rules))
    for q in CHECK_ORDER:
        if q in angles:
            check_range(
                path, q, layout.columns[q], angles[q], raw[q], lines, f"units {layout.units}"
            )
    check_knee_excursion(path, layout.columns["knee"], angles["knee"], layout.units == "deg")
    return MeasuredGait(
        source=str(path),
        side=side,
        time=time,
        time_is_cycle=is_cycle,
        angles_rad=angles,
        columns={q: layout.columns[q] for q in angles},
        assumptions=tuple(assumptions),
    )
