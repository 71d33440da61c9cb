"""The CasADi mirror (:mod:`exo_pin.symbolic.mirror`) against Pinocchio, to 1e-10, at seeded states.

Models: fixed-base robots of ``example-robot-data`` (located through the installed
distribution; skipped with a reason where absent), a small inline tree with every supported
joint type, unaligned axes, armature and a non-declaration joint order, an inline planar
four-bar, the shared four-bar fixture (``tests/fixtures/fourbar.urdf``, when present) and the
project's leg.
"""

from __future__ import annotations

import importlib.metadata
import shutil
import sysconfig
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from exo_pin.errors import (
    ExoPinError,
    UnknownFrameError,
    UnsupportedConstraintError,
    UnsupportedJointError,
)
from exo_pin.symbolic import codegen
from exo_pin.symbolic.mirror import (
    CompilationFallbackWarning,
    SymbolicModel,
    batch,
    build_symbolic,
    compile_function,
    compiled,
    default_cache_dir,
)

TOL = 1e-10
N_STATES = 8

# ----------------------------------------------------------------------------- models

_ERD_SUBDIR = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


def _erd_robots_dir() -> Path | None:
    """``…/cmeel.prefix/share/example-robot-data/robots`` of the installed package, if any."""
    candidates = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        candidates.append(Path(str(dist.locate_file(_ERD_SUBDIR))))
    except importlib.metadata.PackageNotFoundError:
        pass
    candidates.append(Path(sysconfig.get_paths()["purelib"]) / _ERD_SUBDIR)
    candidates += [p / _ERD_SUBDIR for p in Path(pin.__file__).resolve().parents]
    return next((c for c in candidates if c.is_dir()), None)


ERD_ROBOTS = {
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",  # PY and PrismaticUnaligned fingers
    "baxter": "baxter_description/urdf/baxter.urdf",  # a 19-dof tree with prismatic grippers
}


def erd_model(name: str) -> pin.Model:
    """A robot of example-robot-data, or skip the test saying why."""
    robots = _erd_robots_dir()
    if robots is None:
        pytest.skip("example-robot-data is not installed (no cmeel.prefix/.../robots folder)")
    path = robots / ERD_ROBOTS[name]
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {ERD_ROBOTS[name]} here ({robots})")
    return pin.buildModelFromUrdf(str(path))


def _inertial(mass: float, xyz: str = "0.05 0.01 -0.02") -> str:
    return (
        f'<inertial><origin xyz="{xyz}" rpy="0.1 -0.2 0.3"/><mass value="{mass}"/>'
        '<inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.003" izz="0.025"/>'
        "</inertial>"
    )


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, rpy: str, axis: str) -> str:
    limit = '<limit lower="-3" upper="3" effort="10" velocity="10"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}</joint>'
    )


# Declared z… before a…: the parser's depth-first, alphabetical order differs from this one.
TREE_URDF = (
    '<robot name="tree"><link name="base"/>'
    f'<link name="l1">{_inertial(1.2)}</link>'
    f'<link name="l2">{_inertial(0.7)}</link>'
    f'<link name="l3">{_inertial(0.4)}</link>'
    f'<link name="l4">{_inertial(0.9)}</link>'
    f'<link name="l5">{_inertial(0.3)}</link>'
    + _joint(
        "j_unaligned_rev", "revolute", "base", "l1", "0.1 0 0.2", "0.3 0.1 -0.2", "0.3 0.5 0.8"
    )
    + _joint("z_px", "prismatic", "l1", "l2", "0 0.2 0", "0 0.4 0", "1 0 0")
    + _joint("z_ry", "revolute", "l2", "l3", "0.3 0 0", "0.2 0 0.1", "0 1 0")
    + _joint("a_unaligned_pri", "prismatic", "l1", "l4", "0 -0.1 0.3", "-0.5 0 0.2", "0.6 0 0.8")
    + _joint("a_rz", "revolute", "l4", "l5", "0 0 0.25", "0 0 0", "0 0 1")
    + "</robot>"
)


