"""``exo-pin torques``: the files and the table a user gets, and the errors they see."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from exo_pin.cli import main
from exo_pin.report.figure_worker import ENV_SWITCH

# The issue's column list, verbatim.
ISSUE_COLUMNS = (
    "time_s, theta_waist_rad, theta_hip_rad, theta_knee_rad, theta_ankle_rad, dtheta_waist_rad_s, "
    "dtheta_hip_rad_s, dtheta_knee_rad_s, dtheta_ankle_rad_s, ddtheta_waist_rad_s2, "
    "ddtheta_hip_rad_s2, ddtheta_knee_rad_s2, ddtheta_ankle_rad_s2, alpha_rad, beta_rad, "
    "beta1_rad, "
    "spring_length_m, spring_compression_m, spring_force_N, tau_waist_Nm, tau_hip_Nm, tau_knee_Nm, "
    "tau_ankle_Nm, tau_waist_nospring_Nm, tau_hip_nospring_Nm, tau_knee_nospring_Nm, "
    "tau_ankle_nospring_Nm, knee_pin_force_x_N, knee_pin_force_y_N, cs_pin_force_x_N, "
    "cs_pin_force_y_N"
).split(", ")


def test_torques_writes_the_csv_summary_and_figures(tmp_path, capsys):
    assert main(["torques", "--samples", "48", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = (tmp_path / "torques.csv").read_text().splitlines()
    assert lines[0].split(",") == ISSUE_COLUMNS
    table = np.loadtxt(tmp_path / "torques.csv", delimiter=",", skiprows=1)
    assert table.shape == (48, 31)
    col = {name: table[:, i] for i, name in enumerate(ISSUE_COLUMNS)}
    summary = json.loads((tmp_path / "summary.json").read_text())
    T = summary["period_s"]
    # Uniform over one cycle, without the repeated end point.
    np.testing.assert_allclose(np.diff(col["time_s"]), T / 48, rtol=1e-8)
    assert col["time_s"][0] == 0.0
    # The spring law of the defaults: F = k·x with k = 2 N/mm.
    np.testing.assert_allclose(
        col["spring_force_N"], 2000.0 * col["spring_compression_m"], rtol=1e-8
    )
    # The summary is the table's statistics.
    knee = summary["joints"]["knee"]
    assert np.isclose(knee["peak_Nm"], np.max(np.abs(col["tau_knee_Nm"])), rtol=1e-13)
    assert np.isclose(knee["rms_nospring_Nm"], np.sqrt(np.mean(col["tau_knee_nospring_Nm"] ** 2)))
    assert summary["spring"]["energy_stored_J"] > 0
    assert np.isclose(
        summary["spring"]["energy_stored_J"], summary["spring"]["energy_returned_J"], rtol=1e-6
    )
    assert summary["gait"]["source"].endswith("normal.gcd")
    assert summary["parameters"]["k_N_per_mm"] == 2.0
    for png in ("torques.png", "spring.png", "angle_relations.png", "gait_fit.png"):
        assert (tmp_path / png).stat().st_size > 10_000
        assert f"wrote {tmp_path / png}" in out
    assert "knee" in out and "peak [N·m]" in out and "[1/4]" in out


def test_compression_only_slack_is_reported(tmp_path, capsys):
    args = [
        "torques",
        "--samples",
        "40",
        "--preload",
        "-20",
        "--compression-only",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "compression-only spring slack over" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert 0 < summary["spring"]["slack_fraction"] < 1
    table = np.loadtxt(tmp_path / "torques.csv", delimiter=",", skiprows=1)
    assert np.all(table[:, ISSUE_COLUMNS.index("spring_force_N")] >= 0)


def test_negative_stiffness_is_refused_and_nothing_is_written(tmp_path, capsys):
    assert main(["torques", "--stiffness", "-1", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "--stiffness -1 N/mm is outside its plausible range 0–200 N/mm" in err
    assert not (tmp_path / "r").exists()


PNGS = ("torques.png", "spring.png", "angle_relations.png", "gait_fit.png")
_IN_A_PROCESS = (
    "import sys\n"
    "from exo_pin.cli import main\n"
    "code = main(['torques', '--samples', '48', '--out', sys.argv[1]])\n"
    "print('matplotlib here:', 'matplotlib' in sys.modules)\n"
    "sys.exit(code)\n"
)


def _run_alone(out, worker: bool) -> str:
    env = {**os.environ, ENV_SWITCH: "1" if worker else "0"}
    proc = subprocess.run(
        [sys.executable, "-c", _IN_A_PROCESS, str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1]


def test_the_worker_draws_every_figure_with_the_bytes_of_the_run(tmp_path):
    """With its figure worker the run never imports matplotlib (the worker draws all four,
    the torque and spring figures from plain arrays), and writes the same files."""
    assert _run_alone(tmp_path / "w", worker=True) == "matplotlib here: False"
    assert _run_alone(tmp_path / "h", worker=False) == "matplotlib here: True"
    for png in PNGS:
        assert (tmp_path / "w" / png).read_bytes() == (tmp_path / "h" / png).read_bytes(), png
