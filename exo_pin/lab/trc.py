"""OpenSim's ``.trc`` marker files: read (any length unit, gaps as NaN) and write.

Inside exo-pin markers are in metres: :func:`read_trc` scales by the header's ``Units`` and
refuses a file whose numbers cannot be in that unit (a lab in millimetres flagged as metres
would put the subject kilometres away).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LabFileError

__all__ = ["UNIT_SCALE", "MarkerTable", "format_trc", "read_trc", "write_trc"]

UNIT_SCALE = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "dm": 0.1}
"""Length units a ``.trc`` may declare → metres per unit."""

LAB_SIZE_M = 30.0
"""No marker of a gait lab is farther than this from the lab's origin [m]."""


@dataclass(frozen=True)
class MarkerTable:
    """Marker trajectories: ``positions[t, k]`` is marker ``labels[k]`` at ``times[t]`` [m].

    Attributes:
        labels: the marker names, in file order.
        times: (T,) times [s] as the file has them.
        frames: (T,) frame numbers as the file has them.
        positions: (T, M, 3) positions [m]; NaN where the marker was not seen.
        rate_hz: the data rate.
        units: the unit the file declared (its values were scaled to metres).
        path: the file read (None when built in memory).
    """

    labels: tuple[str, ...]
    times: np.ndarray
    frames: np.ndarray
    positions: np.ndarray
    rate_hz: float
    units: str = "m"
    path: Path | None = None

    @property
    def where(self) -> str:
        return str(self.path) if self.path is not None else "<memory>"

    def index(self, label: str) -> int:
        """Position of marker ``label`` (LabFileError naming the labels otherwise)."""
        try:
            return self.labels.index(label)
        except ValueError:
            raise LabFileError(
                self.where, f"marker '{label}'", f"not in the file; it has {', '.join(self.labels)}"
            ) from None


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.rstrip("\r\n").split("\t")]


