"""The device on the wearer checked by two independent engines: MuJoCo and OpenSim.

MuJoCo: the combined model exported to MJCF (loops as connect equalities, ground loads as applied
body wrenches); ``mj_inverse`` projected on the wearer's coordinates equals exo-pin's
``wearer_moments`` at the frames of a real walking trial.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from exo_pin.export.mjcf import ExportError
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.device import build_wearer
from exo_pin.wearer.inverse import wearer_moments
from exo_pin.wearer.loads import added_wrench, augment
from exo_pin.wearer.motion import follow
from exo_pin.wearer.mount import load_mount
from exo_pin.wearer.study import SpringSetting

from .conftest import SHARED

SETUP = SHARED / "data" / "opensim" / "Gait10dof18musc" / "ID" / "walk_Setup_ID.xml"
EVERY = 5  # every 5th frame of the trial's 151: 31 frames, stance and swing of both legs


@pytest.fixture(scope="module")
def trial():
    if not SETUP.exists():
        pytest.skip(f"shared OpenSim data not found at {SETUP} (../shared beside the project)")
    from exo_pin.wearer.trial import load_trial

    return load_trial(SETUP)


def _params():
    # a5 = 40 mm keeps the CS inside its stroke through this trial's knee hyper-extension
    return load_params().replace(a5_mm=40.0)


def _setup(trial, *, device=True, load_kg=20.0, params=None):
    """The combined model, its motion and the augmented ground loads on every EVERY-th frame."""
    sel = slice(0, None, EVERY)
    wm = build_wearer(
        trial.human, load_mount(), params or _params(), device=device, load_kg=load_kg
    )
    motion = follow(wm, trial.time_s[sel], trial.q[sel], trial.v[sel], trial.a[sel])
    loads = [trial.loads[i] for i in range(len(trial.time_s))[sel]]
    aug = augment(wm, loads, added_wrench(wm, motion))
    return wm, motion, aug


def _worst_relative(u, ref):
    """The largest disagreement of each column relative to that column's peak."""
    return float((np.abs(u - ref).max(axis=0) / np.abs(ref).max(axis=0)).max())


# --- MuJoCo ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("device", "load_kg"), [(True, 20.0), (True, 0.0), (False, 20.0)])
def test_mujoco_inverse_dynamics_equals_wearer_moments(trial, device, load_kg):
    """Nᵀ·(qfrc_inverse − Jᵀ·f_ground) from MuJoCo equals exo-pin's moments (≤ 1e-6 relative),
    and MuJoCo sees the loops closed by exo-pin's closure."""
    mujoco = pytest.importorskip("mujoco")
    from exo_pin.wearer.mjcf import mujoco_wearer_moments, wearer_to_mjcf

    wm, motion, aug = _setup(trial, device=device, load_kg=load_kg)
    mj = mujoco.MjModel.from_xml_string(wearer_to_mjcf(wm))
    assert mj.neq == 2 * len(wm.legs)  # two pins per leg
    ref = wearer_moments(wm, motion, aug.loads).u
    u, residual = mujoco_wearer_moments(mj, wm, motion, aug.loads)
    assert residual <= 1e-12
    assert _worst_relative(u, ref) <= 1e-6
    # the ground loads matter: without them MuJoCo's answer is far off
    bare, _ = mujoco_wearer_moments(mj, wm, motion, [[] for _ in motion.time_s])
    assert _worst_relative(bare, ref) > 0.1


def test_mujoco_spring_as_generalized_force_and_as_joint_spring(trial):
    """With the CS spring: as a generalized force on the slide, and as MuJoCo's own joint spring
    in the file (qfrc_passive), MuJoCo equals exo-pin (≤ 1e-6 relative)."""
    mujoco = pytest.importorskip("mujoco")
    from exo_pin.wearer.mjcf import mujoco_wearer_moments, wearer_to_mjcf

    wm, motion, aug = _setup(trial)
    setting = SpringSetting(2.0, 30.0, compression_only=False)  # linear: MuJoCo's joint spring
    res = wearer_moments(wm, motion, aug.loads, setting.laws(wm))
    without = wearer_moments(wm, motion, aug.loads).u
    assert np.abs(res.u - without).max() > 1.0  # the spring changes the moments [N·m]
    mj = mujoco.MjModel.from_xml_string(wearer_to_mjcf(wm))
    u, _ = mujoco_wearer_moments(mj, wm, motion, aug.loads, spring_force_N=res.spring_force_N)
    assert _worst_relative(u, res.u) <= 1e-6
    sprung = mujoco.MjModel.from_xml_string(wearer_to_mjcf(wm, spring=(2000.0, 30.0)))
    u2, _ = mujoco_wearer_moments(sprung, wm, motion, aug.loads)
    assert _worst_relative(u2, res.u) <= 1e-6


def _massless_rear(params):
    out = copy.copy(params)
    for n in ("m5_kg", "m6_kg", "m7_cylinder_kg", "m7_rod_kg"):
        object.__setattr__(out, n, 0.0)
    return out


def test_mjcf_errors(trial):
    from exo_pin.wearer.mjcf import wearer_to_mjcf, write_wearer_mjcf

    wm = build_wearer(trial.human, load_mount(), _massless_rear(_params()))
    with pytest.raises(
        ExportError, match=r"body 'r_rear_hip_body' \(joint 'r_rear_hip'\) has no mass"
    ):
        wearer_to_mjcf(wm)
    wm = build_wearer(trial.human, load_mount(), _params())
    with pytest.raises(ExportError, match=r"spring must be \(k > 0 N/m, finite F0 N\), got \(-1"):
        wearer_to_mjcf(wm, spring=(-1.0, 0.0))
    with pytest.raises(ExportError, match=r"at least MuJoCo's mjMINVAL = 1e-15 kg·m², got 0"):
        wearer_to_mjcf(wm, inertia_floor_kgm2=0.0)
    with pytest.raises(ExportError, match="is the wearer's model file"):
        write_wearer_mjcf(wm, trial.human.path, overwrite=True)
