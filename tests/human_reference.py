"""OpenSim as the reference of the human tests: the shared examples, and how to compare."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from .conftest import SHARED

OPENSIM_DATA = SHARED / "data" / "opensim"
G10 = OPENSIM_DATA / "Gait10dof18musc"
G2354 = OPENSIM_DATA / "Gait2354_Simbody"
SETUPS = {
    "Gait10dof18musc": G10 / "ID" / "walk_Setup_ID.xml",
    "Gait2354": G2354 / "subject01_Setup_InverseDynamics.xml",
}
STORED = {
    "Gait10dof18musc": G10 / "ID" / "Results" / "subject01_walk_ID.sto",
    "Gait2354": G2354 / "ResultsInverseDynamics" / "inverse_dynamics_opensim46.sto",
}


def shared(path: Path) -> Path:
    """A shared file, or skip saying what is missing."""
    if not path.exists():
        pytest.skip(f"shared OpenSim data not found at {path} (../shared beside the project)")
    return path


def worst_column(result, labels, times, data) -> tuple[str, float]:
    """(label, max |exo-pin − OpenSim| / peak |OpenSim|) of the worst column, frames matched."""
    assert result.times.shape == times.shape, (result.times.shape, times.shape)
    # OpenSim prints times with 8 decimals
    assert np.abs(result.times - times).max() < 1e-8
    assert set(labels) == set(result.labels), (sorted(labels), sorted(result.labels))
    worst = ("", -1.0)
    for j, lab in enumerate(labels):
        ref = data[:, j]
        peak = np.abs(ref).max()
        err = np.abs(result.column(lab) - ref).max()
        rel = float(err / peak) if peak > 1e-6 else float(err)  # all-zero columns: absolute
        if rel > worst[1]:
            worst = (lab, rel)
    return worst
