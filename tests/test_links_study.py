"""The links study: its summary is its arrays' statistics, its figures draw those arrays."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.gait.gait_input import load_gait_input
from exo_pin.links.sections import load_section
from exo_pin.links.study import csv_rows, run_links_study
from exo_pin.report.links_plots import deflection_figure, envelope_figure
from exo_pin.study.torques import run_torque_study


@pytest.fixture(scope="module")
def study():
    return run_links_study(run_torque_study(load_gait_input(), n_samples=32), load_section())


def test_summary_is_the_arrays(study):
    for k, summary in study.summary.links.items():
        lk, sig = summary.strength, study.stress_Pa[k]
        assert abs(lk.peak_stress_Pa.value) == np.max(np.abs(sig))
        assert lk.safety_factor_yield == pytest.approx(276e6 / np.max(np.abs(sig)), rel=1e-15)
        assert lk.max_compression_N == max(0.0, -float(np.min(study.N_N[k])))
        margin = lk.buckling_margin
        if margin is not None:
            assert lk.euler_critical_load_N is not None
            assert margin == pytest.approx(lk.euler_critical_load_N / lk.max_compression_N)


def test_tube_scan_change_grows_as_the_tube_shrinks(study):
    rows = study.summary.tube_scan
    assert rows is not None
    change = [max(r.torque_change_pct) for r in rows]
    f1 = [r.first_frequency_l4_hz for r in rows]
    assert np.all(np.diff(f1) < 0)
    assert np.all(np.diff(change[:6]) > 0)  # quasi-static range: smaller tube, larger change
    # thin-walled scaling: f1 ∝ √(EI) with the mass kept
    sec = study.section
    flexible = study.summary.links["l4"].flexible
    assert flexible is not None
    assert rows[0].first_frequency_l4_hz == pytest.approx(flexible.frequencies_hz[0], rel=1e-14)
    assert sec.outer_diameter_mm == rows[0].outer_diameter_mm


def test_csv_rows_layout(study):
    table, names = csv_rows(study)
    assert table.shape == (32 * 4 * 21, 6)
    i = names.index("l5")
    np.testing.assert_array_equal(table[i : i + 21, 2], study.N_N["l5"][0])
    np.testing.assert_array_equal(table[i : i + 21, 1], study.station_m["l5"])


def test_envelope_figure_draws_the_band_and_the_worst_instant(study):
    fig = envelope_figure(study, "l4")
    ax_n = fig.axes[0]
    k = study.worst_instant("l4")
    worst = ax_n.lines[0].get_ydata()
    np.testing.assert_array_equal(worst, study.N_N["l4"][k])
    band = ax_n.collections[0].get_paths()[0].vertices[:, 1]
    assert band.max() == pytest.approx(study.N_N["l4"].max())
    assert band.min() == pytest.approx(study.N_N["l4"].min())


def test_deflection_figure_static_and_dynamic_agree(study):
    fig = deflection_figure(study)
    for ax in fig.axes:
        static, dynamic = (line.get_ydata() for line in ax.lines[:2])
        assert np.max(np.abs(static - dynamic)) <= 0.02 * np.max(np.abs(static))
