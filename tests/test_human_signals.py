"""Storage files, padding, the low-pass filter, resampling and splines against OpenSim's own.

OpenSim (the ``opensim`` 4.6 wheel, test-only) is the reference: ``Storage.pad``,
``Storage.lowpassIIR`` and ``GCVSplineSet(5, storage)`` on the shared IK motions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, MotionFileError
from exo_pin.human.filtering import (
    butterworth3,
    filter_coordinates,
    gcv_spline,
    lowpass_iir,
    lowpass_storage,
    pad,
)
from exo_pin.human.storage import read_storage, write_storage

from .conftest import SHARED
from .human_opensim_worker import ask

OPENSIM = SHARED / "data" / "opensim"
MOTIONS = {
    "Gait10dof18musc": OPENSIM / "Gait10dof18musc" / "IK" / "subject01_walk_IK.mot",
    "Gait2354": OPENSIM / "Gait2354_Simbody" / "subject01_walk1_ik.mot",
}


def motion(name: str) -> Path:
    path = MOTIONS[name]
    if not path.exists():
        pytest.skip(f"shared OpenSim data not found at {path} (../shared beside the project)")
    return path


FILTERS = (6.0, 3.0, 40.0)  # 40 Hz exceeds fs/2 = 30 Hz: OpenSim clamps to 0.49 fs


def spline_points(times: np.ndarray) -> np.ndarray:
    """Where the splines are compared: knots, mid-knots and one point before the first knot."""
    return np.concatenate([times[::3], 0.5 * (times[1:] + times[:-1])[::3], [times[0] - 0.01]])


@pytest.fixture(scope="module")
def osim(tmp_path_factory) -> dict[str, dict[object, object]]:
    """OpenSim's storages, pads, filters and splines of both motions (one worker run)."""
    names = [n for n in sorted(MOTIONS) if MOTIONS[n].exists()]
    tasks: list[tuple[object, ...]] = []
    for n in names:
        path = str(MOTIONS[n])
        tasks += [("storage", path, False, None), ("storage", path, True, None)]
        tasks += [("storage", path, True, fc) for fc in FILTERS]
        st = read_storage(path)
        t, _ = filter_coordinates(st.time, st.data, 6.0)
        tasks.append(("splines", path, 6.0, spline_points(t)))
    replies = iter(ask(tasks, tmp_path_factory.mktemp("osim_signals")) if tasks else [])
    out: dict[str, dict[object, object]] = {}
    for n in names:
        out[n] = {"read": next(replies), "pad": next(replies)}
        out[n].update({fc: next(replies) for fc in FILTERS})
        out[n]["splines"] = next(replies)
    return out


def rel_error(mine: np.ndarray, ref: np.ndarray) -> float:
    """Worst |difference| relative to each column's peak (columns that are all 0: absolute)."""
    peak = np.maximum(np.abs(ref).max(axis=0), 1e-12)
    return float((np.abs(mine - ref).max(axis=0) / peak).max())


# --- storage files -----------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(MOTIONS))
def test_storage_reads_what_opensim_reads(osim, name: str) -> None:
    path = motion(name)
    st = read_storage(path)
    times, data = osim[name]["read"]
    assert st.in_degrees
    assert np.array_equal(st.time, times)
    assert np.array_equal(st.data, data)


def test_written_storage_round_trips_through_opensim(tmp_path: Path, rng) -> None:
    t = np.cumsum(rng.uniform(0.005, 0.02, 40))
    data = rng.normal(scale=50.0, size=(40, 3))
    path = write_storage(tmp_path / "x.sto", "Test", ["a_moment", "b_force", "c"], t, data)
    back = read_storage(path)
    assert back.labels == ("a_moment", "b_force", "c")
    assert np.allclose(back.data, data, atol=5e-9) and np.allclose(back.time, t, atol=5e-9)
    ((times, od),) = ask([("storage", str(path), False, None)], tmp_path)
    assert np.array_equal(times, back.time) and np.array_equal(od, back.data)


def _write(tmp_path: Path, body: str, header: str = "inDegrees=yes") -> Path:
    path = tmp_path / "m.mot"
    path.write_text(f"Coordinates\nversion=1\n{header}\nendheader\n{body}")
    return path


def test_nan_is_named_by_file_column_and_time(tmp_path: Path) -> None:
    path = _write(tmp_path, "time\ta\tb\n0\t1\t2\n0.01\t1\tNaN\n0.02\t1\t2\n")
    with pytest.raises(MotionFileError) as err:
        read_storage(path)
    text = str(err.value)
    assert str(path) in text and "column 'b'" in text and "time 0.01 s" in text
    assert "nan where a finite number" in text and "line 7" in text
    assert isinstance(err.value, ExoPinError) and err.value.hint


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("time\ta\ta\n0\t1\t2\n", ["column 'a'", "appears twice"]),
        ("time\ta\n0\t1\n0.02\t1\n0.01\t1\n", ["column 'time'", "0.01", "does not increase"]),
        ("time\ta\n0\t1\n0.01\tx1\n", ["column 'a'", "'x1' is not a number"]),
        ("time\ta\n0\t1\t3\n", ["line 6", "3 cells where 2"]),
        ("angle\ta\n0\t1\n", ["'angle'", "expected 'time'"]),
    ],
)
def test_bad_storage_files_are_refused_clearly(tmp_path: Path, body: str, words) -> None:
    path = _write(tmp_path, body)
    with pytest.raises(MotionFileError) as err:
        read_storage(path)
    assert str(path) in str(err.value)
    for w in words:
        assert w in str(err.value)