def tree_model() -> pin.Model:
    """Every supported joint type, unaligned axes, armature, a branch, a shuffled order."""
    model = pin.buildModelFromXML(TREE_URDF)
    model.armature = np.array([0.05, 0.2, 0.01, 0.3, 0.07])[: model.nv]
    return model


FOURBAR_LINKS = {"ground": 0.4, "crank": 0.1, "coupler": 0.4, "rocker": 0.3}  # [m]


def _fourbar_urdf() -> str:
    """A planar (x–z) crank–rocker; the coupler tip and rocker tip frames must coincide."""
    lg, lc, lk, lr = (FOURBAR_LINKS[k] for k in ("ground", "crank", "coupler", "rocker"))
    return (
        '<robot name="fourbar"><link name="base"/>'
        f'<link name="crank">{_inertial(0.2, f"{lc / 2} 0 0")}</link>'
        f'<link name="coupler">{_inertial(0.5, f"{lk / 2} 0 0")}</link>'
        f'<link name="rocker">{_inertial(0.4, f"{lr / 2} 0 0")}</link>'
        '<link name="coupler_tip"/><link name="rocker_tip"/>'
        + _joint("crank_joint", "revolute", "base", "crank", "0 0 0", "0 0 0", "0 1 0")
        + _joint("coupler_joint", "revolute", "crank", "coupler", f"{lc} 0 0", "0 0 0", "0 1 0")
        + _joint(
            "coupler_tip_fix", "fixed", "coupler", "coupler_tip", f"{lk} 0 0", "0 0 0", "1 0 0"
        )
        + _joint("rocker_joint", "revolute", "base", "rocker", f"{lg} 0 0", "0 0 0", "0 1 0")
        + _joint("rocker_tip_fix", "fixed", "rocker", "rocker_tip", f"{lr} 0 0", "0 0 0", "1 0 0")
        + "</robot>"
    )


def fourbar_model() -> tuple[pin.Model, list[pin.RigidConstraintModel]]:
    """The four-bar and its one loop as a ``RigidConstraintModel``."""
    model = pin.buildModelFromXML(_fourbar_urdf())
    fa = model.frames[model.getFrameId("coupler_tip")]
    fb = model.frames[model.getFrameId("rocker_tip")]
    loop = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_3D,
        model,
        fa.parentJoint,
        fa.placement,
        fb.parentJoint,
        fb.placement,
        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    )
    return model, [loop]


def leg() -> tuple[pin.Model, list[pin.RigidConstraintModel]]:
    """The project's leg, or skip when :func:`~exo_pin.mechanism.model.load_leg` is missing."""
    try:
        from exo_pin.mechanism.leg import load_leg
    except ImportError as exc:
        pytest.skip(f"exo_pin.mechanism.model.load_leg is not available: {exc}")
    mech = load_leg()
    return mech.model, list(mech.constraint_models)


FOURBAR_FIXTURE = Path(__file__).parent / "fixtures" / "fourbar.urdf"


def fixture_fourbar() -> tuple[pin.Model, list[pin.RigidConstraintModel]]:
    """The shared four-bar fixture through the project's loader, or skip if either is absent."""
    if not FOURBAR_FIXTURE.is_file():
        pytest.skip(f"{FOURBAR_FIXTURE} does not exist (the inline four-bar is tested instead)")
    try:
        from exo_pin.mechanism.model import load_mechanism
    except ImportError as exc:
        pytest.skip(f"exo_pin.mechanism.model.load_mechanism is not available: {exc}")
    mech = load_mechanism(FOURBAR_FIXTURE)
    return mech.model, list(mech.constraint_models)


MODELS: dict[str, Callable[[], pin.Model]] = {
    **{name: (lambda name=name: erd_model(name)) for name in ERD_ROBOTS},
    "tree": tree_model,
    "fourbar": lambda: fourbar_model()[0],
    "fourbar_fixture": lambda: fixture_fourbar()[0],
    "leg": lambda: leg()[0],
}

_SYMBOLIC_CACHE: dict[str, tuple[pin.Model, SymbolicModel]] = {}


