"""The committed URDF is what the generator makes of the committed parameters, and it loads."""

from __future__ import annotations

import logging
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.cli import main
from exo_pin.mechanism.leg import DEFAULT_LOOPS_PATH, DEFAULT_URDF_PATH
from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH, load_params
from exo_pin.mechanism.urdfgen import leg_loops_json, leg_urdf


def test_committed_files_are_reproduced_byte_for_byte():
    params = load_params(DEFAULT_PARAMS_PATH)
    assert (
        leg_urdf(params) == DEFAULT_URDF_PATH.read_text()
    ), "urdf/exo_leg.urdf is stale: run `exo-pin urdf` and commit the result"
    assert (
        leg_loops_json(params) == DEFAULT_LOOPS_PATH.read_text()
    ), "urdf/exo_leg.loops.json is stale: run `exo-pin urdf` and commit the result"


def test_cli_writes_elsewhere_without_touching_the_committed_files(tmp_path):
    before = DEFAULT_URDF_PATH.read_bytes()
    assert main(["urdf", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "exo_leg.urdf").read_bytes() == before
    assert DEFAULT_URDF_PATH.read_bytes() == before


def test_loads_in_pinocchio_without_output(capfd):
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF_PATH))
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")
    assert model.nq == model.nv == 8
    names = {model.names[i] for i in range(1, model.njoints)}
    assert names == {
        "waist",
        "hip",
        "knee",
        "ankle",
        "rear_hip",
        "rear_knee",
        "cs_hinge",
        "cs_slide",
    }


def test_loads_in_yourdfpy_without_warning(caplog):
    import yourdfpy

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with caplog.at_level(logging.WARNING):
            robot = yourdfpy.URDF.load(
                str(DEFAULT_URDF_PATH), build_scene_graph=True, load_meshes=False
            )
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert set(robot.actuated_joint_names) == {
        "waist",
        "hip",
        "knee",
        "ankle",
        "rear_hip",
        "rear_knee",
        "cs_hinge",
        "cs_slide",
    }
    assert robot.validate()


def test_masses_and_slender_rod_inertias():
    p = load_params()
    model = pin.buildModelFromUrdf(str(DEFAULT_URDF_PATH))
    total = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert total == pytest.approx(p.m2_kg + p.m3_kg + p.m4_kg + p.m5_kg + p.m6_kg + 6 + p.m8_kg)
    L = p.lengths_m
    cases = {
        "waist": (p.m2_kg, L["l1"]),
        "hip": (p.m3_kg, L["l2"]),
        "knee": (p.m4_kg, L["l3"]),
        "ankle": (p.m8_kg, L["l8"]),
        "rear_hip": (p.m5_kg, L["l4"]),
        "rear_knee": (p.m6_kg, L["l5"]),
        "cs_hinge": (p.m7_cylinder_kg, L["l6"]),
        "cs_slide": (p.m7_rod_kg, L["l7"]),
    }
    for joint, (m, length) in cases.items():
        inertia = model.inertias[model.getJointId(joint)]
        assert inertia.mass == pytest.approx(m)
        # Sagittal rotations are about y: m·L²/12 about the centre, centre at the midpoint.
        assert inertia.inertia[1, 1] == pytest.approx(m * length**2 / 12)
        assert np.linalg.norm(inertia.lever) == pytest.approx(length / 2)


def test_primitive_visuals_only():
    root = ET.parse(DEFAULT_URDF_PATH).getroot()
    shapes = [g[0].tag for g in root.iter("geometry")]
    assert set(shapes) == {"cylinder", "sphere"}
    assert not list(root.iter("mesh"))
    cs = root.find("link[@name='cs_cylinder']/visual/geometry/cylinder")
    rod = root.find("link[@name='cs_rod']/visual/geometry/cylinder")
    assert float(cs.get("radius")) > float(rod.get("radius"))  # a cylinder and a thinner rod
