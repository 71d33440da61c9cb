"""The gait cycle: GRF heel strikes, user heel strikes, normalised cycles, stride times."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from exo_pin.errors import GaitFileError
from exo_pin.gait import detect_grf_events, load_gait
from exo_pin.gait.cycle import cycle_from_grf, find_sibling_grf
from exo_pin.gait.trial import DEFAULT_STRIDE_TIME_S, cycle_mean

from . import conftest

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "gait"
SHARED = conftest.SHARED_GAIT
SUBJECT01 = SHARED / "opensim-subject01-walk" / "subject01_walk_IK.mot"
SUBJECT01_GRF = SHARED / "opensim-subject01-walk" / "subject01_walk_grf.mot"
NORMAL_MOT = SHARED / "opensim-normal-cycle" / "normal.mot"
needs_shared = pytest.mark.skipif(
    not (SUBJECT01.is_file() and SUBJECT01_GRF.is_file() and NORMAL_MOT.is_file()),
    reason=f"shared gait trials not found in {SHARED} (../shared, $EXO_PIN_SHARED or --shared)",
)
GRF_SAMPLE_S = 1.0 / 600.0  # the subject01 GRF's nominal sampling interval


# ----------------------------------------------------------------- GRF detection


def test_synthetic_grf_crossings_are_exact_and_blips_ignored() -> None:
    events = detect_grf_events(FIXTURES / "tiny_grf.mot", threshold_n=20.0)
    ramp = 0.1 * 20.0 / 600.0  # the 20 N point of a 0.1 s ramp to 600 N
    np.testing.assert_allclose(events["heel_strike_r"], [0.3 + ramp, 1.3 + ramp], atol=1e-12)
    np.testing.assert_allclose(events["toe_off_r"], [1.0 - ramp, 2.0 - ramp], atol=1e-12)
    # The left foot is down at the file's start: a toe-off but no heel strike there.
    np.testing.assert_allclose(events["heel_strike_l"], [0.8 + ramp], atol=1e-12)
    np.testing.assert_allclose(events["toe_off_l"], [0.5 - ramp, 1.5 - ramp], atol=1e-12)


def test_threshold_moves_the_crossing() -> None:
    events = detect_grf_events(FIXTURES / "tiny_grf.mot", threshold_n=300.0)
    assert events["heel_strike_r"][0] == pytest.approx(0.3 + 0.05)


@needs_shared
def test_subject01_grf_heel_strikes_within_one_sample() -> None:
    events = detect_grf_events(SUBJECT01_GRF)
    right, left = events["heel_strike_r"], events["heel_strike_l"]
    assert len(right) == 2 and len(left) == 2
    np.testing.assert_allclose(right, [0.618, 1.853], atol=GRF_SAMPLE_S)
    # SOURCE.md quotes the first sample at or above 20 N, rounded to 1 ms (1.2467 → 1.247);
    # the detector interpolates the crossing, up to one sample earlier.
    np.testing.assert_allclose(left, [1.247, 2.460], atol=GRF_SAMPLE_S + 0.0005)
    assert all(
        q - GRF_SAMPLE_S - 0.0005 <= t <= q for t, q in zip(left, [1.247, 2.460], strict=True)
    )
    assert any(abs(t - 1.41) < 0.01 for t in events["toe_off_r"])
    # stance ≈ 64 % of the right stride (SOURCE.md)
    stance = (events["toe_off_r"][1] - right[0]) / (right[1] - right[0])
    assert stance == pytest.approx(0.64, abs=0.01)


@needs_shared
def test_subject01_cycle_from_grf_and_from_the_sibling_file() -> None:
    trial, cycle = load_gait(SUBJECT01, "r")
    assert find_sibling_grf(SUBJECT01) == SUBJECT01_GRF
    assert f"ground reactions found beside the file: {SUBJECT01_GRF}" in trial.assumptions
    assert cycle.start_s == pytest.approx(0.618, abs=GRF_SAMPLE_S)
    assert cycle.end_s == pytest.approx(1.853, abs=GRF_SAMPLE_S)
    assert cycle.period_s == pytest.approx(1.234, abs=2 * GRF_SAMPLE_S)
    assert "vertical force ≥ 20 N" in cycle.method
    explicit = cycle_from_grf(SUBJECT01_GRF, "r", (0.0, 2.5), str(SUBJECT01))
    assert (explicit.start_s, explicit.end_s) == (cycle.start_s, cycle.end_s)
    _, left = load_gait(SUBJECT01, "l", grf=SUBJECT01_GRF)
    assert left.start_s == pytest.approx(1.247, abs=GRF_SAMPLE_S + 0.0005)
    assert left.end_s == pytest.approx(2.460, abs=GRF_SAMPLE_S + 0.0005)


@needs_shared
def test_without_events_or_grf_the_cycle_is_refused() -> None:
    with pytest.raises(GaitFileError) as info:
        load_gait(SUBJECT01, "r", find_grf=False)
    assert str(info.value) == (
        f"{SUBJECT01}: gait cycle: the time column is in seconds and neither heel strikes nor "
        "a ground-reaction file were given: pass heel_strikes=(t0, t1) or grf=FILE"
    )
    assert info.value.options == ("heel_strikes", "grf")


def test_grf_without_two_heel_strikes_inside_the_kinematics() -> None:
    grf = FIXTURES / "tiny_grf.mot"
    with pytest.raises(GaitFileError) as info:
        cycle_from_grf(grf, "l", (0.0, 2.0), "walk.mot")
    assert str(info.value) == (
        f"{grf}: heel_strike_l: 1 heel strike(s) of foot l inside the kinematics of walk.mot "
        "(0 s to 2 s; the GRF file's heel strikes: 0.8033 s at 20 N): a cycle needs two"
    )


# ----------------------------------------------------------------- user heel strikes


def test_user_heel_strikes_define_the_cycle() -> None:
    trial, cycle = load_gait(FIXTURES / "tiny_walk.mot", heel_strikes=(0.3, 1.3))
    assert (cycle.start_s, cycle.end_s, cycle.method) == (0.3, 1.3, "heel strikes given")
    assert cycle.events_s == {"heel_strike_r": (0.3, 1.3)}
    assert "period 1.0000 s" in cycle.describe()
    assert trial.time_s[0] == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("strikes", "problem"),
    [
        ((0.3, 3.0), "heel-strike time 3 s is outside the file (0.1 s to 1.5 s)"),
        ((0.0, 1.0), "heel-strike time 0 s is outside the file (0.1 s to 1.5 s)"),
        ((1.3, 0.3), "the second heel strike (0.3 s) must come after the first (1.3 s)"),
        ((0.3,), "expected two times (start, end), however got [0.3]"),
    ],
)
def test_bad_heel_strikes(strikes: tuple[float, ...], problem: str) -> None:
    path = FIXTURES / "tiny_walk.mot"
    with pytest.raises(GaitFileError) as info:
        load_gait(path, heel_strikes=strikes)
    assert str(info.value) == f"{path}: heel strikes: {problem}"


def test_stride_time_is_ignored_with_a_note_for_a_file_in_seconds() -> None:
    trial, cycle = load_gait(FIXTURES / "tiny_walk.mot", heel_strikes=(0.3, 1.3), stride_time_s=2)
    assert cycle.period_s == pytest.approx(1.0)
    assert "stride time 2 s given but not used: the file's time is in seconds" in trial.assumptions


# ----------------------------------------------------------------- normalised cycles


@needs_shared
def test_normalised_cycle_uses_the_given_stride_time() -> None:
    trial, cycle = load_gait(NORMAL_MOT, stride_time_s=1.25)
    assert cycle.period_s == 1.25 and cycle.start_s == 0.0
    assert trial.time_s[-1] == pytest.approx(1.25)
    assert np.diff(trial.time_s) == pytest.approx(0.02 * 1.25)
    assert "time column is a cycle fraction; stride time 1.25 s given" in trial.assumptions
    assert cycle.method == "whole normalised file; stride time 1.25 s given"


@needs_shared
def test_normalised_cycle_without_stride_time_assumes_the_default() -> None:
    trial, cycle = load_gait(NORMAL_MOT)
    assert cycle.period_s == DEFAULT_STRIDE_TIME_S == 1.1
    assert (
        "time column is a cycle fraction; stride time 1.1 s assumed (neither given nor in the "
        "file)"
    ) in trial.assumptions


def test_gcd_stride_time_from_cadence_and_events_in_seconds() -> None:
    trial, cycle = load_gait(FIXTURES / "tiny_cycle.gcd", "r")
    stride = 120.0 / 110.0
    assert cycle.period_s == pytest.approx(stride)
    assert cycle.events_s["toe_off_r"] == pytest.approx((0.62 * stride,))
    assert cycle.events_s["heel_strike_r"] == pytest.approx((0.0, stride))
    _, given = load_gait(FIXTURES / "tiny_cycle.gcd", "r", stride_time_s=0.9)
    assert given.period_s == 0.9


def test_heel_strikes_do_not_apply_to_a_normalised_cycle() -> None:
    path = FIXTURES / "tiny_cycle.gcd"
    with pytest.raises(GaitFileError) as info:
        load_gait(path, heel_strikes=(0.0, 0.5))
    assert str(info.value) == (
        f"{path}: gait cycle: the file is one normalised cycle: heel strikes and GRF files do "
        "not apply (give the stride time instead)"
    )


def test_cycle_mean_is_the_time_average() -> None:
    t = np.linspace(0.0, 2.0, 201)
    y = 3.0 + np.sin(2 * np.pi * t)
    assert cycle_mean(t, y, 0.0, 1.0) == pytest.approx(3.0, abs=1e-12)
    assert cycle_mean(t, y, 0.25, 1.25) == pytest.approx(3.0, abs=1e-4)  # ends interpolated
    assert cycle_mean(t, t, 0.5, 1.5) == pytest.approx(1.0, abs=1e-12)
