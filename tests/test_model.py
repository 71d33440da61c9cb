"""The loader: the leg, the four-bar fixture, and clear errors for bad files."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.errors import ModelFileError, UnknownFrameError
from exo_pin.mechanism.leg import LEG_JOINTS, load_leg, study_from_leg_q
from exo_pin.mechanism.model import load_mechanism
from exo_pin.mechanism.params import LegParams

from .conftest import FIXTURES


def test_leg_contents(leg):
    assert set(leg.joint_names) == set(LEG_JOINTS)
    assert leg.actuated == ("waist", "hip", "knee", "ankle")
    assert set(leg.passive) == {"rear_hip", "rear_knee", "cs_hinge", "cs_slide"}
    assert [lp.name for lp in leg.loops] == ["knee_pin", "cs_pin"]
    assert len(leg.constraint_models) == 2
    assert all(cm.type == pin.ContactType.CONTACT_3D for cm in leg.constraint_models)
    assert leg.params == LegParams()
    assert leg.spring_joint == "cs_slide"
    # The index map agrees with Pinocchio's own (never the declaration order).
    for name in LEG_JOINTS:
        assert leg.idx_q(name) == leg.model.joints[leg.model.getJointId(name)].idx_q
    with pytest.raises(
        UnknownFrameError, match="no joint 'shin' in the model; known joints: 'rear_hip', "
    ):
        leg.idx_q("shin")


def test_reference_assembly_is_the_spec_neutral_posture(leg):
    s = study_from_leg_q(leg.q_reference, leg)
    assert np.degrees(s["alpha_rad"]) == pytest.approx(123.5, abs=0.05)
    assert s["spring_length_m"] == pytest.approx(0.442, abs=0.0005)


def test_leg_for_other_parameters_is_built_in_memory():
    mech = load_leg(LegParams(a5_mm=80.0))
    assert mech.urdf_path is None
    assert mech.spring_reference_length_m > load_leg().spring_reference_length_m


def test_fourbar_fixture(fourbar):
    assert fourbar.actuated == ("crank",)
    assert fourbar.passive == ("coupler", "rocker")
    assert fourbar.n_constraints == 2
    assert not hasattr(fourbar, "params")  # a generic mechanism carries no leg parameters


def _copy_fourbar(tmp_path, edit=None):
    urdf = tmp_path / "fourbar.urdf"
    shutil.copy(FIXTURES / "fourbar.urdf", urdf)
    doc = json.loads((FIXTURES / "fourbar.loops.json").read_text())
    if edit:
        edit(doc)
    (tmp_path / "fourbar.loops.json").write_text(json.dumps(doc))
    return urdf


def test_missing_urdf(tmp_path):
    with pytest.raises(ModelFileError, match=r"nope\.urdf: file: URDF not found"):
        load_mechanism(tmp_path / "nope.urdf")


def test_missing_loops(tmp_path):
    urdf = tmp_path / "fourbar.urdf"
    shutil.copy(FIXTURES / "fourbar.urdf", urdf)
    with pytest.raises(
        ModelFileError, match=r"fourbar\.loops\.json: file: loop declaration not found"
    ):
        load_mechanism(urdf)


def test_malformed_xml(tmp_path):
    urdf = _copy_fourbar(tmp_path)
    urdf.write_text(urdf.read_text().replace("</robot>", ""))
    with pytest.raises(ModelFileError, match=r"fourbar\.urdf: line \d+: malformed XML"):
        load_mechanism(urdf)


def test_malformed_json(tmp_path):
    urdf = _copy_fourbar(tmp_path)
    (tmp_path / "fourbar.loops.json").write_text('{"loops": [}')
    with pytest.raises(ModelFileError, match=r"fourbar\.loops\.json: line 1: not valid JSON"):
        load_mechanism(urdf)


def test_loop_naming_a_missing_frame(tmp_path):
    def edit(doc):
        doc["loops"][0]["frame_b"] = "rocker_tip"

    urdf = _copy_fourbar(tmp_path, edit)
    with pytest.raises(ModelFileError) as err:
        load_mechanism(urdf)
    assert str(err.value).endswith(
        "fourbar.loops.json: loops[0] (coupler_rocker_pin).frame_b: "
        "frame 'rocker_tip' does not exist in fourbar.urdf"
    )


def test_loop_on_one_body(tmp_path):
    def edit(doc):
        doc["loops"][0]["frame_b"] = "coupler_link"

    urdf = _copy_fourbar(tmp_path, edit)
    with pytest.raises(
        ModelFileError,
        match=r"loops\[0\] \(coupler_rocker_pin\): frames "
        r"'coupler_end' and 'coupler_link' sit on one body",
    ):
        load_mechanism(urdf)


def test_unknown_actuated_joint_and_wrong_count(tmp_path):
    urdf = _copy_fourbar(tmp_path, lambda d: d.update(actuated=["crank_x"]))
    with pytest.raises(ModelFileError, match="actuated: joint 'crank_x' does not exist"):
        load_mechanism(urdf)
    urdf = _copy_fourbar(tmp_path, lambda d: d.update(actuated=["crank", "rocker"]))
    with pytest.raises(ModelFileError, match="leave -1 free coordinates"):
        load_mechanism(urdf)


def test_continuous_joint_is_refused(tmp_path):
    urdf = _copy_fourbar(tmp_path)
    urdf.write_text(
        urdf.read_text().replace('name="crank" type="revolute"', 'name="crank" type="continuous"')
    )
    with pytest.raises(ModelFileError, match='joint "crank": type JointModelRUBY is not supported'):
        load_mechanism(urdf)
