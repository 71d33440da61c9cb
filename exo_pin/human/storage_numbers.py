"""The numeric block of a storage file in one conversion, equal to ``float`` of each cell.

A ``.mot``/``.sto`` file is mostly a block of decimal numbers (a GRF file: 1501 rows of 19
columns). Parsed number by number, by ``float`` or by ``np.fromstring`` (~200 ns a number on
a busy 2-core machine), it costs more than the inverse dynamics that use it. A large
tab-separated block is therefore converted by pyarrow's CSV reader (a dependency already, for
the sweep's parquet files; imported on the first large block, ~0.2 s once a process) in one
C++ pass (~30 ns a number) whose numbers are correctly rounded, so each is the double
``float`` gives; a small block, or one separated by spaces, by ``np.fromstring``.

:func:`parse_table` returns None at the first doubt: a row with another number of cells, an
empty cell, or a cell that either converter refuses (pyarrow refuses ``1_0``, which ``float``
reads; both refuse ``abc``). The caller (``human/storage.py``) then parses cell by cell, and a
non-finite number (a ``NaN`` cell, or pyarrow's ``nan(123)``) sends it there too, so every
message names the file, line, column and text as before. Without pyarrow installed, every block
goes to ``np.fromstring``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

__all__ = ["ARROW_MIN_CELLS", "parse_table"]

ARROW_MIN_CELLS = 10_000
"""Blocks of at least this many cells go to pyarrow (below it, ``np.fromstring`` is as fast)."""


def parse_table(rows: Sequence[str], width: int) -> np.ndarray | None:
    """The ``(len(rows), width)`` numbers of ``rows``; None at any doubt.

    Args:
        rows: the data rows of a storage file, none of them blank.
        width: the number of cells each row must hold (>= 1).

    Returns:
        the numbers, each the double ``float(cell)`` gives (the caller sends a NaN or an
        infinity to its cell-by-cell reader), or None when a row holds another number of
        cells, a cell is empty or a converter refuses it.
    """
    if not rows or width < 1:
        return None
    if "\t" in rows[0]:  # cells separated by tabs: count them (an empty cell is one)
        stripped = list(map(str.rstrip, rows))  # OpenSim leaves trailing tabs in some files
        if len(rows) * width >= ARROW_MIN_CELLS:  # pyarrow counts each row's cells itself
            try:
                return _arrow_table("\n".join(stripped), width)
            except ImportError:  # an install without pyarrow: np.fromstring below
                pass
        if any(r.count("\t") != width - 1 for r in stripped):
            return None
    elif any(len(r.split()) != width for r in rows):
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # older numpy warns where it stops at a non-number
            flat = np.fromstring("\n".join(rows), dtype=float, sep=" ")
    except ValueError:  # numpy 2 raises there
        return None
    if flat.size != len(rows) * width:
        return None
    return flat.reshape(len(rows), width)


def _arrow_table(text: str, width: int) -> np.ndarray | None:
    """Tab-separated rows of ``width`` cells converted by pyarrow's CSV reader, or None.

    Raises:
        ImportError: pyarrow is not installed.
    """
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    names = [str(j) for j in range(width)]
    try:
        table = pa_csv.read_csv(
            pa.py_buffer(text.encode("utf-8")),
            read_options=pa_csv.ReadOptions(column_names=names, use_threads=False),
            parse_options=pa_csv.ParseOptions(delimiter="\t", quote_char=False),
            convert_options=pa_csv.ConvertOptions(
                column_types=dict.fromkeys(names, pa.float64()), null_values=[]
            ),
        )
    except pa.ArrowException:  # a row of another length, a cell it cannot convert
        return None
    if table.num_rows != text.count("\n") + 1:
        return None
    out = np.empty((table.num_rows, width))
    for j, column in enumerate(table.columns):
        out[:, j] = column.to_numpy()
    return out
