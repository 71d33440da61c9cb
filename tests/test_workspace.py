"""The spring-deformation sweep: the structured sweep equals brute force; the CLI output."""

from __future__ import annotations

import json

import numpy as np
import pytest

from exo_pin.cli import main
from exo_pin.errors import ParameterError
from exo_pin.mechanism.kinematics import closed_form, spring_reference_length_m
from exo_pin.mechanism.params import LegParams
from exo_pin.mechanism.workspace import spring_workspace

# A longer rear strut leaves part of the grid where the rear link cannot reach the knee.
LONG_STRUT = LegParams(l4_mm=950.0)


@pytest.mark.parametrize("params", [LegParams(), LONG_STRUT])
def test_structured_sweep_equals_brute_force(params):
    fast = spring_workspace(params, 7.0)
    slow = spring_workspace(params, 7.0, brute_force=True)
    assert json.dumps(fast.summary()) == json.dumps(slow.summary())  # NaN-safe equality
    np.testing.assert_array_equal(fast.closes, slow.closes)


def test_short_rear_link_has_an_infeasible_region():
    r = spring_workspace(LONG_STRUT, 5.0)
    assert 0.2 < r.infeasible_fraction < 0.22
    # Where it cannot close, |OA3| < l4 − l5 (the closed form flags exactly those).
    assert np.isnan(r.compression_m[~r.closes]).all()
    assert not np.isnan(r.compression_m[r.closes]).any()


def test_extremes_are_where_they_are_claimed():
    p = LegParams()
    r = spring_workspace(p, 5.0)
    L_ref = spring_reference_length_m(p)
    for value, where in ((r.x_min_m, r.argmin_deg), (r.x_max_m, r.argmax_deg)):
        pose = closed_form(np.radians(where), p, check=False)
        assert L_ref - pose.spring_length_m == pytest.approx(value, abs=1e-15)
    # Every grid value lies in [x_min, x_max] and at least one configuration is compressed.
    x = r.compression_m[r.closes]
    assert x.min() == r.x_min_m and x.max() == r.x_max_m
    assert r.x_min_m < 0 < r.x_max_m
    # Inside the stroke, x cannot be below L_ref − (l6 + l7).
    assert r.x_min_in_stroke_m >= L_ref - 0.45 - 1e-12
    assert r.n_configurations == 17 * 17 * 21 * 9


def test_bad_step_is_refused():
    with pytest.raises(ParameterError, match="step_deg must be a positive number of degrees"):
        spring_workspace(LegParams(), 0.0)


def test_cli_writes_json_and_png(tmp_path, capsys):
    assert main(["workspace", "--step-deg", "10", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "workspace.json").read_text())
    for key in (
        "x_min_m",
        "x_max_m",
        "argmin_deg",
        "argmax_deg",
        "infeasible_fraction",
        "n_configurations",
    ):
        assert key in doc
    assert len(doc["argmin_deg"]) == 4 and doc["n_configurations"] == 9 * 9 * 11 * 5
    assert (tmp_path / "workspace.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'workspace.json'}" in out


def test_the_closed_form_compression_agrees_with_the_numeric_closure(leg) -> None:
    from exo_pin.mechanism.workspace import compression_by_closure

    for theta in ((10.0, -20.0, 30.0, 5.0), (-35.0, 25.0, -45.0, 15.0)):
        pose = closed_form(np.radians(np.array(theta)), leg.params, check=False)
        x_closed = spring_reference_length_m(leg.params) - float(pose.spring_length_m)
        assert abs(compression_by_closure(leg, theta) - x_closed) < 1e-9
