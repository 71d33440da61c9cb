"""The compiled wearer route against the NumPy route, and one compiled function for every design.

The NumPy route (``follow`` → ``added_wrench`` → ``augment`` → ``wearer_moments``) and the
compiled one share no code: the compiled route builds the tree in CasADi, takes the pins'
Jacobian and drift by automatic differentiation and solves symbolically. On the shared trials
they must agree to rounding (relative 1e-9 of each quantity's peak) in the motion, the added
wrench, the constraint Jacobian, the moments and the pin reactions, for every spring, clutch
force and end stop.
"""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.errors import ParameterError, WearerError
from exo_pin.human.osim import PointLoad
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.compiled_route import CompiledRoute, prepared_route
from exo_pin.wearer.device import build_wearer
from exo_pin.wearer.device_file import load_device
from exo_pin.wearer.inverse import spring_response, wearer_moments
from exo_pin.wearer.loads import added_wrench, augment
from exo_pin.wearer.motion import follow
from exo_pin.wearer.mount import load_mount
from exo_pin.wearer.spring_choice import strap_limits, wearer_bounds
from exo_pin.wearer.spring_design import design_problem, select_coordinates

from .conftest import SHARED

OPENSIM = SHARED / "data" / "opensim"
SETUPS = {
    "Gait10dof18musc": OPENSIM / "Gait10dof18musc" / "ID" / "walk_Setup_ID.xml",
    "Gait2354": OPENSIM / "Gait2354_Simbody" / "subject01_Setup_InverseDynamics.xml",
}
RTOL = 1e-9
_TRIALS: dict = {}


def trial(name: str):  # type: ignore[no-untyped-def]
    if not SETUPS[name].exists():
        pytest.skip(
            f"shared OpenSim data not found at {SETUPS[name]} (../shared beside the project)"
        )
    if name not in _TRIALS:
        from exo_pin.wearer.trial import load_trial

        _TRIALS[name] = load_trial(SETUPS[name])
    return _TRIALS[name]


def bodies(tr) -> list[str]:  # type: ignore[no-untyped-def]
    return sorted({ld.body for fr in tr.loads for ld in fr})


def close(x: np.ndarray, y: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(y), initial=0.0)), 1e-300)
    err = float(np.max(np.abs(x - y), initial=0.0)) / scale
    assert err <= RTOL, f"{what}: relative difference {err:.2e} > {RTOL:g}"


def numpy_route(wm, tr, spring=None, forces=None):  # type: ignore[no-untyped-def]
    mo = follow(wm, tr.time_s, tr.q, tr.v, tr.a, stroke_check=False)
    aug = augment(wm, tr.loads, added_wrench(wm, mo))
    return mo, aug, wearer_moments(wm, mo, aug.loads, spring, forces=forces)


def assert_same(wm, tr, route, spring=None, forces=None) -> None:  # type: ignore[no-untyped-def]
    mo, aug, mom = numpy_route(wm, tr, spring, forces)
    res = route.run(route.prepare(tr.time_s, tr.q, tr.v, tr.a, tr.loads), stroke_check=False)
    got = res.moments(wm, spring, forces=forces)
    for name in ("q", "v", "a", "constraint_jacobians"):
        close(getattr(res.motion, name), getattr(mo, name), name)
    for s in wm.legs:
        close(res.motion.cs_length_m[s], mo.cs_length_m[s], f"L ({s})")
        close(res.motion.cs_rate_m_s[s], mo.cs_rate_m_s[s], f"L' ({s})")
        close(got.spring_force_N[s], mom.spring_force_N[s], f"CS force ({s})")
    close(res.added_wrench, aug.added_wrench, "added wrench")
    close(got.u, mom.u, "wearer moments")
    close(got.pin_forces, mom.pin_forces, "pin reactions")
    assert res.motion.residual_m < 1e-9 and mo.residual_m < 1e-9


