"""The wearer route (the device following the wearer, the added load, the moments) against a
Python loop of ``pin.rnea`` on the same combined model and states, timed in alternation.

Three routes: the compiled one (:mod:`exo_pin.wearer.compiled_route`, what the design loops of
``optimise --wearer`` and ``sweep --wearer`` run) for one condition from the wearer's coordinates
and ground loads, the same per condition on a trial already prepared (a design loop prepares
its trial once and evaluates every design, load and spring on it), and the NumPy route
(``follow`` → ``augment`` → ``wearer_moments``, what ``exo-pin wearer`` reports from).
Gait10dof18musc's walking trial (151 frames) with both device legs and a 20 kg load; skipped
when the shared data are absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.compiled_route import CompiledRoute, RouteInput, load_bodies, prepared_route
from exo_pin.wearer.device import build_wearer
from exo_pin.wearer.inverse import wearer_moments
from exo_pin.wearer.loads import added_wrench, augment
from exo_pin.wearer.motion import follow
from exo_pin.wearer.mount import load_mount
from exo_pin.wearer.spring_choice import strap_limits, wearer_bounds
from exo_pin.wearer.spring_design import design_problem, select_coordinates
from exo_pin.wearer.trial import load_trial

from .bench_human import SETUP
from .bench_kinematics import median_time

Row = tuple[str, float, str]


def run() -> list[Row]:
    if not SETUP.exists():
        print(f"(bench_wearer skipped: {SETUP} not found)")
        return []
    trial = load_trial(Path(SETUP))
    # a5 = 40 mm keeps the CS inside its stroke through this trial's knee hyper-extension
    wm = build_wearer(trial.human, load_mount(), load_params().replace(a5_mm=40.0), load_kg=20.0)
    spring = {s: SpringLaw.from_user(3.0, 0.0, leg.L_ref_m) for s, leg in wm.legs.items()}
    T = len(trial.time_s)

    def numpy_route() -> None:
        motion = follow(wm, trial.time_s, trial.q, trial.v, trial.a)
        loads = augment(wm, trial.loads, added_wrench(wm, motion)).loads
        wearer_moments(wm, motion, loads, spring)

    compiled = CompiledRoute(wm, load_bodies(trial.loads))  # built (and compiled) once
    prepared = compiled.prepare(trial.time_s, trial.q, trial.v, trial.a, trial.loads)

    def route() -> None:
        inp = compiled.prepare(trial.time_s, trial.q, trial.v, trial.a, trial.loads)
        compiled.run(inp).moments(wm, spring)

    def per_condition() -> None:
        compiled.run(prepared).moments(wm, spring)

    motion = follow(wm, trial.time_s, trial.q, trial.v, trial.a)
    model, data = wm.model, wm.model.createData()

    def rnea_loop() -> None:
        for i in range(T):
            pin.rnea(model, data, motion.q[i], motion.v[i], motion.a[i])

    def design(compiled_route: bool, a5: float = 43.0) -> None:
        """One geometry of a design loop (optimise --wearer's a5 search, sweep --wearer's
        designs): the device rebuilt, the route, the spring design's data, the cuffs' limits."""
        w = build_wearer(trial.human, mount, params.replace(a5_mm=a5), load_kg=20.0)
        if compiled_route:
            r, inp = prepared_route(w, trial.time_s, trial.q, trial.v, trial.a, trial.loads, cache)
            res = r.run(inp, stroke_check=False)
            design_problem(w, res.motion, None, trial.v, cols, bounds,
                           moments=(res.u_base, res.u_slope))  # fmt: skip
            strap_limits(w, res.motion, None, None, res.moments(w), res.pin_slope)
        else:
            mo = follow(w, trial.time_s, trial.q, trial.v, trial.a, stroke_check=False)
            aug = augment(w, trial.loads, added_wrench(w, mo))
            design_problem(w, mo, aug.loads, trial.v, cols, bounds)
            strap_limits(w, mo, aug.loads, None)

    mount, params = load_mount(), load_params()
    cache: dict[str, RouteInput] = {}
    cols = select_coordinates(tuple(c.name for c in trial.human.coordinates), None)
    bounds = wearer_bounds(params)
    t_design = {True: [], False: []}
    for _ in range(3):
        for c in (True, False):
            t_design[c].append(median_time(lambda c=c: design(c), repeats=5))
    times: dict[str, list[float]] = {"route": [], "cond": [], "numpy": [], "loop": []}
    for _ in range(5):  # alternate, so all see the same machine load
        times["route"].append(median_time(route, repeats=5))
        times["cond"].append(median_time(per_condition, repeats=5))
        times["numpy"].append(median_time(numpy_route, repeats=3))
        times["loop"].append(median_time(rnea_loop, repeats=5))
    rate = {k: T / float(np.median(v)) for k, v in times.items()}
    return [
        ("wearer route, compiled (Gait10dof18musc, 151 frames, one condition)", rate["route"],
         "frames/s"),
        ("wearer route, compiled, per condition on the prepared trial", rate["cond"], "frames/s"),
        ("wearer route, NumPy (follow, augment, wearer_moments)", rate["numpy"], "frames/s"),
        ("pinocchio rnea loop on the combined model (same run)", rate["loop"], "frames/s"),
        ("wearer route / pinocchio rnea loop (same run):", rate["route"] / rate["loop"], ""),
        ("wearer route per condition / pinocchio rnea loop (same run):",
         rate["cond"] / rate["loop"], ""),
        ("NumPy wearer route / pinocchio rnea loop (same run):", rate["numpy"] / rate["loop"],
         ""),
        ("a geometry of a wearer design loop on the compiled route (build, route, spring data)",
         1.0 / float(np.median(t_design[True])), "designs/s"),
        ("the same on the NumPy route (same run)", 1.0 / float(np.median(t_design[False])),
         "designs/s"),
    ]  # fmt: skip
