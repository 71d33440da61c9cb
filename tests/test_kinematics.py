"""Closed form (the study's closed-vector method) against the numeric Pinocchio closure."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exo_pin.errors import ClosureError, StrokeError
from exo_pin.mechanism.closure import loop_residual, solve_closure
from exo_pin.mechanism.kinematics import POINTS, closed_form, spring_reference_length_m
from exo_pin.mechanism.leg import leg_points, leg_q_from_study, load_leg, study_from_leg_q
from exo_pin.mechanism.params import LegParams
from exo_pin.mechanism.workspace import STUDY_RANGES_DEG


def test_neutral_posture_matches_the_spec():
    pose = closed_form(np.zeros(4), LegParams())
    a6 = pose.points_m["A6"] * 1000
    assert a6 == pytest.approx([-314, 475], abs=1.0)
    assert np.degrees(pose.alpha_rad) == pytest.approx(123.5, abs=0.05)
    assert pose.points_m["A3"] == pytest.approx([0.1, 0.13342 + 0.43549])
    assert spring_reference_length_m(LegParams()) == pytest.approx(0.442, abs=0.0005)
    # The assembled branch: A6 is on the positive side of OA3 (x_A3·y_A6 − y_A3·x_A6 > 0).
    a3 = pose.points_m["A3"]
    assert a3[0] * a6[1] - a3[1] * a6[0] > 0


def test_link_lengths_are_kept(rng):
    p = LegParams()
    L = p.lengths_m
    th = np.radians(rng.uniform(-30, 30, size=(200, 4)))
    pose = closed_form(th, p, check=False)
    P = pose.points_m

    def dist(a, b):
        return np.linalg.norm(P[a] - P[b], axis=-1)

    ok = pose.closes
    np.testing.assert_allclose(dist("O", "A6")[ok], L["l4"], atol=1e-12)
    np.testing.assert_allclose(dist("A6", "A3")[ok], L["l5"], atol=1e-12)
    np.testing.assert_allclose(dist("A3", "A5"), L["a5"], atol=1e-12)
    np.testing.assert_allclose(dist("A4", "toe"), L["l8"], atol=1e-12)
    np.testing.assert_allclose(dist("A6", "A5")[ok], pose.spring_length_m[ok], atol=1e-12)


def test_closed_form_equals_numeric_closure_on_1000_random_configurations(leg):
    rng = np.random.default_rng(52)
    lo = np.radians([r[0] for r in STUDY_RANGES_DEG])
    hi = np.radians([r[1] for r in STUDY_RANGES_DEG])
    theta = rng.uniform(lo, hi, size=(1000, 4))
    pose = closed_form(theta, leg.params, check=False)
    assert pose.closes.all()
    data = leg.new_data()
    worst_point = worst_residual = 0.0
    q = leg.q_reference.copy()
    for i in range(theta.shape[0]):
        q = solve_closure(leg, theta[i], q_guess=q, data=data, check_limits=False).q
        worst_residual = max(worst_residual, float(np.max(np.abs(loop_residual(leg, q, data)))))
        pts = leg_points(leg, q, data)
        for name in POINTS:
            worst_point = max(
                worst_point, float(np.max(np.abs(pts[name] - pose.points_m[name][i])))
            )
        s = study_from_leg_q(q, leg)
        assert s["spring_length_m"] == pytest.approx(pose.spring_length_m[i], abs=1e-9)
        for key in ("alpha_rad", "beta_rad", "beta1_rad"):
            d = (s[key] - getattr(pose, key)[i] + np.pi) % (2 * np.pi) - np.pi
            assert abs(d) < 1e-9, key
    assert worst_point <= 1e-9
    assert worst_residual <= 1e-10


def test_study_to_q_mapping_assembles_the_tree(leg):
    th = np.radians([5.0, -10.0, 25.0, 8.0])
    pose = closed_form(th, leg.params)
    q = leg_q_from_study(
        th, pose.alpha_rad, pose.beta_rad, pose.beta1_rad, pose.spring_length_m, leg
    )
    assert np.max(np.abs(loop_residual(leg, q))) < 1e-12
    back = study_from_leg_q(q, leg)
    assert back["theta_rad"] == pytest.approx(th)


def test_the_study_leg_always_closes_its_knee_loop():
    """|OA3| stays in [l2 − max|OA2|, l_b + l1 + l2] = [202, 669] mm ⊂ [|l4 − l5|, l4 + l5]."""
    th = np.radians(np.random.default_rng(3).uniform(-180, 180, size=(20000, 4)))
    assert closed_form(th, LegParams(), check=False).closes.all()


# With the study's lengths the knee loop closes for every angle (see above), so the failure is
# shown on a leg whose rear link is too short: |l4 − l5| = 369.32 mm.
SHORT_REAR_LINK = LegParams(l5_mm=200.0)


def test_loop_that_cannot_close_names_angles_and_condition():
    th = np.radians([0.0, 180.0, 0.0, 0.0])  # thigh folded up: |OA3| = 318 mm
    with pytest.raises(ClosureError) as err:
        closed_form(th, SHORT_REAR_LINK)
    msg = str(err.value)
    assert msg.startswith(
        "the loops cannot close at theta1 (waist) = 0 deg, theta2 (hip) = 180 deg"
    )
    assert "|OA3| = 318.19 mm must lie in [|l4 - l5|, l4 + l5] = [369.32, 769.32] mm" in msg
    assert not isinstance(err.value, StrokeError)


def test_numeric_closure_reports_no_assembly():
    mech = load_leg(SHORT_REAR_LINK)
    with pytest.raises(
        ClosureError, match=r"the loops cannot close at waist = 0 deg, hip = 180 deg"
    ):
        solve_closure(mech, np.radians([0.0, 180.0, 0.0, 0.0]))


def test_cs_outside_its_stroke_is_reported():
    # Knee hyper-extension stretches the CS beyond l6 + l7 = 450 mm.
    th = np.radians([0.0, 0.0, -40.0, 0.0])
    pose = closed_form(th, LegParams(), check=False)
    assert pose.closes and not pose.in_stroke and pose.spring_length_m > 0.45
    with pytest.raises(
        StrokeError,
        match=r"CS length L = 4\d\d\.\d\d mm is outside its stroke "
        r"\[l7, l6 \+ l7\] = \[300\.00, 450\.00\] mm",
    ):
        closed_form(th, LegParams())


def test_numeric_closure_reports_the_stroke(leg):
    with pytest.raises(
        StrokeError,
        match=r"the passive slide 'cs_slide' would need 4\d\d\.\d\d mm, "
        r"outside its stroke \[300\.00, 450\.00\] mm",
    ):
        solve_closure(leg, np.radians([0.0, 0.0, -40.0, 0.0]))


_LEG = functools.cache(load_leg)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_property_numeric_closure_reproduces_closed_form(unit):
    """Hypothesis: anywhere in the §5.2 ranges, the numeric assembly is the closed form's."""
    leg = _LEG()
    lo = np.radians([r[0] for r in STUDY_RANGES_DEG])
    hi = np.radians([r[1] for r in STUDY_RANGES_DEG])
    theta = lo + (np.asarray(unit) + 1) / 2 * (hi - lo)
    q = solve_closure(leg, theta, check_limits=False).q
    pose = closed_form(theta, leg.params, check=False)
    pts = leg_points(leg, q)
    for name in POINTS:
        assert np.max(np.abs(pts[name] - pose.points_m[name])) <= 1e-9