@pytest.mark.parametrize("name", ["Gait10dof18musc", "Gait2354"])
def test_equal_to_the_numpy_route_with_device_load_and_spring(name: str) -> None:
    tr = trial(name)
    wm = build_wearer(tr.human, load_mount(), load_params().replace(a5_mm=40.0), load_kg=20.0)
    route = CompiledRoute(wm, bodies(tr))
    spring = {s: SpringLaw.from_user(3.0, 40.0, leg.L_ref_m) for s, leg in wm.legs.items()}
    assert_same(wm, tr, route, spring)
    assert_same(wm, tr, route)  # no spring


def test_one_compiled_function_serves_every_design_load_and_part_list() -> None:
    tr = trial("Gait10dof18musc")
    first = build_wearer(tr.human, load_mount(), load_params().replace(a5_mm=40.0), load_kg=20.0)
    route = CompiledRoute(first, bodies(tr))
    for a5, load, masses in ((30.0, 20.0, "study"), (55.0, 35.0, "study"), (40.0, 20.0, "parts")):
        params = load_params().replace(a5_mm=a5)
        parts = load_device(None, params) if masses == "parts" else None
        wm = build_wearer(tr.human, load_mount(), params, load_kg=load, parts=parts)
        other = CompiledRoute(wm, bodies(tr))
        assert other.function is route.function  # the design is a parameter, not recompiled
        assert not np.array_equal(other.parameters, route.parameters)
        assert_same(wm, tr, other, {s: SpringLaw.from_user(1.5, 0.0, leg.L_ref_m)
                                    for s, leg in wm.legs.items()})  # fmt: skip


def test_clutch_forces_end_stops_and_the_spring_slope() -> None:
    tr = trial("Gait10dof18musc")
    params = load_params().replace(a5_mm=60.0)  # the CS leaves its stroke: the stops act
    wm = build_wearer(tr.human, load_mount(), params, load_kg=0.0, end_stop_N_per_m=2e5)
    route = CompiledRoute(wm, bodies(tr))
    T = len(tr.time_s)
    clutch = {s: np.where(np.arange(T) % 3 == 0, 0.0, 120.0) for s in wm.legs}
    mo, _, mom = numpy_route(wm, tr, forces=clutch)
    assert any(np.any(f != 0.0) for f in mom.stop_force_N.values())  # the stops do act
    assert_same(wm, tr, route, forces=clutch)
    res = route.run(route.prepare(tr.time_s, tr.q, tr.v, tr.a, tr.loads), stroke_check=False)
    slope = spring_response(wm, mo)
    for s in wm.legs:
        close(res.u_slope[s], slope[s], f"spring slope ({s})")


def test_load_without_device() -> None:
    tr = trial("Gait10dof18musc")
    wm = build_wearer(tr.human, load_mount(), load_params(), device=False, load_kg=20.0)
    assert not wm.legs
    assert_same(wm, tr, CompiledRoute(wm, bodies(tr)))


def test_errors_are_the_numpy_routes() -> None:
    tr = trial("Gait10dof18musc")
    wm = build_wearer(tr.human, load_mount(), load_params(), load_kg=0.0)  # a5 60 mm: out
    route = CompiledRoute(wm, bodies(tr))
    inp = route.prepare(tr.time_s, tr.q, tr.v, tr.a, tr.loads, source="the walk")
    with pytest.raises(WearerError) as compiled:
        route.run(inp)
    with pytest.raises(WearerError) as numpy_:
        follow(wm, tr.time_s, tr.q, tr.v, tr.a, source="the walk")
    assert str(compiled.value) == str(numpy_.value)
    stray = [[*fr, PointLoad("torso", np.ones(3), np.zeros(3))] for fr in tr.loads]
    with pytest.raises(ParameterError, match="torso"):
        route.prepare(tr.time_s, tr.q, tr.v, tr.a, stray)


