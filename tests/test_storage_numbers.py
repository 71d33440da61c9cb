"""The storage reader's one conversion of the numeric block equals ``float`` of every cell.

Large tab-separated blocks go through pyarrow, small or space-separated ones through
``np.fromstring``: both must give, bit for bit, the double ``float(cell)`` gives, and leave
every doubt (a row of another length, an empty cell, a text either refuses) to the
cell-by-cell reader, whose messages name the file, line, column and text.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from exo_pin.errors import MotionFileError
from exo_pin.human.storage import read_storage
from exo_pin.human.storage_numbers import ARROW_MIN_CELLS, parse_table

WIDTH = 7
BIG = ARROW_MIN_CELLS // WIDTH + 10  # rows: above the pyarrow threshold
SMALL = 20


def _cells(rng: np.random.Generator, rows: int) -> list[list[str]]:
    """Numbers as storage files write them: %16.8f, %.17g, short decimals, exponents, ±0."""
    values = rng.normal(scale=10.0 ** rng.integers(-6, 6, (rows, WIDTH)))
    fmt = ["%16.8f", "%.17g", "%.7f", "%g", "%.10e", "%.3f", "%d"]
    cells = [[fmt[j] % values[i, j] for j in range(WIDTH)] for i in range(rows)]
    cells[0][:4] = ["0", "-0", "-0.0075", "745.4661142"]
    cells[1][:3] = ["1e-320", "9007199254740993", "0.1000000000000000055511151231257827"]
    return cells


@pytest.mark.parametrize("rows", [SMALL, BIG])
@pytest.mark.parametrize("sep", ["\t", "\t\t", " "])
def test_the_block_equals_float_of_every_cell(rng, rows: int, sep: str) -> None:
    cells = _cells(rng, rows)
    if sep == "\t\t":  # OpenSim's trailing tabs
        lines = ["\t".join(r) + "\t\t" for r in cells]
    else:
        lines = [sep.join(r) for r in cells]
    table = parse_table(lines, WIDTH)
    expected = np.array([[float(c) for c in r] for r in cells])
    assert table is not None
    assert table.view(np.int64).tolist() == expected.view(np.int64).tolist()  # bit for bit


@pytest.mark.parametrize("rows", [SMALL, BIG])
@pytest.mark.parametrize(
    "bad_row",
    [
        "1\t2\t3\t4\t5\t6",  # a cell short
        "1\t2\t3\t4\t5\t6\t7\t8",  # a cell more
        "1\t2\t\t4\t5\t6\t7",  # an empty cell
        "1\t2\t3\tx4\t5\t6\t7",  # not a number
        "1\t2\t3\t1_0\t5\t6\t7",  # float reads it, pyarrow not: the cell-by-cell reader decides
    ],
)
def test_every_doubt_goes_to_the_cell_by_cell_reader(rng, rows: int, bad_row: str) -> None:
    lines = ["\t".join(r) for r in _cells(rng, rows)]
    lines[rows // 2] = bad_row
    table = parse_table(lines, WIDTH)
    assert table is None or not np.all(np.isfinite(table))


def _storage(tmp_path: Path, rng, bad: str | None = None) -> tuple[Path, np.ndarray]:
    t = np.arange(BIG) * 0.01
    data = rng.normal(size=(BIG, WIDTH - 1))
    rows = ["\t".join(f"{v:.8f}" for v in (t[i], *data[i])) for i in range(BIG)]
    if bad is not None:
        rows[BIG - 3] = rows[BIG - 3].rsplit("\t", 1)[0] + "\t" + bad
    labels = "\t".join(["time", *[f"c{j}" for j in range(1, WIDTH)]])
    path = tmp_path / "big.mot"
    path.write_text(f"big\nversion=1\ninDegrees=no\nendheader\n{labels}\n" + "\n".join(rows))
    return path, np.column_stack([t, data])


def test_a_large_file_reads_as_float_reads_it(tmp_path: Path, rng) -> None:
    path, _ = _storage(tmp_path, rng)
    st = read_storage(path)
    lines = path.read_text().splitlines()[5:]
    expected = np.array([[float(c) for c in line.split("\t")] for line in lines])
    assert np.array_equal(st.time, expected[:, 0]) and np.array_equal(st.data, expected[:, 1:])
    path, _ = _storage(tmp_path, rng, bad="1_0")  # not pyarrow's, but float's: read as 10
    assert read_storage(path).data[BIG - 3, -1] == 10.0


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        ("x1", ["'x1' is not a number"]),
        ("NaN", ["nan where a finite number", "time "]),
        ("NA", ["'NA' is not a number"]),
    ],
)
def test_a_bad_cell_in_a_large_file_is_named(tmp_path: Path, rng, bad: str, words) -> None:
    path, _ = _storage(tmp_path, rng, bad=bad)
    with pytest.raises(MotionFileError) as err:
        read_storage(path)
    text = str(err.value)
    assert (
        str(path) in text and f"line {5 + BIG - 3 + 1}" in text and f"column 'c{WIDTH - 1}'" in text
    )
    for w in words:
        assert w in text


def test_without_pyarrow_the_large_block_reads_the_same(rng, monkeypatch) -> None:
    lines = ["\t".join(r) for r in _cells(rng, BIG)]
    with_arrow = parse_table(lines, WIDTH)
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # `import pyarrow` raises ImportError
    without = parse_table(lines, WIDTH)
    assert with_arrow is not None and without is not None
    assert with_arrow.view(np.int64).tolist() == without.view(np.int64).tolist()