def read_trc(path: str | Path) -> MarkerTable:
    """Read an OpenSim ``.trc`` file (PathFileType 4), markers scaled to metres.

    Raises:
        LabFileError: unreadable file, missing header fields, unknown units, a row of the
            wrong length or a non-number (line and column named), times that do not increase,
            or values impossible in the declared unit (e.g. millimetres flagged as ``m``).
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise LabFileError(path, "file", f"cannot be read ({exc.strerror})") from exc
    if len(lines) < 6 or not lines[0].startswith("PathFileType"):
        raise LabFileError(
            path, "line 1", "not a .trc file: expected 'PathFileType' and five header lines"
        )
    keys, values = _cells(lines[1]), _cells(lines[2])
    header = dict(zip(keys, values, strict=False))
    units = header.get("Units", "")
    if units not in UNIT_SCALE:
        raise LabFileError(
            path, "line 3, 'Units'", f"{units!r}; expected one of {', '.join(UNIT_SCALE)}"
        )
    try:
        rate = float(header.get("DataRate", "nan"))
    except ValueError:
        rate = float("nan")
    names = [c for c in _cells(lines[3])[2:] if c]
    if not names:
        raise LabFileError(path, "line 4", "no marker names after 'Frame#' and 'Time'")
    width = 2 + 3 * len(names)
    table = _fast_rows(lines[5:], width)
    if table is None:  # a gap or a bad cell: row by row, for NaNs and a precise message
        table = _slow_rows(path, lines, names, width)
    times = table[:, 1]
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        k = int(np.argmax(~np.isfinite(times[1:]) | (np.diff(times) <= 0))) + 1
        raise LabFileError(
            path,
            f"data row {k + 1}, column 'Time'",
            f"{times[k]} does not increase after "
            f"{times[k - 1]} (times must be finite and strictly increasing)",
        )
    xyz = table[:, 2:].reshape(len(table), len(names), 3)
    far = np.nanmax(np.abs(xyz)) if np.any(np.isfinite(xyz)) else 0.0
    if far * UNIT_SCALE[units] > LAB_SIZE_M:
        guess = next((u for u, s in UNIT_SCALE.items() if far * s <= LAB_SIZE_M), "mm")
        raise LabFileError(
            path,
            "line 3, 'Units'",
            f"the file says {units!r} but a marker is {far:.6g} {units} from the origin "
            f"({far * UNIT_SCALE[units]:.3g} m, larger than any gait lab's {LAB_SIZE_M:g} m); "
            f"the values look like {guess!r}",
            hint=f"correct the Units field of line 3 to {guess}",
        )
    return MarkerTable(
        labels=tuple(names),
        times=times.copy(),
        frames=table[:, 0].copy(),
        positions=xyz * UNIT_SCALE[units],
        rate_hz=rate,
        units=units,
        path=path,
    )


def _fast_rows(lines: list[str], width: int) -> np.ndarray | None:
    """Every data row as numbers in one pass (NumPy's C reader), when no cell is empty and
    every cell is a number (else None: :func:`_slow_rows` names what is wrong)."""
    rows = [line.rstrip("\r\n").rstrip("\t") for line in lines if line.strip()]
    if not rows or any(r.count("\t") != width - 1 or "\t\t" in r for r in rows):
        return None
    try:
        table = np.loadtxt(rows, delimiter="\t", ndmin=2, comments=None)
    except ValueError:
        return None
    return table if table.shape == (len(rows), width) else None


def _slow_rows(path: Path, lines: list[str], names: list[str], width: int) -> np.ndarray:
    """Row by row: gaps (empty cells) as NaN, the first bad cell named."""
    rows = []
    for i, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = _cells(line)
        cells += [""] * (width - len(cells))
        if len(cells) > width and any(cells[width:]):
            raise LabFileError(
                path, f"line {i}", f"{len(cells)} cells for {len(names)} markers ({width} expected)"
            )
        try:
            rows.append([float(c) if c else np.nan for c in cells[:width]])
        except ValueError:
            bad = next(j for j, c in enumerate(cells[:width]) if c and not _is_number(c))
            what = "Frame#" if bad == 0 else "Time" if bad == 1 else names[(bad - 2) // 3]
            raise LabFileError(
                path, f"line {i}, column {bad + 1} ({what})", f"{cells[bad]!r} is not a number"
            ) from None
    if not rows:
        raise LabFileError(path, "data", "no data rows after the header")
    return np.asarray(rows)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def format_trc(table: MarkerTable, name: str, units: str = "mm") -> str:
    """The text of ``table`` as an OpenSim ``.trc`` (PathFileType 4) in ``units``; gaps blank."""
    scale = 1.0 / UNIT_SCALE[units]
    T, M = len(table.times), len(table.labels)
    rate = f"{table.rate_hz:.2f}"
    head = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{rate}\t{rate}\t{T}\t{M}\t{units}\t{rate}\t{int(table.frames[0])}\t{T}",
        "\t".join(["Frame#", "Time", *(f"{n}\t\t" for n in table.labels)]).rstrip("\t"),
        "\t".join(["", "", *(f"X{k}\tY{k}\tZ{k}" for k in range(1, M + 1))]),
        "",
    ]
    body = []
    xyz = table.positions.reshape(T, 3 * M) * scale
    for t in range(T):
        cells = [f"{v:.6f}" if np.isfinite(v) else "" for v in xyz[t]]
        body.append("\t".join([f"{int(table.frames[t])}", f"{table.times[t]:.6f}", *cells]))
    return "\n".join(head + body) + "\n"


def write_trc(path: str | Path, table: MarkerTable, units: str = "mm") -> Path:
    """Write ``table`` as an OpenSim ``.trc`` file (see :func:`format_trc`)."""
    path = Path(path)
    path.write_text(format_trc(table, path.name, units))
    return path


def select(table: MarkerTable, labels: Sequence[str]) -> np.ndarray:
    """The (T, len(labels), 3) positions of the named markers."""
    return table.positions[:, [table.index(lab) for lab in labels]]
