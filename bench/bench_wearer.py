"""The wearer route (the device following the wearer, the added load, the moments) against a
Python loop of ``pin.rnea`` on the same combined model and states, timed in alternation.

Gait10dof18musc's walking trial (151 frames) with both device legs and a 20 kg load; skipped
when the shared data are absent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from exo_pin.dynamics.spring import SpringLaw
from exo_pin.mechanism.params import load_params
from exo_pin.wearer.device import build_wearer
from exo_pin.wearer.inverse import wearer_moments
from exo_pin.wearer.loads import added_wrench, augment
from exo_pin.wearer.motion import follow
from exo_pin.wearer.mount import load_mount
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

    def route() -> None:
        motion = follow(wm, trial.time_s, trial.q, trial.v, trial.a)
        loads = augment(wm, trial.loads, added_wrench(wm, motion)).loads
        wearer_moments(wm, motion, loads, spring)

    motion = follow(wm, trial.time_s, trial.q, trial.v, trial.a)
    model, data = wm.model, wm.model.createData()

    def rnea_loop() -> None:
        for i in range(T):
            pin.rnea(model, data, motion.q[i], motion.v[i], motion.a[i])

    t_route, t_loop = [], []
    for _ in range(5):  # alternate, so both see the same machine load
        t_route.append(median_time(route, repeats=3))
        t_loop.append(median_time(rnea_loop, repeats=3))
    route_rate, loop_rate = T / float(np.median(t_route)), T / float(np.median(t_loop))
    return [
        (
            "wearer route (follow, load, moments; Gait10dof18musc, 151 frames)",
            route_rate,
            "frames/s",
        ),
        ("pinocchio rnea loop on the combined model (same run)", loop_rate, "frames/s"),
        ("wearer route / pinocchio rnea loop (same run):", route_rate / loop_rate, ""),
    ]
