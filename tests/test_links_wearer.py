"""The rear chain's loads on the wearer: end values, Newton–Euler with Pinocchio's frame
accelerations of the combined model, and the statics of a massless rear chain."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.errors import ExoPinError
from exo_pin.links.loads import LINK_NAMES, LinkLoads, rot90
from exo_pin.links.sections import TubeSection
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.device import build_wearer
from exo_pin.wearer.links import run_wearer_links, wearer_link_loads
from exo_pin.wearer.mount import load_mount
from exo_pin.wearer.study import leg_laws, run_condition

from .conftest import SHARED

OPENSIM = SHARED / "data" / "opensim"
SETUPS = {
    "2d": OPENSIM / "Gait10dof18musc" / "ID" / "walk_Setup_ID.xml",
    "3d": OPENSIM / "Gait2354_Simbody" / "subject01_Setup_InverseDynamics.xml",
}
_BODY = {"l4": "rear_hip", "l5": "rear_knee", "cs_cylinder": "cs_hinge", "cs_rod": "cs_slide"}
_TRIALS: dict = {}


def _trial(which: str):  # type: ignore[no-untyped-def]
    if not SETUPS[which].exists():
        pytest.skip(f"needs the shared OpenSim examples ({SETUPS[which]} is absent)")
    if which not in _TRIALS:
        from exo_pin.wearer.trial import load_trial

        _TRIALS[which] = load_trial(SETUPS[which])
    return _TRIALS[which]


def _case(which: str, massless_rear: bool = False):  # type: ignore[no-untyped-def]
    tr = _trial(which)
    params = load_params().replace(a5_mm=40.0)
    wm = build_wearer(tr.human, load_mount(), params, load_kg=20.0)
    if massless_rear:  # the parameter file refuses zero masses: empty the bodies instead
        for side in wm.legs:
            for name in _BODY.values():
                for model in (wm.model, wm.added):
                    model.inertias[model.getJointId(f"{side}_{name}")] = pin.Inertia.Zero()
    spring = leg_laws(SpringLaw.from_user(2.0, 50.0, compression_only=False), wm)
    cond = run_condition(
        "exo_load", wm, tr.time_s, tr.q, tr.v, tr.a, tr.loads, spring, source="t",
        stroke_check=False,
    )  # fmt: skip
    return wm, cond


@pytest.fixture(scope="module", params=["2d", "3d"])
def case(request):  # type: ignore[no-untyped-def]
    wm, cond = _case(request.param)
    return wm, cond, {s: wearer_link_loads(wm, cond.motion, cond.moments, s) for s in wm.legs}


def test_end_values_equal_the_pin_reactions(case) -> None:  # type: ignore[no-untyped-def]
    wm, cond, loads = case
    lam = cond.moments.pin_forces
    for col, side in enumerate(wm.legs):
        ld = loads[side]
        knee, cs = lam[:, 4 * col : 4 * col + 2], lam[:, 4 * col + 2 : 4 * col + 4]
        for k in LINK_NAMES:
            assert max(ld[k].end_mismatch()) <= 1e-9, (side, k)
        # l5 at A3 carries λ_knee: N(L)·e + V(L)·n = λ
        n5, v5, _ = ld["l5"].internal(np.array([ld["l5"].length_m]))
        f5 = n5[:, :1] * ld["l5"].axis + v5[:, :1] * ld["l5"].normal
        assert np.max(np.abs(f5 - knee)) <= 1e-9
        # the rod at A5 carries λ_cs: the part [0, s] at s = 0 gets −λ from the rest
        nr, vr, _ = ld["cs_rod"].internal(np.array([0.0]))
        fr = nr[:, :1] * ld["cs_rod"].axis + vr[:, :1] * ld["cs_rod"].normal
        assert np.max(np.abs(fr + cs)) <= 1e-9
        # the slide's axial force is the spring's
        f_spring = ld["cs_rod"].point_force_N[:, 2] @ np.eye(2)
        e_c = ld["cs_cylinder"].axis
        spring = np.sum(f_spring * e_c, axis=1)
        assert np.max(np.abs(spring - cond.moments.spring_force_N[side])) <= 1e-9
        assert np.max(np.abs(spring)) > 10.0


def _frame_route(wm, cond, side: str):  # type: ignore[no-untyped-def]
    """Per link: ``m·(a_G − g)`` and ``dH_G/dt`` about the plane's normal, from Pinocchio's
    frame accelerations of the combined model (frames added at the centres of mass)."""
    model = pin.Model(wm.model)
    fids = {}
    for k, name in _BODY.items():
        j = model.getJointId(f"{side}_{name}")
        placement = pin.SE3(np.eye(3), model.inertias[j].lever)
        fids[k] = model.addFrame(pin.Frame(f"G_{k}", j, placement, pin.FrameType.OP_FRAME))
    data = model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    g = np.asarray(model.gravity.linear)
    out = {k: ([], []) for k in _BODY}
    for q, v, a in zip(cond.motion.q, cond.motion.v, cond.motion.a, strict=True):
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        Rb = data.oMf[wm.base_frame].rotation
        for k, f in fids.items():
            j = model.frames[f].parentJoint
            inertia = model.inertias[j]
            R = data.oMf[f].rotation
            i_g = R @ inertia.inertia @ R.T
            acc = pin.getFrameClassicalAcceleration(model, data, f, lwa).linear
            w = pin.getFrameVelocity(model, data, f, lwa).angular
            al = pin.getFrameAcceleration(model, data, f, lwa).angular
            force = inertia.mass * (acc - g)
            hdot = i_g @ al + np.cross(w, i_g @ w)
            out[k][0].append((Rb.T @ force)[:2])
            out[k][1].append(hdot @ Rb[:, 2])
    return {k: (np.array(f), np.array(m)) for k, (f, m) in out.items()}


def _point_wrench(ld: LinkLoads):  # type: ignore[no-untyped-def]
    arms = (ld.point_station_m - ld.length_m / 2)[..., None] * ld.axis[:, None, :]
    moment = arms[..., 0] * ld.point_force_N[..., 1] - arms[..., 1] * ld.point_force_N[..., 0]
    return ld.point_force_N.sum(axis=1), moment.sum(axis=1)


def test_loads_integrate_to_newton_euler_of_pinocchio(case) -> None:  # type: ignore[no-untyped-def]
    wm, cond, loads = case
    for side in wm.legs:
        route = _frame_route(wm, cond, side)
        for k in LINK_NAMES:
            ld = loads[side][k]
            force_pin, hdot_pin = route[k]
            force_q, moment_q = ld.distributed_resultant()
            assert np.max(np.abs(force_q - force_pin)) <= 1e-9, (side, k)
            assert np.max(np.abs(moment_q - hdot_pin)) <= 1e-9, (side, k)
            # the point loads drive it: Σ F = m·(a_G − g), Σ (P − G) × F = dH_G/dt
            f_pts, m_pts = _point_wrench(ld)
            assert np.max(np.abs(f_pts - force_pin)) <= 1e-9, (side, k)
            assert np.max(np.abs(m_pts - hdot_pin)) <= 1e-9, (side, k)
            assert np.max(np.abs(force_pin)) > 1.0  # the check is not empty


def test_the_3d_trunk_gives_gyroscopic_terms() -> None:
    """On the 3-D model the trunk turns out of the device plane: the rate of angular momentum
    differs from ``I·α_z`` (what a planar rod would have), so the moment check above bites."""
    wm, cond = _case("3d")
    side = next(iter(wm.legs))
    ld = wearer_link_loads(wm, cond.motion, cond.moments, side)["l4"]
    hdot = _frame_route(wm, cond, side)["l4"][1]
    planar = ld.inertia_com_kg_m2 * ld.angular_acc_rad_s2
    assert np.max(np.abs(hdot - planar)) > 1e-6


def test_massless_rear_chain_is_pin_force_statics() -> None:
    wm, cond = _case("2d", massless_rear=True)
    lam = cond.moments.pin_forces
    for col, side in enumerate(wm.legs):
        ld = wearer_link_loads(wm, cond.motion, cond.moments, side)
        knee, cs = lam[:, 4 * col : 4 * col + 2], lam[:, 4 * col + 2 : 4 * col + 4]
        F = cond.moments.spring_force_N[side]
        e4, e5, ec = ld["l4"].axis, ld["l5"].axis, ld["cs_cylinder"].axis
        # two-force members: each pin force lies along its member
        assert np.max(np.abs(np.sum(knee * rot90(e5), axis=1))) <= 1e-9
        assert np.max(np.abs(np.sum((knee + cs) * rot90(e4), axis=1))) <= 1e-9
        assert np.max(np.abs(np.sum(cs * rot90(ec), axis=1))) <= 1e-9
        expected = {
            "l4": np.sum((knee + cs) * e4, axis=1),
            "l5": np.sum(knee * e5, axis=1),
            "cs_cylinder": np.zeros_like(F),
            "cs_rod": -F,
        }
        for k in LINK_NAMES:
            s = ld[k].stations(21)
            nn, vv, mm = ld[k].internal(s)
            assert np.max(np.abs(nn - expected[k][:, None])) <= 1e-9, (side, k)
            assert np.max(np.abs(vv)) <= 1e-9, (side, k)
            assert np.max(np.abs(mm)) <= 1e-9, (side, k)
        assert np.max(np.abs(expected["l5"])) > 10.0


def test_summary_and_modes() -> None:
    wm, cond = _case("2d")
    section = TubeSection()
    st = run_wearer_links(wm, cond.motion, cond.moments, section, "r", stride_period_s=1.1)
    l4 = st.links["l4"]
    fl = l4.flexible
    assert fl is not None and fl.frequencies_hz is not None and fl.frequencies_fe_hz is not None
    mu = st.loads["l4"].mass_kg / st.loads["l4"].length_m
    f1 = np.pi**2 * np.sqrt(section.EI_Nm2 / (mu * st.loads["l4"].length_m ** 4)) / (2 * np.pi)
    assert fl.frequencies_hz[0] == pytest.approx(f1, rel=1e-12)
    assert fl.frequencies_fe_hz[0] == pytest.approx(f1, rel=1e-6)
    assert fl.first_mode_over_fundamental == pytest.approx(f1 * 1.1, rel=1e-12)
    peak = max(abs(v) for v in st.stress_Pa["l4"].ravel())
    assert l4.strength.safety_factor_yield == pytest.approx(section.yield_Pa / peak, rel=1e-12)
    assert st.stride_period_s == 1.1 and st.stride_from_heel_strikes
    for link in st.links.values():  # every link's record is plain JSON
        assert json.loads(json.dumps(link.record())) == link.record()
    with pytest.raises(ExoPinError, match=r"no device leg on side 'x'; the model has \['l', 'r'\]"):
        wearer_link_loads(wm, cond.motion, cond.moments, "x")
    with pytest.raises(ExoPinError, match="at least 21, got 5"):
        run_wearer_links(wm, cond.motion, cond.moments, section, "r", n_stations=5)


def test_cli_writes_each_leg(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from exo_pin.cli import main
    from exo_pin.mechanism.params import DEFAULT_PARAMS_PATH

    _trial("2d")
    params = tmp_path / "p.toml"
    text = DEFAULT_PARAMS_PATH.read_text()
    params.write_text("\n".join(
        "a5_mm = 40.0" if line.startswith("a5_mm") else line for line in text.splitlines()
    ))  # fmt: skip
    out = tmp_path / "out"
    argv = ["links", "--wearer", str(SETUPS["2d"]), "--params", str(params), "--load-kg", "20"]
    assert main([*argv, "--side", "r", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["r"]
    rows = np.genfromtxt(out / "r" / "links.csv", delimiter=",", names=True, dtype=None)
    assert rows.dtype.names == ("time_s", "link", "station_m", "N_N", "V_N", "M_Nm", "stress_Pa")
    summary = json.loads((out / "r" / "links.json").read_text())
    l4 = (
        rows[rows["link"] == b"l4"]
        if rows["link"].dtype.kind == "S"
        else rows[rows["link"] == "l4"]
    )
    assert summary["links"]["l4"]["peak_stress_Pa"]["value"] == pytest.approx(
        l4["stress_Pa"][np.argmax(np.abs(l4["stress_Pa"]))], rel=1e-12
    )
    assert summary["wearer"]["load_kg"] == 20.0
    assert all((out / "r" / f).exists() for f in ("links_envelope_l4.png", "links_deflection.png"))
    assert main([*argv, "--gait", "x.csv", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "links --wearer SETUP.xml ignores --gait (the motion comes from the ID setup)" in err
    assert main(["links", "--load-kg", "5", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "links on a gait ignores --load-kg (used only with --wearer SETUP.xml)" in err
