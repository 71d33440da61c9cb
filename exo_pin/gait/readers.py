"""Gait file readers: OpenSim ``.mot``/``.sto``, Vicon ``.gcd`` and plain CSV, by extension.

Every reader returns a :class:`MeasuredGait` (:mod:`exo_pin.gait.measured`): the four sagittal
angles as anatomy defines them, in radians, with the columns they came from and every
assumption made. The formats live in :mod:`~exo_pin.gait.opensim`, :mod:`~exo_pin.gait.gcd` and
:mod:`~exo_pin.gait.csvfile`; this module dispatches and re-exports them.
"""

from __future__ import annotations

from pathlib import Path

from .csvfile import CsvLayout, read_csv
from .gcd import GCD_KEYS, read_gcd
from .measured import (
    PLAUSIBLE_RANGE_DEG,
    QUANTITIES,
    MeasuredGait,
    checked_time,
    gait_error,
)
from .opensim import (
    OPENSIM_MODELS,
    OpenSimConvention,
    OpenSimTable,
    read_opensim,
    read_opensim_table,
)

__all__ = [
    "GCD_KEYS",
    "OPENSIM_MODELS",
    "PLAUSIBLE_RANGE_DEG",
    "QUANTITIES",
    "CsvLayout",
    "MeasuredGait",
    "OpenSimConvention",
    "OpenSimTable",
    "checked_time",
    "gait_error",
    "read_csv",
    "read_gait_file",
    "read_gcd",
    "read_opensim",
    "read_opensim_table",
]


def read_gait_file(
    path: str | Path,
    side: str = "r",
    *,
    model: str = "auto",
    csv_layout: CsvLayout | None = None,
    time_is_cycle: bool | None = None,
) -> MeasuredGait:
    """Read any supported gait file, by its extension (``.mot``, ``.sto``, ``.gcd``, ``.csv``).

    Args:
        path: the file.
        side: ``"r"`` or ``"l"``.
        model: OpenSim model family for ``.mot``/``.sto`` (see :func:`read_opensim`).
        csv_layout: the column mapping, required for ``.csv``.
        time_is_cycle: None to detect a normalised cycle, True/False to force it.

    Raises:
        GaitFileError: an unknown extension, a CSV without layout, or any reader's error.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext in (".mot", ".sto"):
        return read_opensim(path, side, model=model, time_is_cycle=time_is_cycle)
    if ext == ".gcd":
        return read_gcd(path, side)
    if ext in (".csv", ".txt", ".tsv"):
        if csv_layout is None:
            raise gait_error(
                path,
                "columns",
                "a CSV file needs a column mapping (hip, knee, ankle and optionally pelvis): "
                "pass csv_layout=CsvLayout(columns={...})",
                options=("csv_layout",),
            )
        return read_csv(path, csv_layout, side, time_is_cycle=time_is_cycle)
    raise gait_error(
        path, "extension", f"{ext or '(none)'} is not one of .mot, .sto, .gcd, .csv, .tsv, .txt"
    )
