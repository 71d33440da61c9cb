"""The OpenSim model reader against OpenSim 4.6 itself (poses, mass matrix, inverse dynamics).

OpenSim (the ``opensim`` wheel, a test-only dependency) is the reference: every check compares
exo-pin's Pinocchio model with OpenSim's own computation of the same quantity on the same model.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.errors import ExoPinError, OsimModelError
from exo_pin.human import osim_functions as F
from exo_pin.human.osim import HumanModel, PointLoad, load_osim

from .conftest import SHARED

osim = pytest.importorskip("opensim", reason="the opensim wheel (dev extra) is not installed")
osim.Logger.setLevelString("error")

OPENSIM = SHARED / "data" / "opensim"
GAIT10 = OPENSIM / "Gait10dof18musc" / "subject01.osim"
GAIT2354 = OPENSIM / "Gait2354_Simbody" / "subject01_simbody.osim"


def shared_model(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"shared OpenSim model not found at {path} (../shared beside the project)")
    return path


def _vec(v: object) -> np.ndarray:
    return np.array([v.get(k) for k in range(3)])


class Reference:
    """An OpenSim model and state next to exo-pin's HumanModel of the same file."""

    def __init__(self, path: Path) -> None:
        self.hm: HumanModel = load_osim(path)
        self.model = osim.Model(str(path))
        self.state = self.model.initSystem()
        for muscle in self.model.getMuscles():  # as the ID tool with forces_to_exclude=Muscles
            muscle.setAppliesForce(self.state, False)
        self.cs = self.model.getCoordinateSet()
        self.coords = [self.cs.get(c.name) for c in self.hm.coordinates]
        self.uindex = self._mobility_index()
        self.solver = osim.InverseDynamicsSolver(self.model)

    def _mobility_index(self) -> list[int]:
        """For each exo-pin coordinate, its index in OpenSim's u (the ID tool's order)."""
        out = []
        for c in self.coords:
            for other in self.coords:
                other.setSpeedValue(self.state, 0.0)
            c.setSpeedValue(self.state, 1.0)
            u = self.state.getU()
            out.append([u.get(i) for i in range(u.size())].index(1.0))
        return out

    def set(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        for i, c in enumerate(self.coords):
            c.setValue(self.state, float(q[i]), False)
            c.setSpeedValue(self.state, 0.0 if v is None else float(v[i]))
        self.model.realizeVelocity(self.state)

    def random_q(self, rng: np.random.Generator) -> np.ndarray:
        lo = np.array([max(c.range[0], -np.pi) for c in self.hm.coordinates])
        hi = np.array([min(c.range[1], np.pi) for c in self.hm.coordinates])
        return rng.uniform(lo, hi)

    def mass_matrix(self) -> np.ndarray:
        M = osim.Matrix()
        self.model.getMatterSubsystem().calcM(self.state, M)
        full = np.array([[M.get(i, j) for j in range(M.ncol())] for i in range(M.nrow())])
        return full[np.ix_(self.uindex, self.uindex)]

    def inverse_dynamics(
        self, a: np.ndarray, loads: tuple[PointLoad, ...] | None = None
    ) -> np.ndarray:
        """OpenSim's generalized forces; with ``loads`` (maybe empty) via applied body forces."""
        n = len(a)
        udot = osim.Vector(n, 0.0)
        for i in range(n):
            udot.set(self.uindex[i], float(a[i]))
        if loads is None:
            tau = self.solver.solve(self.state, udot)
        else:
            # The overload with applied forces replaces the model's forces: gravity goes in too.
            bodies = self.model.getBodySet()
            zero = osim.SpatialVec(osim.Vec3(0.0), osim.Vec3(0.0))
            applied = osim.VectorOfSpatialVec(bodies.getSize() + 1, zero)
            g = np.array([self.model.getGravity().get(k) for k in range(3)])
            wrench: dict[str, np.ndarray] = {}
            for body in bodies:
                o = _vec(body.getPositionInGround(self.state))
                com = _vec(body.findStationLocationInGround(self.state, body.getMassCenter()))
                mg = body.getMass() * g
                wrench[body.getName()] = np.concatenate([np.cross(com - o, mg), mg])
            for ld in loads:
                o = _vec(bodies.get(ld.body).getPositionInGround(self.state))
                moment = ld.torque + np.cross(ld.point - o, ld.force)
                wrench[ld.body] = wrench[ld.body] + np.concatenate([moment, ld.force])
            for name, w in wrench.items():
                applied.set(
                    bodies.get(name).getMobilizedBodyIndex(),
                    osim.SpatialVec(osim.Vec3(*w[:3]), osim.Vec3(*w[3:])),
                )
            tau = self.solver.solve(self.state, udot, osim.Vector(n, 0.0), applied)
        return np.array([tau.get(self.uindex[i]) for i in range(n)])


@pytest.fixture(scope="module", params=[GAIT10, GAIT2354], ids=["Gait10dof18musc", "Gait2354"])
def ref(request: pytest.FixtureRequest) -> Reference:
    return Reference(shared_model(request.param))


def test_coordinates_are_in_opensims_multibody_tree_order(ref: Reference) -> None:
    # OpenSim's ID output columns follow the mobilities u (InverseDynamicsTool.cpp).
    assert ref.uindex == list(range(ref.hm.n))
    kinds = {1: "rotational", 2: "translational", 3: "coupled"}
    for c, oc in zip(ref.hm.coordinates, ref.coords, strict=True):
        assert c.motion_type == kinds[oc.getMotionType()], c.name
        assert c.default_value == pytest.approx(oc.getDefaultValue(), abs=0)
        assert c.locked == oc.getDefaultLocked()
        assert c.range == (oc.getRangeMin(), oc.getRangeMax())
        assert c.joint == oc.getJoint().getName()
    assert ref.hm.total_mass == pytest.approx(ref.model.getTotalMass(ref.state), rel=1e-14)


def test_body_poses_equal_opensims(ref: Reference, rng: np.random.Generator) -> None:
    worst_p = worst_r = 0.0
    bodies = list(ref.model.getBodySet())
    for _ in range(100):
        q = ref.random_q(rng)
        ref.set(q)
        poses = ref.hm.body_placements(q)
        for body in bodies:
            X = body.getTransformInGround(ref.state)
            p = np.array([X.p().get(i) for i in range(3)])
            R = np.array([[X.R().get(i, j) for j in range(3)] for i in range(3)])
            worst_p = max(worst_p, np.abs(p - poses[body.getName()].translation).max())
            worst_r = max(worst_r, np.abs(R - poses[body.getName()].rotation).max())
    assert worst_p <= 1e-9
    assert worst_r <= 1e-9
    assert set(poses) == {b.getName() for b in bodies} | {"ground"}
    # the trajectory form gives the same poses frame by frame
    Q = np.array([ref.random_q(rng) for _ in range(5)])
    traj = ref.hm.body_poses(Q, ["calcn_r", "torso"])
    for t, q in enumerate(Q):
        for b, (R, p) in traj.items():
            X = ref.hm.body_placements(q)[b]
            assert np.abs(R[t] - X.rotation).max() < 1e-15
            assert np.abs(p[t] - X.translation).max() < 1e-15


def test_mass_matrix_equals_opensims(ref: Reference, rng: np.random.Generator) -> None:
    worst = 0.0
    for _ in range(100):
        q = ref.random_q(rng)
        ref.set(q)
        Mo = ref.mass_matrix()
        worst = max(worst, np.abs(ref.hm.mass_matrix(q) - Mo).max() / np.abs(Mo).max())
    assert worst <= 1e-9


def test_generalized_forces_equal_opensims_inverse_dynamics_solver(
    ref: Reference, rng: np.random.Generator
) -> None:
    ours, theirs = [], []
    for _ in range(40):
        q, v, a = ref.random_q(rng), rng.normal(0, 2, ref.hm.n), rng.normal(0, 10, ref.hm.n)
        ref.set(q, v)
        theirs.append(ref.inverse_dynamics(a))
        ours.append(ref.hm.inverse_dynamics(q, v, a))
    ours_a, theirs_a = np.array(ours), np.array(theirs)
    peak = np.abs(theirs_a).max(axis=0)
    assert np.all(np.abs(ours_a - theirs_a).max(axis=0) <= 1e-6 * peak)


def test_generalized_forces_with_foot_loads_equal_opensims(
    ref: Reference, rng: np.random.Generator
) -> None:
    Q, V, A, L, theirs = [], [], [], [], []
    for _ in range(30):
        q, v, a = ref.random_q(rng), rng.normal(0, 2, ref.hm.n), rng.normal(0, 10, ref.hm.n)
        ref.set(q, v)
        loads = tuple(
            PointLoad(body, rng.normal(0, 300, 3), rng.normal(0, 0.5, 3), rng.normal(0, 5, 3))
            for body in ("calcn_r", "calcn_l")
        )
        theirs.append(ref.inverse_dynamics(a, loads))
        Q.append(q), V.append(v), A.append(a), L.append(loads)
    ours = ref.hm.inverse_dynamics_trajectory(np.array(Q), np.array(V), np.array(A), L)
    theirs_a = np.array(theirs)
    peak = np.abs(theirs_a).max(axis=0)
    assert np.all(np.abs(ours - theirs_a).max(axis=0) <= 1e-6 * peak)
    # OpenSim's applied-force route without loads equals its own solve (gravity replicated right)
    q, a = np.array(Q[0]), np.array(A[0])
    ref.set(q, np.array(V[0]))
    assert np.abs(ref.inverse_dynamics(a, ()) - ref.inverse_dynamics(a)).max() < 1e-9
    # the loads matter: without them the answer is far off
    free = ref.hm.inverse_dynamics_trajectory(np.array(Q), np.array(V), np.array(A))
    assert np.abs(free - theirs_a).max() > 10.0


def test_coupling_map_derivatives_equal_finite_differences(
    ref: Reference, rng: np.random.Generator
) -> None:
    hm, h = ref.hm, 1e-6
    for _ in range(10):
        q, v = ref.random_q(rng), rng.normal(size=hm.n)
        qp, vp, ap, J = hm.pin_state(q, v, np.zeros(hm.n))
        J_fd = np.column_stack(
            [
                (hm.pin_state(q + h * e)[0] - hm.pin_state(q - h * e)[0]) / (2 * h)
                for e in np.eye(hm.n)
            ]
        )
        assert np.abs(J - J_fd).max() < 1e-7
        assert np.allclose(vp, J @ v, rtol=0, atol=1e-15)
        # J̇ v is the a_pin at zero coordinate acceleration: d/dt (J v) along q + t v
        jdot_v = (hm.pin_state(q + h * v, v)[1] - hm.pin_state(q - h * v, v)[1]) / (2 * h)
        assert np.abs(ap - jdot_v).max() < 1e-6 * max(1.0, np.abs(jdot_v).max())


def test_knee_translates_along_its_splines() -> None:
    hm = load_osim(shared_model(GAIT10))
    names = [hm.model.names[i] for i in range(1, hm.model.njoints)]
    # the constant axes are folded away; the knee keeps its two spline translations
    assert "knee_r/translation1" in names and "knee_r/translation2" in names
    assert "knee_r/rotation2" not in names and "ground_pelvis/translation3" not in names
    assert hm.model.nv == 14 and hm.n == 10
    assert hm.coordinates[hm.index("knee_angle_r")].motion_type == "rotational"
    assert any("18 Millard2012EquilibriumMuscle" in s for s in hm.ignored)
    assert any("39 markers" in s for s in hm.ignored)


def test_pin_state_into_a_model_with_extra_joints() -> None:
    hm = load_osim(shared_model(GAIT10))
    ext = pin.Model(hm.model)
    foot = ext.frames[ext.getFrameId("calcn_r")]
    extra = ext.addJoint(foot.parentJoint, pin.JointModelRY(), foot.placement, "exo/extra")
    ext.appendBodyToJoint(extra, pin.Inertia.Zero(), pin.SE3.Identity())
    rng = np.random.default_rng(3)
    q, v, a = rng.normal(0, 0.3, hm.n), rng.normal(size=hm.n), rng.normal(size=hm.n)
    qx, vx, ax, Jx = hm.pin_state_into(ext, q, v, a)
    iv = ext.joints[extra].idx_v
    assert vx[iv] == 0 and ax[iv] == 0 and np.all(Jx[iv] == 0)
    tau = Jx.T @ pin.rnea(ext, ext.createData(), qx, vx, ax)
    assert np.abs(tau - hm.inverse_dynamics(q, v, a)).max() < 1e-9


# -- the OpenSim Function types, against OpenSim's own evaluation -----------------------------


def _opensim_eval(fn: object, xs: np.ndarray) -> np.ndarray:
    d1, d2 = osim.StdVectorInt([0]), osim.StdVectorInt([0, 0])
    rows = []
    for x in xs:
        xv = osim.Vector(1, float(x))
        rows.append([fn.calcValue(xv), fn.calcDerivative(d1, xv), fn.calcDerivative(d2, xv)])
    return np.array(rows)


def _osim_vector(values: list[float]) -> object:
    v = osim.Vector(len(values), 0.0)
    for i, x in enumerate(values):
        v.set(i, x)
    return v


def _ours(fn: F.OsimFunction, xs: np.ndarray) -> np.ndarray:
    return np.column_stack([fn.value(xs), fn.d1(xs), fn.d2(xs)])


KNOTS_X = (-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344)
KNOTS_Y = (-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227)


@pytest.mark.parametrize("n", [2, 3, 4, 8])
def test_simm_spline_equals_opensims(n: int) -> None:
    x, y = KNOTS_X[:n], KNOTS_Y[:n]
    ref = osim.SimmSpline()
    for xi, yi in zip(x, y, strict=True):
        ref.addPoint(xi, yi)
    xs = np.concatenate([np.linspace(x[0] - 0.5, x[-1] + 0.5, 301), x])  # knots and beyond
    expected = _opensim_eval(ref, xs)
    got = _ours(F.SimmSpline(x, y), xs)
    assert np.all(
        np.abs(got - expected).max(axis=0) <= 1e-12 * np.abs(expected).max(axis=0) + 1e-14
    )


def test_piecewise_linear_polynomial_multiplier_equal_opensims() -> None:
    xs = np.linspace(-3, 3, 257)
    pl = osim.PiecewiseLinearFunction()
    for xi, yi in zip(KNOTS_X, KNOTS_Y, strict=True):
        pl.addPoint(xi, yi)
    inner = pl.clone()
    inner.thisown = False  # the MultiplierFunction owns (and frees) its inner function
    cases = [
        (pl, F.PiecewiseLinear(KNOTS_X, KNOTS_Y)),
        (
            osim.PolynomialFunction(_osim_vector([0.3, -1.2, 0.5, 2.0])),
            F.Polynomial((0.3, -1.2, 0.5, 2.0)),
        ),
        (osim.LinearFunction(-0.7, 0.25), F.Polynomial((-0.7, 0.25))),
        (osim.Constant(0.02), F.Constant(0.02)),
        (
            osim.MultiplierFunction(inner, 1.14724),
            F.Multiplier(F.PiecewiseLinear(KNOTS_X, KNOTS_Y), 1.14724),
        ),
    ]
    for theirs, ours in cases:
        expected = _opensim_eval(theirs, xs)
        assert np.abs(_ours(ours, xs) - expected).max() <= 1e-12 * max(1, np.abs(expected).max())


# -- every supported joint and function type in one small model --------------------------------

SMALL = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000">
<Model name="small">
<gravity>0.3 -9.81 0.2</gravity>
<BodySet><objects>
{bodies}
</objects></BodySet>
<JointSet><objects>
{joints}
</objects></JointSet>
<ConstraintSet><objects>
<CoordinateCouplerConstraint name="couple">
  <isEnforced>true</isEnforced>
  <coupled_coordinates_function><LinearFunction><coefficients>0.5 0.1</coefficients>
  </LinearFunction></coupled_coordinates_function>
  <independent_coordinate_names>pin_q</independent_coordinate_names>
  <dependent_coordinate_name>slide_q</dependent_coordinate_name>
  <scale_factor>1</scale_factor>
</CoordinateCouplerConstraint>
</objects></ConstraintSet>
</Model>
</OpenSimDocument>
"""


def _body(name: str, k: int) -> str:
    m, c = 1.0 + k, (0.05 * k, -0.1, 0.02 * k)
    inertia = (0.1 + 0.01 * k, 0.12, 0.09 + 0.02 * k, 0.003 * k, -0.002, 0.001 * k)
    return (
        f'<Body name="{name}"><mass>{m}</mass><mass_center>{" ".join(map(str, c))}'
        f'</mass_center><inertia>{" ".join(map(str, inertia))}</inertia></Body>'
    )


def _frame(name: str, parent: str, t: str, o: str) -> str:
    return (
        f'<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent>'
        f"<translation>{t}</translation><orientation>{o}</orientation>"
        "</PhysicalOffsetFrame>"
    )


def _joint(
    kind: str, name: str, parent: str, child: str, coords: list[str], extra: str = ""
) -> str:
    cs = "".join(
        f'<Coordinate name="{c}"><range>-2 2</range><default_value>0.1</default_value></Coordinate>'
        for c in coords
    )
    frames = _frame(f"{name}_p", parent, "0.1 -0.2 0.05", "0.2 -0.1 0.3") + _frame(
        f"{name}_c", f"/bodyset/{child}", "-0.03 0.15 0.01", "-0.1 0.25 0.05"
    )
    return (
        f'<{kind} name="{name}"><socket_parent_frame>{name}_p</socket_parent_frame>'
        f"<socket_child_frame>{name}_c</socket_child_frame><coordinates>{cs}</coordinates>"
        f"<frames>{frames}</frames>{extra}</{kind}>"
    )


def _axis(name: str, coord: str, axis: str, fn: str) -> str:
    return (
        f'<TransformAxis name="{name}"><coordinates>{coord}</coordinates><axis>{axis}</axis>'
        f"{fn}</TransformAxis>"
    )


SPATIAL = "<SpatialTransform>{}</SpatialTransform>".format(
    _axis(
        "rotation1",
        "cj_a",
        "0 0 1",
        '<LinearFunction name="function"><coefficients>1 0' "</coefficients></LinearFunction>",
    )
    + _axis(
        "rotation2",
        "cj_a",
        "1 0.3 0",
        '<MultiplierFunction name="function"><function>'
        "<NaturalCubicSpline><x>-2 -1 0 1 2</x><y>0.1 -0.2 0.05 0.3 0.0</y>"
        "</NaturalCubicSpline></function><scale>1.3</scale></MultiplierFunction>",
    )
    + _axis(
        "rotation3",
        "cj_b",
        "0.2 1 0.1",
        '<PolynomialFunction name="function">'
        "<coefficients>0.1 -0.3 0.8 0.05</coefficients></PolynomialFunction>",
    )
    + _axis(
        "translation1",
        "cj_b",
        "1 0 0",
        '<PiecewiseLinearFunction name="function">'
        "<x>-2 -0.5 0.5 2</x><y>0 0.02 -0.01 0.03</y></PiecewiseLinearFunction>",
    )
    + _axis(
        "translation2", "", "0 1 0.2", '<Constant name="function"><value>0.04</value>' "</Constant>"
    )
    + _axis(
        "translation3",
        "cj_a",
        "0 0 1",
        '<SimmSpline name="function"><x>-2 0 2</x>' "<y>0.01 0.03 -0.02</y></SimmSpline>",
    )
)


def small_model_text() -> str:
    names = ["b_free", "b_ball", "b_univ", "b_slide", "b_pin", "b_custom", "b_weld"]
    bodies = "\n".join(_body(n, k) for k, n in enumerate(names))
    joints = "\n".join(
        [
            _joint(
                "FreeJoint",
                "free",
                "/ground",
                "b_free",
                ["fr_x", "fr_y", "fr_z", "fr_tx", "fr_ty", "fr_tz"],
            ),
            _joint("BallJoint", "ball", "/bodyset/b_free", "b_ball", ["ba_x", "ba_y", "ba_z"]),
            _joint("UniversalJoint", "univ", "/bodyset/b_ball", "b_univ", ["un_x", "un_y"]),
            _joint("SliderJoint", "slide", "/bodyset/b_free", "b_slide", ["slide_q"]),
            _joint("PinJoint", "pin", "/bodyset/b_slide", "b_pin", ["pin_q"]),
            _joint(
                "CustomJoint", "custom", "/bodyset/b_univ", "b_custom", ["cj_a", "cj_b"], SPATIAL
            ),
            _joint("WeldJoint", "weld", "/bodyset/b_custom", "b_weld", []),
        ]
    )
    return SMALL.format(bodies=bodies, joints=joints)


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    path = tmp_path_factory.mktemp("small") / "small.osim"
    path.write_text(small_model_text())
    return Reference(path)


def test_small_model_with_every_joint_and_function_type_equals_opensim(
    small: Reference, rng: np.random.Generator
) -> None:
    hm = small.hm
    assert [c.name for c in hm.coordinates][:6] == [
        "fr_x",
        "fr_y",
        "fr_z",
        "fr_tx",
        "fr_ty",
        "fr_tz",
    ]
    assert small.uindex == list(range(hm.n))
    (coupler,) = hm.couplers
    assert (coupler.dependent, coupler.independent) == ("slide_q", "pin_q")
    assert coupler.value(np.array([0.4])) == pytest.approx(0.5 * 0.4 + 0.1, abs=1e-15)
    worst = np.zeros(4)
    ours, theirs = [], []
    for _ in range(40):
        q, v, a = small.random_q(rng), rng.normal(size=hm.n), rng.normal(size=hm.n)
        small.set(q, v)
        poses = hm.body_placements(q)
        for body in small.model.getBodySet():
            X = body.getTransformInGround(small.state)
            p = np.array([X.p().get(i) for i in range(3)])
            R = np.array([[X.R().get(i, j) for j in range(3)] for i in range(3)])
            worst[0] = max(worst[0], np.abs(p - poses[body.getName()].translation).max())
            worst[1] = max(worst[1], np.abs(R - poses[body.getName()].rotation).max())
        Mo = small.mass_matrix()
        worst[2] = max(worst[2], np.abs(hm.mass_matrix(q) - Mo).max() / np.abs(Mo).max())
        theirs.append(small.inverse_dynamics(a))
        ours.append(hm.inverse_dynamics(q, v, a))
    assert worst[0] <= 1e-9 and worst[1] <= 1e-9 and worst[2] <= 1e-9
    ours_a, theirs_a = np.array(ours), np.array(theirs)
    peak = np.abs(theirs_a).max(axis=0)
    assert np.all(np.abs(ours_a - theirs_a).max(axis=0) <= 1e-6 * peak)


# -- errors ------------------------------------------------------------------------------------


def _edited(tmp_path: Path, pattern: str, replacement: str, count: int = 1) -> Path:
    text = shared_model(GAIT10).read_text()
    new, n = re.subn(pattern, replacement, text, count=count)
    assert n >= 1, pattern
    out = tmp_path / "edited.osim"
    out.write_text(new)
    return out


def test_error_opensim3_file(tmp_path: Path) -> None:
    path = _edited(tmp_path, r'Version="40000"', 'Version="30000"')
    with pytest.raises(
        OsimModelError, match=r"version 30000.*OpenSim 3.*Convert it with OpenSim 4"
    ):
        load_osim(path)


def test_error_unknown_joint_type(tmp_path: Path) -> None:
    path = _edited(
        tmp_path,
        r'(?s)<PinJoint name="hip_r">(.*?)</PinJoint>',
        r'<GimbalJoint name="hip_r">\1</GimbalJoint>',
    )
    with pytest.raises(
        OsimModelError,
        match=r"edited.osim: joint type GimbalJoint \(hip_r\): "
        r"unknown joint type 'GimbalJoint'; supported: PinJoint, SliderJoint",
    ):
        load_osim(path)


def test_error_unknown_function_type(tmp_path: Path) -> None:
    path = _edited(tmp_path, r"<SimmSpline>", "<StepFunction>")
    path.write_text(path.read_text().replace("</SimmSpline>", "</StepFunction>", 1))
    with pytest.raises(
        OsimModelError,
        match=r"CustomJoint knee_r TransformAxis translation1.*"
        r"unknown function type 'StepFunction'",
    ):
        load_osim(path)


def test_error_force_that_changes_the_dynamics(tmp_path: Path) -> None:
    force = (
        '<CoordinateLimitForce name="knee_limit"><coordinate>knee_angle_r</coordinate>'
        "</CoordinateLimitForce>"
    )
    path = _edited(tmp_path, r'(<ForceSet name="forceset">\s*<objects>)', r"\1" + force)
    with pytest.raises(
        OsimModelError,
        match=r"ForceSet: CoordinateLimitForce knee_limit: this "
        r"force would act in inverse dynamics.*Exclude it",
    ):
        load_osim(path)
    hm = load_osim(path, exclude=("Muscles", "knee_limit"))  # excluded as the ID tool would
    assert any("CoordinateLimitForce" in s for s in hm.ignored)
    with pytest.raises(OsimModelError, match=r"Millard2012EquilibriumMuscle"):
        load_osim(path, exclude=("knee_limit",))  # muscles act unless excluded


def test_error_missing_body(tmp_path: Path) -> None:
    path = _edited(
        tmp_path,
        r"<socket_parent>/bodyset/femur_r</socket_parent>",
        "<socket_parent>/bodyset/femur_x</socket_parent>",
    )
    with pytest.raises(
        OsimModelError, match=r"frame or body '/bodyset/femur_x': is referenced " "but not defined"
    ):
        load_osim(path)


def test_error_missing_and_non_xml_files(tmp_path: Path) -> None:
    with pytest.raises(OsimModelError, match=r"nothing.osim: file: does not exist"):
        load_osim(tmp_path / "nothing.osim")
    bad = tmp_path / "bad.osim"
    bad.write_text("pelvis_tilt 0.1 0.2\n")
    with pytest.raises(OsimModelError, match=r"bad.osim: file: is not valid XML"):
        load_osim(bad)
    assert issubclass(OsimModelError, ExoPinError)


def test_small_model_coordinates_match_opensims(small: Reference) -> None:
    kinds = {1: "rotational", 2: "translational", 3: "coupled"}
    for c, oc in zip(small.hm.coordinates, small.coords, strict=True):
        assert (c.name, c.motion_type, c.joint) == (
            oc.getName(),
            kinds[oc.getMotionType()],
            oc.getJoint().getName(),
        )
        assert c.range == (oc.getRangeMin(), oc.getRangeMax()) == (-2.0, 2.0)
        assert c.default_value == oc.getDefaultValue() == 0.1
    # cj_b drives rotation3 through a cubic and translation1 piecewise-linearly: coupled
    assert small.hm.coordinates[small.hm.index("cj_b")].motion_type == "coupled"


def _with_forces(tmp_path: Path, forces: str, groups: str = "") -> Path:
    text = small_model_text().replace(
        "<ConstraintSet>",
        f"<ForceSet><objects>{forces}</objects><groups>{groups}</groups></ForceSet><ConstraintSet>",
    )
    path = tmp_path / "forces.osim"
    path.write_text(text)
    return path


def test_forces_are_excluded_as_the_id_tool_excludes_them(tmp_path: Path) -> None:
    act = '<CoordinateActuator name="act"><coordinate>pin_q</coordinate></CoordinateActuator>'
    spring = '<PointToPointSpring name="spring"><stiffness>10</stiffness></PointToPointSpring>'
    off = '<PointToPointSpring name="off"><appliesForce>false</appliesForce></PointToPointSpring>'
    group = '<ObjectGroup name="springs"><members>spring</members></ObjectGroup>'
    path = _with_forces(tmp_path, act + spring + off, group)
    with pytest.raises(OsimModelError, match=r"ForceSet: CoordinateActuator act: this force"):
        load_osim(path)  # an actuator is not a muscle: "Muscles" keeps it
    with pytest.raises(OsimModelError, match=r"ForceSet: PointToPointSpring spring"):
        load_osim(path, exclude=("actuators",))  # keywords in any case, as OpenSim
    hm = load_osim(path, exclude=("ACTUATORS", "springs"))  # a ForceSet group name
    assert "1 CoordinateActuator (ForceSet, excluded)" in hm.ignored
    assert "2 PointToPointSpring (ForceSet, excluded)" in hm.ignored  # one disabled, one by group
    assert load_osim(path, exclude=("All",)).model.nv == hm.model.nv


def test_error_closed_loop_and_unconnected_body(tmp_path: Path) -> None:
    text = small_model_text()
    loop = _joint("PinJoint", "again", "/bodyset/b_pin", "b_ball", ["again_q"])
    path = tmp_path / "loop.osim"
    path.write_text(text.replace("</objects></JointSet>", loop + "</objects></JointSet>"))
    with pytest.raises(OsimModelError, match=r"PinJoint again: its child body 'b_ball' is already"):
        load_osim(path)
    lonely = tmp_path / "lonely.osim"
    lonely.write_text(
        text.replace("</objects></BodySet>", _body("b_lonely", 9) + "</objects></BodySet>")
    )
    with pytest.raises(OsimModelError, match=r"Body b_lonely: no joint connects it"):
        load_osim(lonely)


def test_error_bad_states_and_loads(small: Reference) -> None:
    hm = small.hm
    with pytest.raises(
        ExoPinError, match=rf"q must have {hm.n} columns .*small.osim.*shape \(3,\)"
    ):
        hm.inverse_dynamics(np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ExoPinError, match=r"q holds NaN"):
        hm.mass_matrix(np.full(hm.n, np.nan))
    z = np.zeros(hm.n)
    with pytest.raises(ExoPinError, match=r"load is applied to body 'calcn_r', which small.osim"):
        hm.inverse_dynamics(z, z, z, [PointLoad("calcn_r", np.ones(3), np.zeros(3))])
