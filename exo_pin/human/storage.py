"""OpenSim storage files (``.mot``/``.sto``): read them checked, write them as OpenSim does.

A storage file is a header of ``key=value`` lines (the first line may be the storage's name),
closed by ``endheader``, then a line of tab-separated column labels starting with ``time``, then
one row of numbers per frame. Reading checks what OpenSim would silently accept or choke on:
a missing ``endheader``, rows of the wrong length, non-numbers and NaN (named by file, column and
time), duplicate columns and a time column that does not increase. Writing follows OpenSim's
``Storage::print``: name, ``version=1``, ``nRows``, ``nColumns``, ``inDegrees``, ``endheader``,
the labels, and ``%16.8f`` numbers separated by tabs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from .storage_numbers import parse_table

__all__ = [
    "ErrorFactory",
    "Storage",
    "StorageTable",
    "coordinate_label",
    "format_storage",
    "read_storage",
    "read_storage_table",
    "write_storage",
]


@dataclass(frozen=True)
class Storage:
    """The contents of an OpenSim storage file.

    Attributes:
        path: the file read (None for a storage built in memory).
        name: the storage's name (the first header line when it holds no ``=``).
        header: ``key → value`` of the header's ``key=value`` lines.
        labels: the data column labels in file order (``time`` excluded).
        time: (N,) times [s], strictly increasing.
        data: (N, len(labels)) values, all finite.
        in_degrees: the header's ``inDegrees`` flag (False when absent, as OpenSim assumes).
    """

    path: Path | None
    name: str
    header: Mapping[str, str]
    labels: tuple[str, ...]
    time: np.ndarray
    data: np.ndarray
    in_degrees: bool
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {k: i for i, k in enumerate(self.labels)})

    @property
    def where(self) -> str:
        """The file name for messages (``<memory>`` when not read from a file)."""
        return str(self.path) if self.path is not None else "<memory>"

    def has(self, label: str) -> bool:
        """Whether the storage has the data column ``label``."""
        return label in self._index

    def column(self, label: str) -> np.ndarray:
        """One data column (a copy).

        Raises:
            MotionFileError: there is no such column.
        """
        if label not in self._index:
            raise MotionFileError(
                self.where,
                f"column '{label}'",
                f"not found; the file has columns {', '.join(self.labels)}",
            )
        return self.data[:, self._index[label]].copy()

    def columns_with_prefix(self, prefix: str) -> tuple[str, ...]:
        """The labels starting with ``prefix``, in file order (OpenSim's identifier match)."""
        if not prefix:
            return ()
        return tuple(label for label in self.labels if label.startswith(prefix))


def coordinate_label(label: str) -> str:
    """OpenSim 4 state labels ``/jointset/hip_r/hip_flexion_r/value`` → ``hip_flexion_r``."""
    parts = [p for p in label.strip().split("/") if p]
    if len(parts) >= 2 and parts[-1] == "value":
        return parts[-2]
    return label.strip()


#: How a reader builds its errors: ``error(path, element, problem)``.
ErrorFactory = Callable[[Path, str, str], Exception]


@dataclass(frozen=True)
class StorageTable:
    """A storage file's cells, split and parsed, before any judgement of their values.

    The one reader of ``.mot``/``.sto`` files (:func:`read_storage_table`) returns it;
    :func:`read_storage` (the wearer's pipeline) and :func:`exo_pin.gait.opensim.read_opensim_table`
    (the measured gait) each apply their own checks to it.

    Attributes:
        path: the file.
        name: the storage's name (the first header line when it holds no ``=``).
        header: ``key → value`` of the header's ``key=value`` lines.
        labels: every column label in file order, ``time`` included, as written.
        data: (N, len(labels)) numbers; NaN where a cell is empty or not a number.
        lines: (N,) the 1-based file line of each row.
        bad: ``(row, column, text)`` of each cell that is not a finite number, in file order.
    """

    path: Path
    name: str
    header: Mapping[str, str]
    labels: tuple[str, ...]
    data: np.ndarray
    lines: np.ndarray
    bad: tuple[tuple[int, int, str], ...]


def _split(line: str, width: int | None = None) -> list[str]:
    """A line's cells (tab-separated when it holds a tab, else whitespace-separated), stripped;
    trailing empty cells (the tabs OpenSim leaves in some files) are dropped beyond ``width``."""
    cells = line.split("\t") if "\t" in line else line.split()
    cells = [c.strip() for c in cells]
    while cells and not cells[-1] and (width is None or len(cells) > width):
        cells.pop()
    return cells


def read_storage_table(
    path: str | Path,
    error: ErrorFactory = MotionFileError,
    *,
    header_name: str = "OpenSim storage header",
    check_labels: Callable[[Path, tuple[str, ...], int], None] | None = None,
) -> StorageTable:
    """Read the header, labels and cells of an OpenSim ``.mot``/``.sto`` file.

    Args:
        path: the file.
        error: how the caller's errors are built (its error class and message shape).
        header_name: how the expected header is named in the message for a missing one.
        check_labels: called with ``(path, labels, 1-based line)`` before the rows are read.

    Raises:
        the ``error`` built for: a file that cannot be read, no ``endheader``, no label line,
        a row of the wrong length, or no data rows.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise error(path, "file", f"cannot be read ({exc.strerror})") from exc
    end = next((i for i, s in enumerate(lines) if s.strip().lower() == "endheader"), None)
    if end is None:
        raise error(
            path,
            "header",
            f"no 'endheader' line: expected an {header_name} (name, version=…, "
            "nRows=…, nColumns=…, inDegrees=yes|no, endheader) before the column labels",
        )
    header: dict[str, str] = {}
    name = ""
    for i, raw in enumerate(lines[:end]):
        if "=" in raw:
            key, _, value = raw.partition("=")
            header[key.strip()] = value.strip()
        elif i == 0:
            name = raw.strip()
    label_at = next((i for i in range(end + 1, len(lines)) if lines[i].strip()), None)
    if label_at is None:
        raise error(path, f"line {end + 2}", "expected the column labels after endheader")
    labels = tuple(_split(lines[label_at]))
    if check_labels is not None:
        check_labels(path, labels, label_at + 1)
    rows = lines[label_at + 1 :]
    if all(map(str.strip, rows)):  # no blank line (one C pass): every line is a row
        row_lines = list(range(label_at + 2, len(lines) + 1))
    else:
        row_lines = [i + 1 for i in range(label_at + 1, len(lines)) if lines[i].strip()]
        rows = [lines[i - 1] for i in row_lines]
    if not row_lines:
        raise error(path, "data", "no data rows after the column labels")
    table = parse_table(rows, len(labels))  # one conversion of the whole block
    bad: list[tuple[int, int, str]] = []
    if table is None or not np.all(np.isfinite(table)):  # find each bad cell and its text
        table = _slow_table(path, rows, row_lines, len(labels), error, bad)
    return StorageTable(
        path=path,
        name=name,
        header=header,
        labels=labels,
        data=table,
        lines=np.array(row_lines, dtype=int),
        bad=tuple(bad),
    )


def _storage_labels(path: Path, labels: tuple[str, ...], line: int) -> None:
    """The storage's rule for labels: ``time`` first, each label once."""
    if not labels or labels[0].lower() != "time":
        raise MotionFileError(
            path,
            f"line {line} (column labels)",
            f"the first column is {labels[0] if labels else 'missing'!r}, expected 'time'",
        )
    seen: dict[str, int] = {}
    for j, label in enumerate(labels):
        if label in seen:
            raise MotionFileError(
                path,
                f"column '{label}'",
                f"appears twice (columns {seen[label] + 1} and {j + 1}); each label must be unique",
            )
        seen[label] = j


def read_storage(path: str | Path) -> Storage:
    """Read and check an OpenSim ``.mot``/``.sto`` file.

    Args:
        path: the file.

    Raises:
        MotionFileError: the file cannot be read, has no ``endheader``, no ``time`` first
            column, a row of the wrong length, a cell that is not a finite number (named by
            column and time), duplicate column labels, or times that do not increase.
    """
    raw = read_storage_table(path, check_labels=_storage_labels)
    path, labels, table = raw.path, raw.labels, raw.data
    row_lines = raw.lines
    text_bad = next(((r, c, t) for r, c, t in raw.bad if not _is_float(t)), None)
    if text_bad is not None:
        r, c, text = text_bad
        raise MotionFileError(
            path, f"line {row_lines[r]}, column '{labels[c]}'", f"{text!r} is not a number"
        )
    if raw.bad:
        r, c, _text = raw.bad[0]
        when = f"time {table[r, 0]:.6g} s" if c else "the time column"
        raise MotionFileError(
            path,
            f"line {row_lines[r]}, column '{labels[c]}' ({when})",
            f"{float(table[r, c])} where a finite number was expected "
            f"({len(raw.bad)} non-finite cells in the file)",
        )
    time = table[:, 0]
    steps = np.diff(time)
    if steps.size and not np.all(steps > 0):
        k = int(np.argmax(steps <= 0))
        raise MotionFileError(
            path,
            f"line {row_lines[k + 1]}, column 'time'",
            f"time {time[k + 1]:.9g} s does not increase after {time[k]:.9g} s "
            "(times must be strictly increasing)",
        )
    in_degrees = raw.header.get("inDegrees", "no").strip().lower() in ("yes", "true", "1")
    return Storage(
        path=path,
        name=raw.name,
        header=raw.header,
        labels=labels[1:],
        time=time.copy(),
        data=np.ascontiguousarray(table[:, 1:]),
        in_degrees=in_degrees,
    )


def _slow_table(
    path: Path,
    rows: list[str],
    row_lines: list[int],
    width: int,
    error: ErrorFactory,
    bad: list[tuple[int, int, str]],
) -> np.ndarray:
    """Parse row by row: raise at a row of the wrong length; NaN (and an entry in ``bad``)
    for each cell that is not a finite number."""
    table = np.full((len(rows), width), np.nan)
    for r, (line, number) in enumerate(zip(rows, row_lines, strict=True)):
        cells = _split(line, width)
        if len(cells) != width:
            raise error(
                path,
                f"line {number}",
                f"{len(cells)} cells where {width} were expected (one per column label)",
            )
        for c, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                bad.append((r, c, cell))
            table[r, c] = value
    return table


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def format_storage(
    name: str,
    labels: Sequence[str],
    time: np.ndarray,
    data: np.ndarray,
    *,
    in_degrees: bool = False,
    description: str = "",
) -> str:
    """The text OpenSim's ``Storage::print`` writes for these columns (``time`` prepended).

    ``description`` lines go before ``endheader``, where OpenSim writes a storage's description.
    """
    time = np.asarray(time, dtype=float)
    data = np.asarray(data, dtype=float).reshape(time.size, len(labels))
    if not (np.all(np.isfinite(time)) and np.all(np.isfinite(data))):
        raise MotionFileError(name, "data", "non-finite values: refusing to write them")
    head = [
        name,
        "version=1",
        f"nRows={time.size}",
        f"nColumns={len(labels) + 1}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        *[line for line in description.splitlines() if line.strip()],
        "endheader",
        "\t".join(("time", *labels)),
    ]
    table = np.column_stack([time, data])
    row = "\t".join(["%16.8f"] * table.shape[1])  # as f"{v:16.8f}", one format a row
    body = [row % tuple(values) for values in table.tolist()]
    return "\n".join(head + body) + "\n"


def write_storage(
    path: str | Path,
    name: str,
    labels: Sequence[str],
    time: np.ndarray,
    data: np.ndarray,
    *,
    in_degrees: bool = False,
    description: str = "",
) -> Path:
    """Write columns as an OpenSim storage file (see :func:`format_storage`); returns the path."""
    path = Path(path)
    text = format_storage(name, labels, time, data, in_degrees=in_degrees, description=description)
    path.write_text(text)
    return path