def test_missing_endheader_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.mot"
    path.write_text("time\ta\n0\t1\n")
    with pytest.raises(MotionFileError, match="no 'endheader'"):
        read_storage(path)


# --- padding and filtering ---------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(MOTIONS))
def test_pad_equals_opensim(osim, name: str) -> None:
    path = motion(name)
    st = read_storage(path)
    times, data = osim[name]["pad"]
    half = st.time.size // 2
    assert np.array_equal(pad(st.time, half), times)
    assert np.array_equal(pad(st.data, half), data)


def test_pad_reflects_and_negates_even_beyond_the_signal() -> None:
    s = np.array([1.0, 3.0, 4.0])
    assert np.array_equal(pad(s, 2), [-2.0, -1.0, 1.0, 3.0, 4.0, 5.0, 7.0])
    long = pad(s, 7)  # pad ≥ size: OpenSim pads repeatedly
    assert long.size == 17 and np.array_equal(long[7:10], s)
    # A straight line is its own reflect-and-negate: padding extends it exactly.
    line = 0.5 + 2.0 * np.arange(5.0)
    assert np.allclose(pad(line, 9), 0.5 + 2.0 * np.arange(-9.0, 14.0))


@pytest.mark.parametrize("name", sorted(MOTIONS))
@pytest.mark.parametrize("fc", FILTERS)
def test_pad_and_lowpass_equal_opensim(osim, name: str, fc: float) -> None:
    """Both motions' times are not exactly uniform: this also pins the resampling step."""
    path = motion(name)
    st = read_storage(path)
    times, data = osim[name][fc]
    t, v = filter_coordinates(st.time, st.data, fc)
    assert np.array_equal(t, times)
    assert rel_error(v, data) < 1e-10


def test_lowpass_keeps_a_constant_and_damps_by_the_butterworth_gain() -> None:
    dt, fc = 0.01, 6.0
    assert np.allclose(lowpass_iir(np.full(200, 3.7), dt, fc), 3.7, rtol=0, atol=1e-12)
    a, b, used = butterworth3(dt, fc)
    assert used == fc and a.sum() / b.sum() == pytest.approx(1.0, rel=1e-12)  # unit DC gain
    # forward + backward: |H|² with the pre-warped Butterworth |H|² = 1 / (1 + (w/wa)^6)
    f = 15.0
    t = np.arange(2000) * dt
    out = lowpass_iir(np.sin(2 * np.pi * f * t), dt, fc)
    w = np.tan(np.pi * f * dt) / np.tan(np.pi * fc * dt)
    expected = 1.0 / (1.0 + w**6)
    assert np.abs(out[500:1500]).max() == pytest.approx(expected, rel=1e-3)
    assert butterworth3(dt, 60.0)[2] == pytest.approx(49.0)  # the 0.49·fs clamp


def test_lowpass_refuses_what_opensim_would_skip() -> None:
    with pytest.raises(MotionFileError, match="too few to filter"):
        lowpass_storage(np.arange(3.0), np.zeros((3, 1)), 6.0, "m.mot")


# --- splines -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(MOTIONS))
def test_quintic_splines_equal_opensim_gcvsplineset(osim, name: str) -> None:
    motion(name)
    times, data, values, d1, d2 = osim[name]["splines"]
    mine = gcv_spline(times, data, 5)
    x = spline_points(times)
    worst = []
    # Each error relative to the larger of that derivative's and the column's own peak (a
    # constant column has derivatives of pure round-off, which no relative error can bound).
    for order, ref in ((0, values), (1, d1), (2, d2)):
        scale = np.maximum(np.maximum(np.abs(ref).max(axis=0), np.abs(data).max(axis=0)), 1e-12)
        worst.append(float((np.abs(mine(x, order) - ref).max(axis=0) / scale).max()))
    assert max(worst) < 1e-8, f"worst relative disagreement {max(worst):.3g} (value, d1, d2)"


def test_the_spline_is_the_natural_interpolating_one(rng) -> None:
    x = np.cumsum(rng.uniform(0.5, 1.5, 30))
    y = rng.normal(size=(30, 2))
    for degree, m in ((5, 3), (3, 2)):
        s = gcv_spline(x, y, degree)
        assert np.allclose(s(x), y, atol=1e-10)
        for d in range(m, 2 * m - 1):  # natural end conditions
            assert np.allclose(s(x[[0, -1]], d), 0.0, atol=1e-8)
        # outside the knots: the polynomial of degree m − 1 continuing the end
        h = 0.7
        taylor = sum(s(x[-1], k) * h**k / np.prod(range(1, k + 1)) for k in range(m))
        assert np.allclose(s(x[-1] + h), taylor, atol=1e-12)
    with pytest.raises(MotionFileError, match="too few"):
        gcv_spline(x[:5], y[:5], 5, "m.mot")


def test_the_resampling_grid_is_the_running_sum_of_opensim(rng) -> None:
    """``Storage::resample``'s grid, ``for (x = first; x <= last; x += dt)``, value for value
    (its rounding included), also when ``last`` falls on the grid."""
    from exo_pin.human.filtering import _running_grid

    for k in range(2000):
        first, dt = float(rng.normal()), float(10 ** rng.uniform(-4.0, -1.0))
        last = first + (dt * int(rng.integers(1, 400)) if k % 3 == 0 else rng.uniform(0.0, 3.0))
        grid, x = [], first
        while x <= last:
            grid.append(x)
            x += dt
        np.testing.assert_array_equal(_running_grid(first, last, dt), np.array(grid))