def mirrored(name: str) -> tuple[pin.Model, SymbolicModel]:
    """The model and its mirror, built once per test session."""
    if name not in _SYMBOLIC_CACHE:
        model = MODELS[name]()
        _SYMBOLIC_CACHE[name] = (model, build_symbolic(model))
    return _SYMBOLIC_CACHE[name]


# ----------------------------------------------------------------------------- helpers


def random_states(
    model: pin.Model, seed: int, n: int = N_STATES
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Seeded (q, v, a): angles in [−π, π] [rad], slides in [−0.3, 0.3] [m], v and a ~ N(0, 1)."""
    rng = np.random.default_rng(seed)
    span = np.full(model.nq, np.pi)
    for jid in range(1, model.njoints):
        if model.joints[jid].shortname().startswith(("JointModelP", "JointModelPrismatic")):
            span[model.joints[jid].idx_q] = 0.3
    return [
        (rng.uniform(-span, span), rng.normal(size=model.nv), rng.normal(size=model.nv))
        for _ in range(n)
    ]


def arr(x: ca.DM) -> np.ndarray:
    """A CasADi result as a numpy array, column vectors flattened."""
    out = np.array(x, dtype=float)
    return out.ravel() if out.ndim == 2 and out.shape[1] == 1 else out


def assert_close(actual: np.ndarray, expected: np.ndarray, tol: float = TOL) -> None:
    err = float(np.max(np.abs(np.asarray(actual) - np.asarray(expected)), initial=0.0))
    assert err <= tol, f"max |difference| = {err:.3e} > {tol:.0e}"


def central_difference(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, eps: float = 1e-6):
    """∂fun/∂x by central differences (the one finite-difference checker of this file)."""
    cols = [(fun(x + eps * e) - fun(x - eps * e)) / (2 * eps) for e in np.eye(x.size)]
    return np.stack(cols, axis=-1)


def pin_point_classical_acceleration(
    model: pin.Model, data: pin.Data, joint: int, placement: pin.SE3
) -> np.ndarray:
    """World-axes classical acceleration of a point fixed to a joint (after forwardKinematics)."""
    vel = placement.actInv(data.v[joint])
    acc = placement.actInv(data.a[joint])
    return (data.oMi[joint] * placement).rotation @ (acc.linear + np.cross(vel.angular, vel.linear))


def random_constraints(model: pin.Model, seed: int, n: int = 3) -> list[pin.RigidConstraintModel]:
    """Loop constraints between random joints (the universe included) at random anchors."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        j1, j2 = rng.choice(model.njoints, size=2, replace=False)
        p1, p2 = (
            pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(scale=0.3, size=3)) for _ in range(2)
        )
        out.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D,
                model,
                int(j1),
                p1,
                int(j2),
                p2,
                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            )
        )
    return out


