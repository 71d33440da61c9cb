"""Gait readers: OpenSim .mot/.sto, Vicon .gcd, CSV, the mapping onto θ1…θ4, bad input."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exo_pin.errors import GaitFileError
from exo_pin.gait import CsvLayout, default_gait_path, load_default_gait, load_gait
from exo_pin.gait.readers import read_gait_file, read_gcd, read_opensim

from . import conftest

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "gait"
SHARED = conftest.SHARED_GAIT
SUBJECT01 = SHARED / "opensim-subject01-walk" / "subject01_walk_IK.mot"
NORMAL_MOT = SHARED / "opensim-normal-cycle" / "normal.mot"
needs_shared = pytest.mark.skipif(
    not SUBJECT01.is_file() or not NORMAL_MOT.is_file(),
    reason=f"shared gait trials not found in {SHARED} (../shared, $EXO_PIN_SHARED or --shared)",
)

# The synthetic gait of tests/fixtures/gait/make_fixtures.py: period 1 s, heel strike 0.3 s.
START_S = 0.3


def _phase(t: np.ndarray) -> np.ndarray:
    return 2 * np.pi * (t - START_S)


def _hip_deg(t: np.ndarray) -> np.ndarray:
    return 10 + 25 * np.cos(_phase(t)) + 3 * np.sin(2 * _phase(t))


def _knee_deg(t: np.ndarray) -> np.ndarray:
    return 30 - 25 * np.cos(_phase(t)) + 5 * np.sin(2 * _phase(t))


def _ankle_deg(t: np.ndarray) -> np.ndarray:
    return 2 + 8 * np.sin(_phase(t)) - 4 * np.cos(2 * _phase(t))


def _mot(tmp_path: Path, labels: list[str], rows: list[list[float]], in_degrees: str) -> Path:
    lines = ["tmp", "version=1", f"nRows={len(rows)}", f"nColumns={len(labels)}"]
    lines += [f"inDegrees={in_degrees}", "endheader", "\t".join(labels)]
    lines += ["\t".join(f"{v:.10g}" for v in row) for row in rows]
    path = tmp_path / "tmp.mot"
    path.write_text("\n".join(lines) + "\n")
    return path


# ----------------------------------------------------------------- OpenSim .mot / .sto


def test_mot_columns_in_any_order_space_separated_mapped_by_the_spec() -> None:
    trial, cycle = load_gait(FIXTURES / "tiny_walk.mot", "r", heel_strikes=(0.3, 1.3))
    t = trial.time_s
    assert t.size == 71 and t[0] == pytest.approx(0.1) and t[-1] == pytest.approx(1.5)
    assert trial.columns == {
        "pelvis": "pelvis_tilt",
        "hip": "hip_flexion_r",
        "knee": "knee_angle_r",
        "ankle": "ankle_angle_r",
    }
    # pelvis_tilt = 5° + 2° sin(2φ) (posterior): p = −pelvis_tilt, mean p = −5° over the
    # cycle, θ1 = −(p − mean p) = 2° sin(2φ), θ2 = h − p − θ1 = h + 5°.
    theta_deg = np.degrees(trial.angles_rad)
    np.testing.assert_allclose(theta_deg[:, 0], 2 * np.sin(2 * _phase(t)), atol=1e-8)
    np.testing.assert_allclose(theta_deg[:, 1], _hip_deg(t) + 5.0, atol=1e-8)
    np.testing.assert_allclose(theta_deg[:, 2], _knee_deg(t), atol=1e-8)
    np.testing.assert_allclose(theta_deg[:, 3], _ankle_deg(t), atol=1e-8)
    text = "\n".join(trial.assumptions)
    assert "p = −pelvis_tilt (OpenSim pelvis_tilt is positive posterior)" in text
    assert "knee flexion = −knee_angle_r" in text
    assert "mean p = -5.000° (time average over the cycle 0.3000–1.3000 s)" in text
    assert cycle.period_s == pytest.approx(1.0)


def test_mean_pelvic_tilt_is_over_the_cycle_not_the_file(tmp_path: Path) -> None:
    # pelvis_tilt = 5° + 2° sin φ over 0.3–1.6 s: its mean over the file is 5.32°, over the
    # cycle 0.3–1.3 s exactly 5°; the spec's θ1 = −(p − mean p) uses the cycle's.
    t = np.round(np.arange(0.3, 1.6 + 1e-9, 0.02), 10)
    labels = ["time", "pelvis_tilt", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    tilt_deg = 5 + 2 * np.sin(_phase(t))
    rows = np.column_stack([t, tilt_deg, _hip_deg(t), -_knee_deg(t), _ankle_deg(t)])
    path = _mot(tmp_path, labels, rows.tolist(), "yes")
    trial, _ = load_gait(path, heel_strikes=(0.3, 1.3))
    assert np.mean(tilt_deg) == pytest.approx(5.32, abs=0.01)
    np.testing.assert_allclose(np.degrees(trial.angles_rad[:, 0]), tilt_deg - 5.0, atol=1e-8)
    assert any("mean p = -5.000° (time average over the cycle" in a for a in trial.assumptions)


def test_opensim4_sto_labels_and_rajagopal_knee_positive_in_flexion(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.2, 25)
    labels = [
        "time",
        "/jointset/ground_pelvis/pelvis_tilt/value",
        "/jointset/hip_l/hip_flexion_l/value",
        "/jointset/walker_knee_l/knee_angle_l/value",
        "/jointset/walker_knee_l/knee_angle_l_beta/value",
        "/jointset/ankle_l/ankle_angle_l/value",
        "/jointset/ankle_l/ankle_angle_l/speed",
    ]
    knee_rad = np.radians(_knee_deg(t))
    rows = np.column_stack([t, 0.1 + 0 * t, 0.2 + 0 * t, knee_rad, knee_rad, 0.05 + 0 * t, t])
    path = _mot(tmp_path, labels, rows.tolist(), "no")
    measured = read_opensim(path, "l")
    assert measured.columns["knee"] == "knee_angle_l"
    np.testing.assert_allclose(measured.angles_rad["knee"], knee_rad)  # + sign: Rajagopal
    np.testing.assert_allclose(measured.angles_rad["pelvis"], -0.1)  # p = −pelvis_tilt
    assert "OpenSim model rajagopal: a knee_angle_*_beta column" in measured.assumptions[0]


def test_a_flexion_positive_knee_read_with_gait2392_signs_is_refused(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.2, 25)
    labels = ["time", "pelvis_tilt", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    rows = np.column_stack([t, 0 * t, _hip_deg(t), _knee_deg(t), _ankle_deg(t)])
    path = _mot(tmp_path, labels, rows.tolist(), "yes")
    with pytest.raises(GaitFileError) as info:
        read_opensim(path, "r", model="gait2392")
    k = int(np.argmax(_knee_deg(t)))
    assert str(info.value) == (
        f"{path}: line {8 + k}, column 'knee_angle_r': knee flexion of "
        f"{-_knee_deg(t)[k]:.4g}° (file value {_knee_deg(t)[k]:.6g}, inDegrees=yes) is "
        "implausible: expected -30° to 160°; check the units and the sign convention"
    )
    assert read_opensim(path, "r", model="rajagopal").angles_rad["knee"].max() > 0.9


def test_mot_without_pelvis_sets_theta1_zero(tmp_path: Path) -> None:
    t = np.linspace(0.3, 1.3, 26)
    labels = ["time", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    rows = np.column_stack([t, _hip_deg(t), -_knee_deg(t), _ankle_deg(t)])
    trial, _ = load_gait(_mot(tmp_path, labels, rows.tolist(), "yes"), heel_strikes=(0.3, 1.3))
    assert np.all(trial.angles_rad[:, 0] == 0.0)
    np.testing.assert_allclose(np.degrees(trial.angles_rad[:, 1]), _hip_deg(t))
    assert "θ1 = 0: the file has no pelvis ('pelvis_tilt' column)" in trial.assumptions
    assert "θ2 = h (no pelvis data)" in trial.assumptions
    assert "pelvis" not in trial.columns


@needs_shared
def test_subject01_right_side_mapping() -> None:
    trial, _ = load_gait(SUBJECT01, "r")
    assert trial.time_s.size == 151
    assert trial.columns["knee"] == "knee_angle_r" and trial.columns["pelvis"] == "pelvis_tilt"
    knee_deg = np.degrees(trial.angles_rad[:, 2])
    assert 60.0 < knee_deg.max() < 75.0  # swing flexion, positive after the sign flip
    assert knee_deg.min() > -10.0
    assert np.ptp(np.degrees(trial.angles_rad[:, 0])) < 10.0  # the waist only oscillates


@needs_shared
def test_normal_mot_is_a_normalised_cycle() -> None:
    measured = read_gait_file(NORMAL_MOT, "r")
    assert measured.time_is_cycle and measured.time[-1] == 1.0 and measured.time.size == 51
    assert "time column runs 0…1: read as the fraction of one gait cycle" in measured.assumptions


# ----------------------------------------------------------------- Vicon .gcd


def test_default_gait_is_gaitutils_normal_gcd_found_without_importing_it() -> None:
    code = (
        "import sys\nfrom exo_pin.gait import default_gait_path\n"
        "p = default_gait_path()\nprint(p.parent.parent.name, p.name, 'gaitutils' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["gaitutils", "normal.gcd", "False"]


def test_default_gcd_keys_cadence_and_sd() -> None:
    measured = read_gcd(default_gait_path(), "r")
    assert measured.columns == {
        "pelvis": "PelvicTilt",
        "hip": "HipFlexExt",
        "knee": "KneeFlexExt",
        "ankle": "DorsiPlanFlex",
    }
    assert measured.time.size == 51 and measured.time_is_cycle
    assert measured.stride_time_s == pytest.approx(1.0 / 0.851)
    assert set(measured.sd_rad) == {"pelvis", "hip", "knee", "ankle"}
    assert measured.events_cycle["toe_off_r"] == pytest.approx((0.65481,))
    # Plug-in Gait pelvis: anterior tilt ~10° in normal walking.
    assert 5.0 < math.degrees(float(np.mean(measured.angles_rad["pelvis"]))) < 15.0


def test_default_gait_trial_is_physically_meaningful() -> None:
    trial, cycle = load_default_gait()
    assert cycle.period_s == pytest.approx(1.0 / 0.851)
    theta_deg = np.degrees(trial.angles_rad)
    k = int(np.argmax(theta_deg[:, 2]))
    toe_off_s = cycle.events_s["toe_off_r"][0]
    assert 50.0 < theta_deg[k, 2] < 75.0  # knee peak in swing …
    assert trial.time_s[k] > toe_off_s  # … after toe-off
    assert 15.0 < theta_deg[0, 1] < 35.0  # thigh forward at heel strike
    assert trial.angles_sd_rad is not None and np.all(trial.angles_sd_rad >= 0)
    y, t = theta_deg[:, 0], trial.time_s
    mean_theta1 = np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)) / cycle.period_s
    assert abs(mean_theta1) < 1e-9  # θ1 oscillates about 0 over the cycle


def test_gcd_fixture_side_prefix_cadence_in_steps_per_minute_no_pelvis() -> None:
    right = read_gcd(FIXTURES / "tiny_cycle.gcd", "r")
    left = read_gcd(FIXTURES / "tiny_cycle.gcd", "l")
    assert right.columns["knee"] == "RightKneeFlexExt" and left.columns["knee"] == "LeftKneeFlexExt"
    np.testing.assert_allclose(np.degrees(left.angles_rad["knee"] - right.angles_rad["knee"]), 10)
    assert right.time.size == 26
    assert right.stride_time_s == pytest.approx(120.0 / 110.0)
    assert "θ1 = 0: the file has no pelvis (!PelvicTilt)" in right.assumptions
    assert (
        "26 rows per curve: read as 0…100 % of one gait cycle in steps of 4 %" in right.assumptions
    )
    assert right.events_cycle == {"toe_off_r": (0.62,)}
    t = START_S + right.time
    np.testing.assert_allclose(np.degrees(right.angles_rad["hip"]), _hip_deg(t), atol=1e-6)


def test_gcd_missing_key(tmp_path: Path) -> None:
    path = tmp_path / "short.gcd"
    path.write_text("!HipFlexExt 3\n1.0 0.5\n2.0 0.5\n!KneeFlexExt 3\n10.0 1\n60.0 1\n")
    with pytest.raises(GaitFileError) as info:
        read_gcd(path)
    assert str(info.value) == (
        f"{path}: !DorsiPlanFlex: missing (needed for ankle dorsiflexion); the file has "
        "!HipFlexExt, !KneeFlexExt"
    )


# ----------------------------------------------------------------- CSV


def test_csv_with_user_mapping_radians_and_flip() -> None:
    layout = CsvLayout(
        columns={"hip": "HipFlex_rad", "knee": "KneeAngle_rad", "ankle": "AnkleDF_rad"},
        time_column="t_s",
        units="rad",
        flip=("knee",),
    )
    trial, _ = load_gait(FIXTURES / "tiny_walk.csv", csv_layout=layout, heel_strikes=(0.3, 1.3))
    t = trial.time_s
    np.testing.assert_allclose(np.degrees(trial.angles_rad[:, 2]), _knee_deg(t), atol=1e-8)
    np.testing.assert_allclose(np.degrees(trial.angles_rad[:, 1]), _hip_deg(t), atol=1e-8)
    assert np.all(trial.angles_rad[:, 0] == 0.0)
    assert (
        "user column mapping in rad: hip flexion = +HipFlex_rad; knee flexion = −KneeAngle_rad; "
        "ankle dorsiflexion = +AnkleDF_rad"
    ) in trial.assumptions


def test_csv_layout_refuses_unknown_quantities() -> None:
    with pytest.raises(GaitFileError) as info:
        CsvLayout(columns={"hip": "a", "knee": "b", "ankle": "c", "elbow": "d"})
    assert str(info.value) == (
        "CSV column mapping: unknown quantity 'elbow'; expected some of pelvis, hip, knee, ankle"
    )


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("name", "message"),
    [
        (
            "bad_missing_column.mot",
            "column 'knee_angle_r': missing (needed for knee flexion, side r); the file has "
            "columns time, pelvis_tilt, hip_flexion_r, ankle_angle_r",
        ),
        ("bad_nan.mot", "line 9, column 'knee_angle_r': 'NaN' where a finite number was expected"),
        (
            "bad_empty_cell.mot",
            "line 10, column 'hip_flexion_r': an empty cell where a finite number was expected",
        ),
        (
            "bad_time.mot",
            "line 10, column 'time': time 0.01 does not increase after 0.01 on line 9 "
            "(expected strictly increasing times)",
        ),
        (
            "bad_no_header.mot",
            "header: no 'endheader' line: expected an OpenSim header (name, version=…, nRows=…, "
            "nColumns=…, inDegrees=yes|no, endheader) before the column labels",
        ),
        (
            "bad_radians.mot",
            "line 9, column 'knee_angle_r': knee flexion of 3438° (file value -60, "
            "inDegrees=no) is implausible: expected -30° to 160°; check the units and the sign "
            "convention",
        ),
    ],
)
def test_bad_mot_files_name_file_place_and_expectation(name: str, message: str) -> None:
    path = FIXTURES / name
    with pytest.raises(GaitFileError) as info:
        read_opensim(path, "r")
    assert str(info.value) == f"{path}: {message}"


def test_csv_empty_cell() -> None:
    path = FIXTURES / "bad_empty_cell.csv"
    layout = CsvLayout(columns={"hip": "hip", "knee": "knee", "ankle": "ankle"})
    with pytest.raises(GaitFileError) as info:
        load_gait(path, csv_layout=layout, heel_strikes=(0.0, 0.02))
    assert str(info.value) == (
        f"{path}: line 3, column 'knee': an empty cell where a finite number was expected"
    )


def test_row_with_a_missing_cell_and_wrong_nrows(tmp_path: Path) -> None:
    path = tmp_path / "short_row.mot"
    path.write_text("x\nnRows=2\ninDegrees=yes\nendheader\ntime a b\n0 1 2\n0.1 1\n")
    with pytest.raises(GaitFileError) as info:
        read_opensim(path)
    assert (
        str(info.value) == f"{path}: line 7: 2 cells where 3 were expected (one per column label)"
    )
    path.write_text("x\nnRows=3\ninDegrees=yes\nendheader\ntime a b\n0 1 2\n0.1 1 2\n")
    with pytest.raises(GaitFileError) as info:
        read_opensim(path)
    assert (
        str(info.value) == f"{path}: header nRows: says 3 but the file has 2 data rows (truncated?)"
    )


def test_radians_labelled_as_degrees_are_flagged(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.2, 25)
    labels = ["time", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    rows = np.column_stack([t, np.radians(_hip_deg(t)), -np.radians(_knee_deg(t)), 0 * t])
    path = _mot(tmp_path, labels, rows.tolist(), "yes")
    with pytest.raises(GaitFileError) as info:
        read_opensim(path)
    span = np.ptp(np.radians(_knee_deg(t)))
    assert str(info.value) == (
        f"{path}: column 'knee_angle_r': knee flexion spans only {span:.3g}° over the file (a "
        "walking knee moves ~60°, expected at least 5°): are the values radians labelled as "
        "degrees?"
    )


def test_unknown_extension_and_csv_without_mapping(tmp_path: Path) -> None:
    path = tmp_path / "gait.xlsx"
    path.write_text("")
    with pytest.raises(GaitFileError) as info:
        read_gait_file(path)
    assert (
        str(info.value)
        == f"{path}: extension: .xlsx is not one of .mot, .sto, .gcd, .csv, .tsv, .txt"
    )
    with pytest.raises(GaitFileError) as info:
        read_gait_file(FIXTURES / "tiny_walk.csv")
    assert "a CSV file needs a column mapping" in str(info.value)