def test_a_prepared_trial_is_reused_only_for_the_same_arrays() -> None:
    tr = trial("Gait10dof18musc")
    wm = build_wearer(tr.human, load_mount(), load_params().replace(a5_mm=40.0), load_kg=20.0)
    cache: dict = {}
    _, first = prepared_route(wm, tr.time_s, tr.q, tr.v, tr.a, tr.loads, cache)
    _, again = prepared_route(wm, tr.time_s, tr.q, tr.v, tr.a, tr.loads, cache)
    assert again is first
    n = 20  # a shorter trial with the same model: prepared anew, not taken from the cache
    _, short = prepared_route(wm, tr.time_s[:n], tr.q[:n], tr.v[:n], tr.a[:n], tr.loads[:n], cache)
    assert short is not first and short.q.shape[0] == n


def test_the_cuff_limits_and_the_design_problem_from_either_route() -> None:
    """What the design loops take from the compiled route (the spring design's data and the
    straps' limits) equals what the NumPy route gives."""
    tr = trial("Gait10dof18musc")
    params = load_params().replace(a5_mm=40.0)
    wm = build_wearer(tr.human, load_mount(), params, load_kg=20.0, parts=load_device(None, params))
    mo, aug, _ = numpy_route(wm, tr)
    route = CompiledRoute(wm, bodies(tr))
    res = route.run(route.prepare(tr.time_s, tr.q, tr.v, tr.a, tr.loads), stroke_check=False)
    cols = select_coordinates(tuple(c.name for c in tr.human.coordinates), None)
    bounds = wearer_bounds(params)
    ref = design_problem(wm, mo, aug.loads, tr.v, cols, bounds)
    got = design_problem(
        wm, res.motion, None, tr.v, cols, bounds, moments=(res.u_base, res.u_slope)
    )
    close(got.u_b, ref.u_b, "u_b")
    close(got.g, ref.g, "g")
    close(got.x_m, ref.x_m, "x")
    want = strap_limits(wm, mo, aug.loads, None)
    have = strap_limits(wm, res.motion, None, None, res.moments(wm), res.pin_slope)
    assert [lim.name for lim in have] == [lim.name for lim in want] and len(want) > 0
    for a, b in zip(have, want, strict=True):
        close(a.base, b.base, f"{a.name} base")
        close(a.slope, b.slope, f"{a.name} slope")
        assert a.limit == b.limit


def test_without_a_c_compiler_the_same_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    """No compiler on the machine: a warning, and CasADi's own evaluation of the same function
    (slower, the same numbers)."""
    from exo_pin.symbolic import codegen
    from exo_pin.wearer import compiled_route

    monkeypatch.setattr(compiled_route, "_FUNCTIONS", {})
    monkeypatch.setattr(codegen.shutil, "which", lambda _name: None)
    tr = trial("Gait10dof18musc")
    wm = build_wearer(tr.human, load_mount(), load_params().replace(a5_mm=40.0), load_kg=20.0)
    with pytest.warns(codegen.CompilationFallbackWarning, match="no C compiler"):
        route = CompiledRoute(wm, bodies(tr))
    assert_same(wm, tr, route, {s: SpringLaw.from_user(2.0, 10.0, leg.L_ref_m)
                                for s, leg in wm.legs.items()})  # fmt: skip


def test_two_plates_under_one_foot() -> None:
    """Each foot's load split between two plates (a quarter and the rest, at the same point):
    summed on the foot, each plate with its own contact threshold (as ``augment``), the same
    moments on either route."""
    tr = trial("Gait10dof18musc")
    split = [
        [
            PointLoad(ld.body, s * ld.force, ld.point, s * ld.torque)
            for ld in fr
            for s in (0.25, 0.75)
        ]
        for fr in tr.loads
    ]
    wm = build_wearer(tr.human, load_mount(), load_params().replace(a5_mm=40.0), load_kg=20.0)
    route = CompiledRoute(wm, bodies(tr))
    parts = route.run(route.prepare(tr.time_s, tr.q, tr.v, tr.a, split), stroke_check=False)
    mo = follow(wm, tr.time_s, tr.q, tr.v, tr.a, stroke_check=False)
    aug = augment(wm, split, added_wrench(wm, mo))
    close(parts.moments(wm).u, wearer_moments(wm, mo, aug.loads).u, "two plates, NumPy route")
