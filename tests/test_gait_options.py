"""One way to give a gait: the same options for gait, torques, optimise and view, a fit record
accepted as a gait, and every assumption printed on screen."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from exo_pin.cli import build_parser, main

GAIT_OPTIONS = [
    "--grf",
    "g.mot",
    "--heel-strikes",
    "0.1",
    "1.2",
    "--stride-time",
    "1.3",
    "--model",
    "gait2392",
    "--threshold-n",
    "25",
    "--no-grf-search",
    "--columns",
    "hip=H,knee=K,ankle=A",
    "--time-column",
    "t",
    "--time-kind",
    "seconds",
    "--units",
    "rad",
    "--flip",
    "knee",
    "--side",
    "l",
]
EXPECTED = {
    "grf": "g.mot",
    "heel_strikes": [0.1, 1.2],
    "stride_time": 1.3,
    "model": "gait2392",
    "threshold_n": 25.0,
    "no_grf_search": True,
    "columns": "hip=H,knee=K,ankle=A",
    "time_column": "t",
    "time_kind": "seconds",
    "units": "rad",
    "flip": "knee",
    "side": "l",
}


@pytest.mark.parametrize("command", ["gait", "torques", "optimise", "view"])
def test_every_command_takes_the_same_gait_options(command: str) -> None:
    extra = ["walk.csv"] if command == "gait" else ["--gait", "walk.csv"]
    args = build_parser().parse_args([command, *extra, *GAIT_OPTIONS])
    assert {k: getattr(args, k) for k in EXPECTED} == EXPECTED


def test_view_takes_params() -> None:
    assert build_parser().parse_args(["view", "--params", "mine.toml"]).params == "mine.toml"


def _torques(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_a_fit_record_gives_the_torques_of_its_gait(tmp_path: Path, capsys) -> None:
    """Two routes: the default gait fitted now, and the fit ``exo-pin gait`` wrote."""
    assert main(["gait", "--out", str(tmp_path / "fit")]) == 0
    record = tmp_path / "fit" / "normal_fourier.json"
    assert main(["torques", "--samples", "30", "--out", str(tmp_path / "direct")]) == 0
    direct_out = capsys.readouterr().out
    argv = ["torques", "--gait", str(record), "--samples", "30", "--out", str(tmp_path / "rec")]
    assert main(argv) == 0
    record_out = capsys.readouterr().out
    direct, again = (_torques(tmp_path / d / "torques.csv") for d in ("direct", "rec"))
    for column in direct:
        np.testing.assert_allclose(again[column], direct[column], rtol=0, atol=1e-9)
    assert "not refitted" in record_out and "not refitted" not in direct_out
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["gait"]["source"].endswith("normal.gcd")  # the fit's own source
    assert not (tmp_path / "rec" / "gait_fit.png").exists()  # no samples to draw the fit over


def test_every_assumption_is_printed(tmp_path: Path, capsys) -> None:
    assert main(["torques", "--samples", "20", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assumptions = summary["gait"]["assumptions"]
    assert any("stride time" in a for a in assumptions)
    for text in assumptions:
        assert f"    - {text}" in out


def test_a_file_that_is_no_fit_record_is_refused(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "walk_fourier.json"
    bad.write_text(json.dumps({"format": "something else"}))
    assert main(["torques", "--gait", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (
        f"exo-pin torques: error: {bad}: not an 'exo-pin gait fourier fit v1' record (format "
        "'something else'); expected the *_fourier.json that exo-pin gait writes"
    )
    bad.write_text('{"format": "exo-pin gait fourier fit v1", "joints": []}')
    assert main(["torques", "--gait", str(bad), "--out", str(tmp_path)]) == 2
    assert "the fit record lacks the key" in capsys.readouterr().err
