"""The forces at the cuffs: the straps carry the device (two routes), explain the wearer's moments
(two routes), vanish for a massless device, and bad strap tables are refused by name."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.dynamics.tree_batch import TreeBatch
from exo_pin.errors import DeviceFileError, WearerError
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.cuff_checks import (
    balance_disagreement,
    massless_disagreement,
    moments_disagreement,
    pin_couples,
)
from exo_pin.wearer.cuff_report import (
    CuffChecks,
    cuff_self_checks,
    cuff_summary,
    cuff_table,
    format_cuff_table,
    sto_columns,
    study_cuff_checks,
    study_cuffs,
)
from exo_pin.wearer.cuff_straps import (
    DEFAULT_STRAPS,
    LINKS,
    StrapSpec,
    default_attachments,
    parse_attachments,
)
from exo_pin.wearer.cuffs import cuff_response, cuff_wrenches, massless_device
from exo_pin.wearer.inverse import wearer_moments
from exo_pin.wearer.mount import load_mount
from exo_pin.wearer.study import Condition, leg_laws, run_wearer_study

from .conftest import SHARED

SETUP = SHARED / "data" / "opensim" / "Gait10dof18musc" / "ID" / "walk_Setup_ID.xml"
SETUP_3D = SHARED / "data" / "opensim" / "Gait2354_Simbody" / "subject01_Setup_InverseDynamics.xml"
SPRING = SpringLaw.from_user(2.0, 150.0, compression_only=True)
DEVICE = ("exo_nospring", "exo", "exo_nospring_load", "exo_load")


def _study(setup):
    if not setup.exists():
        pytest.skip(f"shared OpenSim data not found at {setup} (../shared beside the project)")
    from exo_pin.wearer.trial import load_trial

    tr = load_trial(setup)
    return run_wearer_study(
        tr, load_mount(), load_params(), spring=SPRING, load_kg=20.0, stroke_check=False,
    )  # fmt: skip


@pytest.fixture(scope="module")
def study():
    return _study(SETUP)


@pytest.fixture(scope="module")
def study3d():
    return _study(SETUP_3D)


def _cuffs(cond: Condition, moments=None, attachments=None):
    att = attachments or default_attachments(cond.model)
    return cuff_wrenches(cond.model, cond.motion, moments or cond.moments, att)


def _reference(name: str) -> str:
    return "noexo_load" if name.endswith("_load") else "noexo"


@pytest.mark.parametrize("name", DEVICE)
def test_the_three_checks_hold_on_the_planar_trial(study, name):
    """Gait10dof18musc, study masses (50 kg per leg), 20 kg load, with and without spring."""
    cond = study.conditions[name]
    cuffs = _cuffs(cond)
    assert balance_disagreement(cond.model, cond.motion, cuffs) <= 1e-9
    assert massless_disagreement(cond.model, cond.motion, default_attachments(cond.model)) <= 1e-9
    assert moments_disagreement(cond, study.conditions[_reference(name)], cuffs) <= 1e-9
    # the load through the back strap against the wearer without load: the same identity
    assert moments_disagreement(cond, study.conditions["noexo"], cuffs) <= 1e-9
    checks = cuff_self_checks(
        balance_disagreement(cond.model, cond.motion, cuffs),
        massless_disagreement(cond.model, cond.motion, default_attachments(cond.model)),
        moments_disagreement(cond, study.conditions[_reference(name)], cuffs),
    )
    assert all(c.passed for c in checks), [c.line() for c in checks]


def test_a_sign_error_in_the_pin_forces_fails_check_3(study):
    cond = study.conditions["exo_load"]
    flipped = replace(cond.moments, pin_forces=-cond.moments.pin_forces)
    bad = _cuffs(cond, moments=flipped)
    assert moments_disagreement(cond, study.conditions["noexo_load"], bad) > 10.0  # N·m
    # the device's own balance cannot see it (the pin forces are internal to the device)
    assert balance_disagreement(cond.model, cond.motion, bad) <= 1e-9


def test_a_wrong_strap_point_moves_only_the_moment_about_it(study):
    """The wrench is the link's, wherever the strap sits: the force stays and the moment moves
    by ``Δp × F``."""
    cond = study.conditions["exo"]
    att = default_attachments(cond.model)
    moved = tuple(
        replace(a, point_m=tuple(np.add(a.point_m, [0.05, -0.02, 0.0]))) if a.link == "thigh" else a
        for a in att
    )
    a, b = _cuffs(cond, attachments=att), _cuffs(cond, attachments=moved)
    ca, cb = a["thigh_r"], b["thigh_r"]
    np.testing.assert_allclose(cb.force_N, ca.force_N, rtol=0, atol=1e-12)
    dp = cb.point_m - ca.point_m
    np.testing.assert_allclose(cb.moment_Nm, ca.moment_Nm - np.cross(dp, ca.force_N), atol=1e-9)
    np.testing.assert_allclose(cb.moment_origin_Nm, ca.moment_origin_Nm, atol=1e-9)


def test_the_3d_trial_checks_and_the_pins_couple(study3d):
    """Gait2354: checks 1 and 3 hold; the in-plane pins' couple (their two points differ across
    the plane) is carried by the back strap."""
    for name in ("exo_nospring_load", "exo_load"):
        cond = study3d.conditions[name]
        cuffs = _cuffs(cond)
        assert balance_disagreement(cond.model, cond.motion, cuffs) <= 1e-9
        assert moments_disagreement(cond, study3d.conditions["noexo_load"], cuffs) <= 1e-9
        couple = pin_couples(cond.model, cond.motion, cond.moments)
        assert np.abs(couple).max() > 1.0  # N·m: the pins' points do differ across the plane
        tb = TreeBatch(cond.model.model)
        z = tb.frame_placements(tb.kinematics(cond.motion.q), cond.model.base_frame)[0][:, :, 2]
        assert np.abs(np.einsum("ti,ti->t", couple, z)).max() <= 1e-9  # no twist about the pins
        # out of plane the cuffs shear; a planar trial has none at the thigh and shank
        assert np.abs(cuffs["thigh_r"].shear_N).max() > 1.0


def test_the_planar_trial_has_no_pin_couple_and_no_shear(study):
    cond = study.conditions["exo_load"]
    assert np.abs(pin_couples(cond.model, cond.motion, cond.moments)).max() <= 1e-9
    cuffs = _cuffs(cond)
    for label in ("back_mid", "belt_mid", "thigh_r", "thigh_l", "shank_r", "shank_l"):
        assert np.abs(cuffs[label].shear_N).max() <= 1e-9, label


def test_a_massless_device_with_a_spring_holds_itself(study):
    """Massless: the straps are the spring's only reactions, and they balance each other."""
    cond = study.conditions["exo"]
    light = massless_device(cond.model)
    assert light.added_mass_kg == 0.0 and cond.model.added_mass_kg > 0.0
    no_loads: list[list] = [[] for _ in cond.motion.time_s]
    m = wearer_moments(light, cond.motion, no_loads, leg_laws(SPRING, light))
    cuffs = cuff_wrenches(light, cond.motion, m, default_attachments(light))
    F = sum(c.force_N for c in cuffs.cuffs)
    M = sum(c.moment_origin_Nm for c in cuffs.cuffs)
    peak = max(np.abs(c.force_N).max() for c in cuffs.cuffs)
    assert peak > 100.0  # the spring pushes
    assert np.abs(F).max() <= 1e-9 * peak
    assert np.abs(M).max() <= 1e-9 * max(np.abs(c.moment_origin_Nm).max() for c in cuffs.cuffs)
    assert np.abs(cuffs["shoe_r"].force_N).max() <= 1e-9  # no pin on the foot link


