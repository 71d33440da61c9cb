"""OpenSim as the reference of the human tests: the shared examples and re-runs of its ID tool."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from exo_pin.human.storage import read_storage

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


def opensim():
    """The ``opensim`` module (test-only), quiet; skips when absent."""
    osim = pytest.importorskip("opensim")
    osim.Logger.setLevelString("error")
    osim.Logger.removeFileSink()  # no opensim.log in the working folder
    return osim


def run_opensim_id(
    setup: Path,
    out_dir: Path,
    *,
    lowpass_hz: float | None = None,
    start: float | None = None,
    end: float | None = None,
    external_loads: Path | None = None,
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Re-run ``osim.InverseDynamicsTool(setup)`` with results in ``out_dir``.

    Returns:
        (labels, times, data) of OpenSim's output ``.sto``.
    """
    osim = opensim()
    here = os.getcwd()
    os.chdir(setup.parent)  # OpenSim reads model_file relative to the working folder
    try:
        tool = osim.InverseDynamicsTool(str(setup))
        tool.setResultsDir(str(out_dir))
        tool.setOutputGenForceFileName("opensim_id.sto")
        if lowpass_hz is not None:
            tool.setLowpassCutoffFrequency(lowpass_hz)
        if start is not None:
            tool.setStartTime(start)
        if end is not None:
            tool.setEndTime(end)
        if external_loads is not None:
            tool.setExternalLoadsFileName(str(external_loads))
        assert tool.run()
    finally:
        os.chdir(here)
    st = read_storage(out_dir / "opensim_id.sto")
    return st.labels, st.time, st.data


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
