"""MJCF export: the file loads in MuJoCo and MuJoCo agrees with Pinocchio (issue 4, §3(c)).

MuJoCo is a dev dependency: the tests that need it skip, saying so, when it is not importable.
Every sample is seeded (the ``rng`` fixture).
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.cli import main
from exo_pin.errors import ExportError
from exo_pin.export.mjcf import mechanism_to_mjcf, write_mjcf
from exo_pin.mechanism.closure import MotionSolution, dependent_motion, solve_closure
from exo_pin.mechanism.leg import Leg
from exo_pin.mechanism.model import Mechanism

from .mujoco_checks import mujoco_addresses, mujoco_null_space, mujoco_projected_torques

N_SAMPLES = 100
SPRING_N_PER_M = 2000.0  # the study's k = 2 N/mm
PRELOAD_N = 50.0


@pytest.fixture(scope="module")
def mj() -> ModuleType:
    return pytest.importorskip(
        "mujoco", reason="mujoco (the dev extra) is not installed: MuJoCo checks of the export"
    )


@pytest.fixture(params=["leg", "fourbar"])
def mech(request: pytest.FixtureRequest) -> Mechanism:
    return request.getfixturevalue(request.param)


def _actuated_box(mech: Mechanism) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(mech, Leg):  # the leg: ±20° and a flexed knee (θ3 ≥ 0)
        return np.radians([-20.0, -20.0, 0.0, -20.0]), np.radians([20.0, 20.0, 20.0, 20.0])
    n = len(mech.actuated)  # the four-bar's crank turns fully
    return np.full(n, -np.pi), np.full(n, np.pi)


def _samples(
    mech: Mechanism, rng: np.random.Generator, n: int = N_SAMPLES
) -> Iterator[tuple[np.ndarray, MotionSolution]]:
    """Seeded assembled states: ``q`` from the closure, ``v``, ``a`` from the motion."""
    lo, hi = _actuated_box(mech)
    data = mech.new_data()
    q = mech.q_reference.copy()
    for _ in range(n):
        q_act = rng.uniform(lo, hi)
        # The CS stroke is not the point here (MuJoCo's joints are unlimited): no limit check.
        q = solve_closure(mech, q_act, q, check_limits=False, data=data).q
        v_act = rng.uniform(-3.0, 3.0, len(q_act))
        a_act = rng.uniform(-20.0, 20.0, len(q_act))
        yield q, dependent_motion(mech, q, v_act, a_act, data)


def _compile(mj: ModuleType, mech: Mechanism, **options: Any) -> Any:
    return mj.MjModel.from_xml_string(mechanism_to_mjcf(mech, **options))


def _spring_force(mech: Mechanism, q: np.ndarray) -> np.ndarray:
    """``τ_passive``: the CS force ``F = F0 + k·(L_ref − L)`` on the slide, zero elsewhere."""
    assert mech.spring_joint is not None and mech.spring_reference_length_m is not None
    tau = np.zeros(mech.model.nv)
    i = mech.idx_q(mech.spring_joint)
    tau[i] = PRELOAD_N + SPRING_N_PER_M * (mech.spring_reference_length_m - q[i])
    return tau


# --- the text alone --------------------------------------------------------------------------


def test_export_does_not_import_mujoco() -> None:
    code = (
        "import sys\n"
        "from exo_pin.export.mjcf import mechanism_to_mjcf\n"
        "from exo_pin.mechanism.leg import load_leg\n"
        "assert mechanism_to_mjcf(load_leg()).startswith('<mujoco')\n"
        "assert 'mujoco' not in sys.modules, 'exo_pin.export.mjcf imported mujoco'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_text_holds_loops_sites_and_reference_keyframe(leg: Mechanism) -> None:
    text = mechanism_to_mjcf(leg)
    assert '<connect name="knee_pin" site1="knee_pin_front" site2="knee_pin_rear" />' in text
    assert '<connect name="cs_pin" site1="cs_pin_shank" site2="cs_pin_rod" />' in text
    assert '<option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">' in text
    assert 'boundinertia="1e-12"' in text and 'angle="radian"' in text
    assert text.count('damping="0" limited="false"') == leg.model.njoints - 1
    assert '<key name="reference"' in text


def test_bad_arguments_are_refused(leg: Mechanism, fourbar: Mechanism) -> None:
    with pytest.raises(ExportError, match=r"timestep_s must be a positive number of seconds"):
        mechanism_to_mjcf(leg, timestep_s=0.0)
    with pytest.raises(ExportError, match=r"at least MuJoCo's mjMINVAL = 1e-15 kg·m², got 0"):
        mechanism_to_mjcf(leg, inertia_floor_kgm2=0)
    with pytest.raises(ExportError, match="the mechanism declares no spring joint"):
        mechanism_to_mjcf(fourbar, spring_stiffness_n_per_m=1000.0)
    with pytest.raises(ExportError, match="spring_preload_n needs spring_stiffness_n_per_m"):
        mechanism_to_mjcf(leg, spring_preload_n=10.0)


def test_write_mjcf_keeps_existing_files_and_inputs(fourbar: Mechanism, tmp_path) -> None:
    path = write_mjcf(fourbar, tmp_path / "sub" / "fourbar.xml")
    assert path.read_text().startswith("<mujoco")
    path.write_text("mine")
    with pytest.raises(ExportError, match=r"fourbar\.xml exists; pass overwrite=True to replace"):
        write_mjcf(fourbar, path)
    assert path.read_text() == "mine"
    write_mjcf(fourbar, path, overwrite=True)
    assert path.read_text().startswith("<mujoco")
    assert fourbar.urdf_path is not None
    with pytest.raises(ExportError, match="is an input of the mechanism"):
        write_mjcf(fourbar, fourbar.urdf_path, overwrite=True)


# --- in MuJoCo -------------------------------------------------------------------------------


def test_loads_with_the_same_bodies_joints_masses_and_loops(mj: ModuleType, mech: Mechanism):
    model = mech.model
    m = _compile(mj, mech)
    assert m.njnt == model.njoints - 1 and m.nq == model.nq and m.nv == model.nv
    assert m.nbody - 1 == model.njoints - 1
    assert m.neq == len(mech.loops)
    assert all(t == mj.mjtEq.mjEQ_CONNECT for t in m.eq_type)
    assert mj.mj_getTotalmass(m) == pytest.approx(pin.computeTotalMass(model), rel=1e-15)
    for i in range(1, model.njoints):
        jid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, model.names[i])
        body = m.jnt_bodyid[jid]
        assert m.body_mass[body] == pytest.approx(model.inertias[i].mass, rel=1e-15)
        assert m.jnt_limited[jid] == 0 and m.dof_damping[m.jnt_dofadr[jid]] == 0.0
        # The principal moments: exact, except those below the floor, raised to it.
        exact = np.sort(np.linalg.eigvalsh(model.inertias[i].inertia))
        expected = np.maximum(exact, 1e-12)
        np.testing.assert_allclose(np.sort(m.body_inertia[body]), expected, rtol=1e-14, atol=0)
    np.testing.assert_array_equal(m.opt.gravity, model.gravity.linear)
    assert m.opt.integrator == mj.mjtIntegrator.mjINT_RK4


def test_reference_keyframe_is_assembled(mj: ModuleType, mech: Mechanism) -> None:
    m = _compile(mj, mech)
    d = mj.MjData(m)
    mj.mj_resetDataKeyframe(m, d, mj.mj_name2id(m, mj.mjtObj.mjOBJ_KEY, "reference"))
    qadr, _ = mujoco_addresses(m, mech)
    np.testing.assert_allclose(d.qpos[qadr], mech.q_reference, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(
        d.qpos[qadr][mech.actuated_idx], mech.q_reference[mech.actuated_idx]
    )
    mj.mj_forward(m, d)
    rows = d.efc_type == mj.mjtConstraint.mjCNSTR_EQUALITY
    assert rows.sum() == 3 * len(mech.loops)
    assert np.max(np.abs(d.efc_pos[rows])) < 1e-12  # closed on export, not as declared


def test_kinematics_agree(mj: ModuleType, mech: Mechanism, rng: np.random.Generator) -> None:
    model = mech.model
    m = _compile(mj, mech)
    d = mj.MjData(m)
    data = mech.new_data()
    qadr, _ = mujoco_addresses(m, mech)
    bodies = [
        (i, m.jnt_bodyid[mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, model.names[i])])
        for i in range(1, model.njoints)
    ]
    sites = [
        (model.getFrameId(mj.mj_id2name(m, mj.mjtObj.mjOBJ_SITE, s)), s) for s in range(m.nsite)
    ]
    assert {lp.frame_a for lp in mech.loops} | {lp.frame_b for lp in mech.loops} <= {
        model.frames[f].name for f, _ in sites
    }
    worst_pos = worst_rot = worst_efc = 0.0
    for q, _ in _samples(mech, rng):
        d.qpos[qadr] = q
        mj.mj_forward(m, d)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, b in bodies:
            worst_pos = max(worst_pos, np.max(np.abs(d.xpos[b] - data.oMi[i].translation)))
            worst_rot = max(
                worst_rot, np.max(np.abs(d.xmat[b].reshape(3, 3) - data.oMi[i].rotation))
            )
        for f, s in sites:
            worst_pos = max(worst_pos, np.max(np.abs(d.site_xpos[s] - data.oMf[f].translation)))
        rows = d.efc_type == mj.mjtConstraint.mjCNSTR_EQUALITY
        worst_efc = max(worst_efc, np.max(np.abs(d.efc_pos[rows])))
    assert worst_pos <= 1e-12, worst_pos
    assert worst_rot <= 1e-12, worst_rot
    assert worst_efc <= 1e-10, worst_efc


def test_projected_inverse_dynamics_match_pinocchio(
    mj: ModuleType, mech: Mechanism, rng: np.random.Generator
) -> None:
    """The core check: ``Gᵀ·qfrc_inverse = Gᵀ·rnea(q, v, a)`` (MuJoCo's ``G`` vs Pinocchio's)."""
    m = _compile(mj, mech)
    d = mj.MjData(m)
    data = mech.new_data()
    worst_rel = worst_g = 0.0
    for q, motion in _samples(mech, rng):
        u_pin = motion.G.T @ pin.rnea(mech.model, data, q, motion.v, motion.a)
        u_mj = mujoco_projected_torques(m, mech, q, motion.v, motion.a, mj_data=d)
        worst_rel = max(worst_rel, np.max(np.abs(u_mj - u_pin)) / np.max(np.abs(u_pin)))
        worst_g = max(worst_g, np.max(np.abs(mujoco_null_space(m, d, mech) - motion.G)))
    assert worst_rel <= 1e-6, worst_rel  # measured: ~1e-14
    assert worst_g <= 1e-10, worst_g


def test_qfrc_inverse_carries_only_a_soft_constraint_force_that_g_removes(
    mj: ModuleType, leg: Mechanism, rng: np.random.Generator
) -> None:
    """``qfrc_inverse = rnea − qfrc_constraint``: not the rigid reaction, and ``Gᵀ`` kills it."""
    m = _compile(mj, leg)
    d = mj.MjData(m)
    data = leg.new_data()
    qadr, vadr = mujoco_addresses(m, leg)
    for q, motion in _samples(leg, rng, 10):
        tau = pin.rnea(leg.model, data, q, motion.v, motion.a)
        d.qpos[qadr], d.qvel[vadr], d.qacc[vadr] = q, motion.v, motion.a
        mj.mj_inverse(m, d)
        scale = np.max(np.abs(tau))
        np.testing.assert_allclose(
            d.qfrc_inverse[vadr] + d.qfrc_constraint[vadr], tau, rtol=0, atol=1e-12 * scale
        )
        assert np.max(np.abs(motion.G.T @ d.qfrc_constraint[vadr])) <= 1e-12 * scale


def test_spring_as_passive_force_or_in_the_mjcf(
    mj: ModuleType, leg: Mechanism, rng: np.random.Generator
) -> None:
    """``u = Gᵀ(rnea − τ_passive)``, with the CS force subtracted by hand or by MuJoCo itself."""
    plain = _compile(mj, leg)
    sprung = _compile(mj, leg, spring_stiffness_n_per_m=SPRING_N_PER_M, spring_preload_n=PRELOAD_N)
    d_plain, d_sprung = mj.MjData(plain), mj.MjData(sprung)
    data = leg.new_data()
    _, vadr = mujoco_addresses(sprung, leg)
    worst = 0.0
    for q, motion in _samples(leg, rng):
        tau_passive = _spring_force(leg, q)
        u_pin = motion.G.T @ (pin.rnea(leg.model, data, q, motion.v, motion.a) - tau_passive)
        u_hand = mujoco_projected_torques(
            plain, leg, q, motion.v, motion.a, tau_passive, mj_data=d_plain
        )
        u_mjcf = mujoco_projected_torques(sprung, leg, q, motion.v, motion.a, mj_data=d_sprung)
        np.testing.assert_allclose(d_sprung.qfrc_passive[vadr], tau_passive, rtol=1e-13, atol=0)
        scale = np.max(np.abs(u_pin))
        worst = max(worst, np.max(np.abs(u_hand - u_pin)) / scale)
        worst = max(worst, np.max(np.abs(u_mjcf - u_pin)) / scale)
    assert worst <= 1e-6, worst


def test_inertia_floor_leaves_the_planar_dynamics_unchanged(
    mj: ModuleType, mech: Mechanism, rng: np.random.Generator
) -> None:
    """The rods' zero axial moment, raised from 1e-15 to 1e-4 kg·m², changes no torque.

    All hinges turn about the plane's normal, a principal axis of every body, so the raised
    (in-plane, axial) moment never enters the planar dynamics. 1e-4 kg·m² is 12 % of the
    four-bar crank's real moment; a floor above a real moment is refused.
    """
    low, high = (
        _compile(mj, mech, inertia_floor_kgm2=1e-15),
        _compile(mj, mech, inertia_floor_kgm2=1e-4),
    )
    d_low, d_high = mj.MjData(low), mj.MjData(high)
    worst = 0.0
    for q, motion in _samples(mech, rng, 20):
        u_low = mujoco_projected_torques(low, mech, q, motion.v, motion.a, mj_data=d_low)
        u_high = mujoco_projected_torques(high, mech, q, motion.v, motion.a, mj_data=d_high)
        worst = max(worst, np.max(np.abs(u_high - u_low)) / np.max(np.abs(u_low)))
    assert worst <= 1e-14, worst


def test_inertia_floor_above_a_real_moment_is_refused(fourbar: Mechanism) -> None:
    with pytest.raises(
        ExportError,
        match=r"inertia_floor_kgm2 = 0\.001 kg·m² would raise body 'crank_link''s principal "
        r"moment 0\.000833333333333 kg·m²; use a floor below it",
    ):
        mechanism_to_mjcf(fourbar, inertia_floor_kgm2=1e-3)


def test_projected_torques_accept_mjcf_text(mj: ModuleType, fourbar: Mechanism, rng) -> None:
    q, motion = next(_samples(fourbar, rng, 1))
    u_text = mujoco_projected_torques(mechanism_to_mjcf(fourbar), fourbar, q, motion.v, motion.a)
    u_model = mujoco_projected_torques(_compile(mj, fourbar), fourbar, q, motion.v, motion.a)
    np.testing.assert_array_equal(u_text, u_model)
    assert u_text.shape == (len(fourbar.actuated),)


# --- the command -----------------------------------------------------------------------------


def test_cli_writes_prints_and_refuses_to_overwrite(tmp_path, capsys) -> None:
    out = tmp_path / "leg.xml"
    assert main(["export", "--mjcf", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}: 8 bodies and joints, 2 connect constraints (knee_pin, cs_pin)" in printed
    assert out.read_text().startswith('<mujoco model="exo_leg">')

    out.write_text("keep me")
    assert main(["export", "--mjcf", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"exo-pin export: error: {out}: changed since exo-pin wrote it: move it, choose another "
        "--mjcf, or pass --force to replace it\n"
    )
    assert out.read_text() == "keep me"

    assert main(["export", "--mjcf", str(out), "--force"]) == 0
    assert out.read_text().startswith("<mujoco")


def test_cli_other_mechanism_and_inputs_are_safe(fourbar: Mechanism, tmp_path, capsys) -> None:
    assert fourbar.urdf_path is not None and fourbar.loops_path is not None
    urdf, loops = str(fourbar.urdf_path), str(fourbar.loops_path)
    out = tmp_path / "fourbar.xml"
    assert main(["export", "--mjcf", str(out), "--urdf", urdf, "--loops", loops]) == 0
    assert "1 connect constraints (coupler_rocker_pin)" in capsys.readouterr().out
    before = fourbar.urdf_path.read_text()
    assert main(["export", "--mjcf", urdf, "--urdf", urdf, "--force"]) == 2
    assert "is an input of the mechanism; choose another file name" in capsys.readouterr().err
    assert fourbar.urdf_path.read_text() == before
    assert main(["export", "--mjcf", str(tmp_path / "x.xml"), "--loops", loops]) == 2
    assert "--loops needs --urdf" in capsys.readouterr().err