def pin_closure(
    model: pin.Model, constraints: list[pin.RigidConstraintModel], q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Stacked residual ᵒp₁ − ᵒp₂ and constraint Jacobian from Pinocchio.

    ``cm.calc`` must run before ``getConstraintJacobian`` (else the Jacobian is stale), and
    ``data.J`` must be filled by ``computeJointJacobians`` (after a bare ``forwardKinematics``
    the Jacobian comes out all zeros).
    """
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    res, jac = [], []
    for cm in constraints:
        cd = cm.createData()
        cm.calc(model, data, cd)
        res.append(cd.oMc1.translation - cd.oMc2.translation)
        jac.append(pin.getConstraintJacobian(model, data, cm, cd))
    return np.concatenate(res), np.vstack(jac)


ALL = list(MODELS)


# ----------------------------------------------------------------------------- dynamics


@pytest.mark.parametrize("name", ALL)
def test_rnea_mass_matrix_nle_gravity_match_pinocchio(name: str) -> None:
    model, sym = mirrored(name)
    data = model.createData()
    for q, v, a in random_states(model, seed=1):
        assert_close(arr(sym.rnea(q, v, a)), pin.rnea(model, data, q, v, a))
        upper = np.triu(pin.crba(model, data, q))
        assert_close(arr(sym.mass_matrix(q)), upper + np.triu(upper, 1).T)
        assert_close(arr(sym.nonlinear_effects(q, v)), pin.nonLinearEffects(model, data, q, v))
        assert_close(arr(sym.gravity(q)), pin.computeGeneralizedGravity(model, data, q))


@pytest.mark.parametrize("name", ALL)
def test_frame_placements_match_pinocchio(name: str) -> None:
    model, sym = mirrored(name)
    data = model.createData()
    funs = [sym.frame_placement(fid) for fid in range(model.nframes)]
    for q, _, _ in random_states(model, seed=2, n=4):
        pin.framesForwardKinematics(model, data, q)
        for fid, fun in enumerate(funs):
            position, rotation = fun(q)
            assert_close(arr(position), data.oMf[fid].translation)
            assert_close(arr(rotation), data.oMf[fid].rotation)


def test_mirror_identities_on_the_tree() -> None:
    """τ = M·a + h, and h(q, 0) = g: the recursions agree with each other."""
    model, sym = mirrored("tree")
    for q, v, a in random_states(model, seed=3):
        tau = arr(sym.rnea(q, v, a))
        assert_close(tau, arr(sym.mass_matrix(q)) @ a + arr(sym.nonlinear_effects(q, v)))
        assert_close(arr(sym.nonlinear_effects(q, np.zeros(model.nv))), arr(sym.gravity(q)))


def test_tree_covers_every_supported_joint_and_a_shuffled_order() -> None:
    model, sym = mirrored("tree")
    kinds = {j.shortname for j in sym.joints}
    assert {"JointModelPX", "JointModelRY", "JointModelRZ"} <= kinds
    assert {"JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= kinds
    assert [j.name for j in sym.joints] != ["j_unaligned_rev", "z_px", "z_ry", "a_unaligned_pri"]
    assert [j.armature for j in sym.joints] == list(model.armature)
    assert sym.frame_placement("l5").name_in() == ["q"]


# ----------------------------------------------------------------------------- loop closures


def _closure_cases(name: str) -> list[pin.RigidConstraintModel]:
    model, _ = mirrored(name)
    if name == "fourbar":
        return fourbar_model()[1]
    if name == "fourbar_fixture":
        return fixture_fourbar()[1]
    if name == "leg":
        return leg()[1]
    return random_constraints(model, seed=4)


@pytest.mark.parametrize("name", ALL)
def test_closure_residual_and_jacobian_match_pinocchio(name: str) -> None:
    model, sym = mirrored(name)
    constraints = _closure_cases(name)
    closure = sym.closure(constraints)
    assert closure.size == 3 * len(constraints)
    for q, _, _ in random_states(model, seed=5):
        res, jac = pin_closure(model, constraints, q)
        assert_close(arr(closure.residual(q)), res)
        assert_close(arr(closure.jacobian(q)), jac)


@pytest.mark.parametrize("name", ["panda", "tree", "fourbar", "fourbar_fixture", "leg"])
def test_closure_acceleration_matches_pinocchio_and_finite_differences(name: str) -> None:
    model, sym = mirrored(name)
    constraints = _closure_cases(name)
    closure = sym.closure(constraints)
    data = model.createData()
    for q, v, a in random_states(model, seed=6, n=4):
        pin.forwardKinematics(model, data, q, v, a)
        expected = np.concatenate(
            [
                pin_point_classical_acceleration(model, data, cm.joint1_id, cm.joint1_placement)
                - pin_point_classical_acceleration(model, data, cm.joint2_id, cm.joint2_placement)
                for cm in constraints
            ]
        )
        assert_close(arr(closure.acceleration(q, v, a)), expected)
        # γ = d/dt(J)·v along q̇ = v, and J = ∂r/∂q, by finite differences
        jdot = central_difference(
            lambda s, q=q, v=v: arr(closure.jacobian(q + s * v)) @ v, np.zeros(1)
        )
        assert_close(arr(closure.drift(q, v)), jdot.ravel(), tol=1e-6)
        assert_close(
            arr(closure.jacobian(q)),
            central_difference(lambda x: arr(closure.residual(x)), q),
            1e-7,
        )


def test_closure_from_frame_pairs_equals_closure_from_constraint_models() -> None:
    model, sym = mirrored("fourbar")
    from_models = sym.closure(fourbar_model()[1])
    joint_anchor = (
        "coupler_joint",
        model.frames[model.getFrameId("coupler_tip")].placement,
    )
    for anchors in [("coupler_tip", "rocker_tip"), (joint_anchor, model.getFrameId("rocker_tip"))]:
        from_frames = sym.closure([anchors])
        for q, _, _ in random_states(model, seed=7, n=3):
            assert_close(arr(from_frames.residual(q)), arr(from_models.residual(q)), 0.0)
            assert_close(arr(from_frames.jacobian(q)), arr(from_models.jacobian(q)), 0.0)


def test_fourbar_assembles_through_the_mirror() -> None:
    """Newton on the passive joints with the mirror's r and J closes Pinocchio's loop too."""
    model, sym = mirrored("fourbar")
    constraints = fourbar_model()[1]
    closure = sym.closure(constraints)
    crank = model.joints[model.getJointId("crank_joint")].idx_q
    passive = [model.joints[model.getJointId(n)].idx_q for n in ("coupler_joint", "rocker_joint")]
    rows = [0, 2]  # the x–z plane; the y row is identically zero
    q = np.zeros(model.nq)
    q[crank], q[passive] = 0.8, [-0.3, 1.6]
    for _ in range(30):
        r = arr(closure.residual(q))[rows]
        if np.max(np.abs(r)) < 1e-14:
            break
        q[passive] -= np.linalg.solve(arr(closure.jacobian(q))[np.ix_(rows, passive)], r)
    res, jac = pin_closure(model, constraints, q)
    assert_close(res, np.zeros(3), 1e-12)
    assert_close(jac[1], np.zeros(model.nv), 0.0)
    assert np.linalg.matrix_rank(jac[np.ix_(rows, passive)]) == 2


# ----------------------------------------------------------------------------- errors


def test_free_flyer_is_rejected_with_its_name_and_type() -> None:
    model = pin.buildModelFromXML(TREE_URDF, pin.JointModelFreeFlyer())
    with pytest.raises(UnsupportedJointError) as info:
        build_symbolic(model)
    assert isinstance(info.value, ExoPinError)
    assert str(info.value).startswith(
        "joint 'root_joint' (id 1) is of type JointModelFreeFlyer, which the CasADi mirror "
        "does not support; supported types: JointModelRX, JointModelRY, JointModelRZ, "
        "JointModelPX, JointModelPY, JointModelPZ, JointModelRevoluteUnaligned, "
        "JointModelPrismaticUnaligned"
    )


def test_continuous_and_spherical_joints_are_rejected() -> None:
    continuous = pin.buildModelFromXML(
        TREE_URDF.replace('"z_ry" type="revolute"', '"z_ry" type="continuous"')
    )
    with pytest.raises(
        UnsupportedJointError, match=r"joint 'z_ry' \(id \d\) is of type JointModelRUBY,"
    ):
        build_symbolic(continuous)
    spherical = pin.Model()
    spherical.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(UnsupportedJointError, match="joint 'ball' .* JointModelSpherical,"):
        build_symbolic(spherical)


def test_unknown_frame_lists_the_known_ones() -> None:
    _, sym = mirrored("fourbar")
    with pytest.raises(UnknownFrameError) as info:
        sym.frame_placement("coupler_top")
    assert str(info.value).startswith("no frame 'coupler_top' in the model; known frames: ")
    assert "'coupler_tip'" in str(info.value)
    with pytest.raises(UnknownFrameError, match="no joint 'elbow' in the model"):
        sym.closure([(("elbow", pin.SE3.Identity()), "rocker_tip")])


def test_other_constraints_are_rejected() -> None:
    model, sym = mirrored("fourbar")
    six_d = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_6D, model, 2, pin.SE3.Identity(), 3, pin.SE3.Identity(),
        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
    )  # fmt: skip
    with pytest.raises(UnsupportedConstraintError, match="constraint 0: type CONTACT_6D"):
        sym.closure([six_d])
    local = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_3D, model, 2, pin.SE3.Identity(), 3, pin.SE3.Identity(),
        pin.ReferenceFrame.LOCAL,
    )  # fmt: skip
    with pytest.raises(UnsupportedConstraintError, match="constraint 1: reference frame LOCAL"):
        sym.closure([fourbar_model()[1][0], local])
    with pytest.raises(UnsupportedConstraintError, match="constraint 0: an anchor must be"):
        sym.closure([("coupler_tip", 2.5)])


# ----------------------------------------------------------------------------- batches, C code


def _stacked_states(model: pin.Model, n: int, seed: int) -> tuple[np.ndarray, ...]:
    states = random_states(model, seed=seed, n=n)
    return tuple(np.stack([s[k] for s in states], axis=1) for k in range(3))


@pytest.mark.parametrize("parallelization", ["serial", "thread"])
def test_batch_equals_per_sample_evaluation(parallelization: str) -> None:
    model, sym = mirrored("tree")
    n = 50
    q, v, a = _stacked_states(model, n, seed=8)
    tau = arr(batch(sym.rnea, n, parallelization)(q, v, a))
    mass = arr(batch(sym.mass_matrix, n, parallelization)(q))
    for k in range(n):
        assert_close(tau[:, k], arr(sym.rnea(q[:, k], v[:, k], a[:, k])), 0.0)
        assert_close(mass[:, k * model.nv : (k + 1) * model.nv], arr(sym.mass_matrix(q[:, k])), 0.0)
    with pytest.raises(ValueError, match="parallelization must be 'serial' or 'thread'"):
        batch(sym.rnea, n, "openmp")  # type: ignore[arg-type]


needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


@needs_gcc
def test_compiled_equals_sx_and_is_cached(tmp_path: Path) -> None:
    model, sym = mirrored("panda")
    n = 20
    fun = batch(sym.rnea, n)
    first = compile_function(fun, cache_dir=tmp_path)
    assert first.compiled and not first.from_cache and first.reason == ""
    assert first.library is not None and first.library.parent == tmp_path
    q, v, a = _stacked_states(model, n, seed=9)
    assert_close(arr(first.function(q, v, a)), arr(fun(q, v, a)), 1e-12)
    again = compile_function(fun, cache_dir=tmp_path)
    assert again.compiled and again.from_cache and again.library == first.library
    closure = sym.closure(_closure_cases("panda"))
    jac = compiled(closure.jacobian, cache_dir=tmp_path)
    assert_close(arr(jac(q[:, 0])), arr(closure.jacobian(q[:, 0])), 1e-12)


def test_no_compiler_falls_back_with_a_warning(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    _, sym = mirrored("double_pendulum")
    monkeypatch.setattr(codegen.shutil, "which", lambda _name: None)
    with pytest.warns(CompilationFallbackWarning, match="no C compiler 'gcc' found on PATH"):
        result = compile_function(sym.rnea, cache_dir=tmp_path)
    assert not result.compiled and result.function is sym.rnea and result.library is None
    with pytest.warns(CompilationFallbackWarning):
        assert compiled(sym.gravity, cache_dir=tmp_path) is sym.gravity
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("false") is None, reason="no 'false' program on PATH")
def test_failing_compiler_falls_back(tmp_path: Path) -> None:
    _, sym = mirrored("double_pendulum")
    with pytest.warns(CompilationFallbackWarning, match="false failed with exit status 1"):
        result = compile_function(sym.rnea, cache_dir=tmp_path, compiler="false")
    assert not result.compiled and "exit status 1" in result.reason
    assert not list(tmp_path.glob("*.so"))


def test_default_cache_dir_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / "exo-pin"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert default_cache_dir() == Path.home() / ".cache" / "exo-pin"