def test_the_segment_components_and_the_pressure(study):
    cond = study.conditions["exo_load"]
    cuffs = _cuffs(cond)
    for c in cuffs.cuffs:
        a = c.attachment
        e = np.array([a.axis, a.normal])
        np.testing.assert_allclose(e @ e.T, np.eye(2), atol=1e-12)
        F2 = c.axial_N**2 + c.normal_N**2 + c.shear_N**2
        np.testing.assert_allclose(F2, np.sum(c.force_N**2, axis=1), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(c.pressure_kPa, np.abs(c.normal_N) / a.area_m2 / 1e3)
    # halving the thigh cuff's area doubles its pressure and changes nothing else
    spec = parse_attachments([{"link": "thigh", "area_cm2": 150.0}], "dev.toml")
    half = _cuffs(cond, attachments=default_attachments(cond.model, spec))
    np.testing.assert_allclose(half["thigh_r"].pressure_kPa, 2 * cuffs["thigh_r"].pressure_kPa)
    np.testing.assert_array_equal(half["shank_r"].pressure_kPa, cuffs["shank_r"].pressure_kPa)


def test_the_straps_sit_on_their_links_at_the_reference_pose(study):
    wm = study.conditions["exo"].model
    att = {a.label: a for a in default_attachments(wm)}
    assert set(att) == {"back_mid", "belt_mid"} | {
        f"{k}_{s}" for k in ("thigh", "shank", "shoe") for s in ("r", "l")
    }
    hm = wm.human
    data = hm.model.createData()
    import pinocchio as pin

    zero = np.zeros(hm.n)
    q_ref = hm.pin_state_into(hm.model, zero, zero, zero)[0]
    pin.framesForwardKinematics(hm.model, data, q_ref)
    places = {b: data.oMf[f] for b, f in hm.body_frame.items()}
    for side, leg in wm.legs.items():
        for link in ("thigh", "shank", "shoe"):
            a = att[f"{link}_{side}"]
            p0, p1 = (leg.points_ref_m[k] for k in LINKS[link][:2])
            expected = p0 + DEFAULT_STRAPS[link].at * (p1 - p0)
            np.testing.assert_allclose(
                places[a.body].act(np.array(a.point_m)), expected, atol=1e-12
            )
            axis = places[a.body].rotation @ np.array(a.axis)
            np.testing.assert_allclose(axis, (p1 - p0) / np.linalg.norm(p1 - p0), atol=1e-12)
    # the limits: Yandell et al. 2020 on thigh, shank and shoulders, 17 kPa everywhere
    assert att["thigh_r"].axial_limit_N == 870.0 and att["shank_l"].axial_limit_N == 700.0
    assert att["back_mid"].axial_limit_N == 620.0 and att["belt_mid"].axial_limit_N is None
    assert all(a.pressure_limit_kPa == 17.0 for a in att.values())


def test_columns_table_and_record(study):
    by_cond = {n: _cuffs(study.conditions[n]) for n in ("exo", "exo_load")}
    labels, data = sto_columns(by_cond)
    assert data.shape == (len(study.time_s), len(labels)) == (len(study.time_s), 2 * 8 * 5)
    assert "cuff_thigh_r_axial_N_exo_load" in labels
    assert "cuff_back_mid_pressure_kPa_exo" in labels
    assert "cuff_shank_l_moment_Nm_exo_load" in labels
    i = labels.index("cuff_shank_l_normal_N_exo_load")
    np.testing.assert_array_equal(data[:, i], by_cond["exo_load"]["shank_l"].normal_N)
    rows = cuff_table(by_cond)
    r = next(r for r in rows if (r.condition, r.name, r.side) == ("exo_load", "shank", "l"))
    assert r.pressure_peak_kPa == by_cond["exo_load"]["shank_l"].pressure_kPa.max()
    assert r.axial_rms_N <= r.axial_peak_N
    text = format_cuff_table(rows)
    assert ("OVER" in text) == (not all(r.within_limits for r in rows))
    rec = json.loads(json.dumps(cuff_summary(by_cond, CuffChecks(1e-16, 0.0, 0.0)).record()))
    assert rec["conditions"]["exo_load"]["shank_l"]["axial_limit_N"] == 700.0
    assert rec["straps"]["thigh_r"]["body"] == "femur_r"


def test_a_missing_or_doubled_strap_is_refused(study):
    cond = study.conditions["exo_load"]
    att = default_attachments(cond.model)
    with pytest.raises(WearerError, match="no strap holds .* body femur_r"):
        cuff_wrenches(
            cond.model, cond.motion, cond.moments, tuple(a for a in att if a.label != "thigh_r")
        )
    with pytest.raises(WearerError, match="hold the same body"):
        cuff_wrenches(cond.model, cond.motion, cond.moments, (*att, replace(att[2], name="extra")))
    with pytest.raises(WearerError, match="share a name and side"):
        cuff_wrenches(cond.model, cond.motion, cond.moments, (*att, att[2]))
    with pytest.raises(WearerError, match="has no device"):
        default_attachments(study.conditions["noexo"].model)
    with pytest.raises(WearerError, match="without device"):
        moments_disagreement(cond, study.conditions["exo"], _cuffs(cond))


@pytest.mark.parametrize(
    "entry, where",
    [
        ({"link": "thigh", "area_cm2": 0}, "area_cm2"),
        ({"link": "thigh", "area_cm2": -3.0}, "area_cm2"),
        ({"link": "knee"}, "link"),
        ({"link": "shank", "at": 1.2}, "at"),
        ({"link": "shank", "at": -0.1}, "at"),
        ({"link": "shank", "axial_limit_N": 0.0}, "axial_limit_N"),
        ({"link": "shoe", "pressure_limit_kPa": -17}, "pressure_limit_kPa"),
        ({"link": "shoe", "area_cm2": True}, "area_cm2"),
        ({"link": "shoe", "area_cm2": "big"}, "area_cm2"),
        ({"link": "shoe", "colour": "red"}, "unknown key"),
        ({"link": "shoe", "name": "Shoe Plate"}, "name"),
        ({"link": "shoe", "name": "thigh"}, "name"),
    ],
)
def test_bad_attachment_entries_name_the_file_and_the_entry(entry, where):
    with pytest.raises(DeviceFileError, match=where) as e:
        parse_attachments([entry], "device.toml")
    assert "device.toml" in str(e.value) and "[[attachment]]" in str(e.value)
    assert e.value.hint


def test_two_straps_on_one_link_are_refused():
    with pytest.raises(DeviceFileError, match="second strap on link 'thigh'"):
        parse_attachments([{"link": "thigh"}, {"link": "thigh", "at": 0.2}], "device.toml")


def test_a_good_entry_keeps_the_other_defaults():
    (s,) = parse_attachments(
        [{"link": "shank", "name": "calf", "at": 0.4, "pressure_limit_kPa": 45}], "d.toml"
    )
    assert s == StrapSpec("shank", "calf", 0.4, 180.0, 700.0, 45.0, "d.toml (the numbers given)")


def test_the_study_helpers_cover_every_device_condition(study):
    by_cond = study_cuffs(study)
    assert list(by_cond) == [c for c in study.conditions if c.startswith("exo")]
    worst = study_cuff_checks(study, by_cond)
    checks = cuff_self_checks(worst.balance, worst.massless, worst.moments)
    assert all(c.passed for c in checks), [c.line() for c in checks]
    # a wrong pin force anywhere fails the printed check
    bad = dict(by_cond)
    cond = study.conditions["exo"]
    bad["exo"] = _cuffs(cond, moments=replace(cond.moments, pin_forces=2 * cond.moments.pin_forces))
    worst = study_cuff_checks(study, bad)
    assert not cuff_self_checks(worst.balance, worst.massless, worst.moments)[2].passed


def test_the_device_files_attachments_reach_the_straps(study, tmp_path):
    from importlib import resources

    from exo_pin.wearer.cuff_straps import device_straps
    from exo_pin.wearer.device import build_wearer
    from exo_pin.wearer.device_file import load_device

    text = resources.files("exo_pin.wearer").joinpath("devices", "default.toml").read_text()
    human, params = study.conditions["exo"].model.human, load_params()
    good = tmp_path / "device.toml"
    good.write_text(text + '\n[[attachment]]\nlink = "thigh"\narea_cm2 = 150.0\n')
    wm = build_wearer(human, load_mount(), params, parts=load_device(good, params))
    (spec,) = device_straps(wm)
    assert (spec.link, spec.area_cm2, spec.source) == (
        "thigh",
        150.0,
        f"{good} (the numbers given)",
    )
    att = {a.label: a for a in default_attachments(wm, device_straps(wm))}
    assert att["thigh_l"].area_m2 == 0.015 and att["shank_r"].area_m2 == 0.018
    bad = tmp_path / "bad.toml"
    bad.write_text(text + '\n[[attachment]]\nlink = "shank"\narea_cm2 = 0\n')
    # refused where the device file is read, before any trial or model is touched
    with pytest.raises(DeviceFileError, match=r"bad.toml: \[\[attachment\]\] #1 .*area_cm2"):
        load_device(bad, params)
    assert device_straps(study.conditions["exo"].model) == []  # the shipped device: defaults


@pytest.mark.parametrize("loaded", [False, True])
def test_the_straps_are_affine_in_the_spring_force(study, loaded):
    """The spring's share of every strap: with and without spring on the same motion differ by
    ``Σ_side F_side(t)·slope_side(t)`` (the slope from a unit CS force through the pins)."""
    suffix = "_load" if loaded else ""
    exo, bare = study.conditions["exo" + suffix], study.conditions["exo_nospring" + suffix]
    att = default_attachments(exo.model)
    with_spring, without = _cuffs(exo, attachments=att), _cuffs(bare, attachments=att)
    slopes = cuff_response(exo.model, exo.motion, att)
    F = exo.moments.spring_force_N
    assert max(np.abs(f).max() for f in F.values()) > 50.0  # N: the spring does push
    for c in with_spring.cuffs:
        label = c.attachment.label
        for q in ("force_N", "moment_Nm", "normal_N", "axial_N"):
            change = getattr(c, q) - getattr(without[label], q)
            predicted = sum(
                (F[s][:, None] if change.ndim == 2 else F[s]) * getattr(slopes[s][label], q)
                for s in F
            )
            scale = max(np.abs(getattr(c, q)).max(), 1.0)
            assert np.abs(change - predicted).max() <= 1e-9 * scale, (label, q)
    # the foot link has no pin: no share of the spring
    assert all(np.abs(slopes[s]["shoe_r"].force_N).max() == 0.0 for s in F)


def test_the_cuff_limits_predict_the_cuffs_of_any_spring(study):
    from exo_pin.wearer.cuff_limits import cuff_limits
    from exo_pin.wearer.spring_limits import limit_values

    bare = study.conditions["exo_nospring_load"]
    att = default_attachments(bare.model)
    limits = {lim.name: lim for lim in cuff_limits(bare.model, bare.motion, bare.moments, att)}
    assert len(limits) == 8 + 5  # pressure on all 8 straps, axial on back, thighs, shanks
    for k, F0 in ((5.0, 0.0), (12.0, 300.0)):
        spring = SpringLaw.from_user(k, F0, compression_only=False)
        m = wearer_moments(bare.model, bare.motion, bare.loads.loads, leg_laws(spring, bare.model))
        full = cuff_wrenches(bare.model, bare.motion, m, att)
        forces = np.stack([m.spring_force_N[s] for s in bare.model.legs])
        for c in full.cuffs:
            a = c.attachment
            p = limits[f"cuff {a.name} {a.side} pressure"]
            assert np.abs(limit_values(p, forces) - c.normal_N).max() <= 1e-9 * (
                1 + abs(c.normal_N).max()
            )
            np.testing.assert_allclose(
                np.abs(limit_values(p, forces)) * p.scale, c.pressure_kPa, rtol=1e-9, atol=1e-12
            )
            assert p.limit * p.scale == pytest.approx(a.pressure_limit_kPa)
            if a.axial_limit_N is not None:
                x = limits[f"cuff {a.name} {a.side} axial"]
                assert np.abs(limit_values(x, forces) - c.axial_N).max() <= 1e-9 * (
                    1 + abs(c.axial_N).max()
                )
