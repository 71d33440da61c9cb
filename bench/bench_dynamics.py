"""Benchmarks of the torque route and the spring design (printed by ``make bench``).

- closed-chain inverse dynamics (given q, v, a): the Pinocchio route (RNEA + loop Jacobians +
  batched 8×8 solves) and the CasADi mirror of the same model (mapped, and compiled to C);
- the whole torque route per sample (closure + dependent motion + inverse dynamics, twice);
- ``exo-pin torques`` end to end in a subprocess (imports, gait fit, torques, files, plots);
- the spring design: the (k, F0) optimum once the model is built, and with a5 free.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from exo_pin.design.fixed_geometry import design_problem, optimise_spring, rms_closed_form
from exo_pin.design.pin_position import optimise_spring_and_pin
from exo_pin.dynamics.inverse import close_trajectory, inverse_dynamics, passive_forces
from exo_pin.dynamics.spring import SpringLaw
from exo_pin.mechanism.leg import load_leg
from exo_pin.study.torques import load_gait_input, run_torque_study, sample_cycle
from exo_pin.symbolic.mirror import (
    CompilationFallbackWarning,
    closed_chain_inverse_dynamics,
    compile_function,
)

from .bench_kinematics import median_time

Row = tuple[str, float, str]


def run() -> list[Row]:
    leg = load_leg()
    gait = load_gait_input(None)
    spring = SpringLaw.from_user(2.0, 0.0, leg.spring_reference_length_m)
    n = 1000
    traj = sample_cycle(gait.fit, n)
    motion = close_trajectory(leg, traj)
    tp = passive_forces(leg, spring, motion.q)
    rows: list[Row] = []

    t = median_time(lambda: inverse_dynamics(leg, motion.q, motion.v, motion.a, tp))
    rows.append(("inverse dynamics, Pinocchio route (given q, v, a)", n / t, "samples/s"))
    f = closed_chain_inverse_dynamics(leg)
    fm = f.map(n)
    args = (motion.q.T, motion.v.T, motion.a.T, tp.T)
    t = median_time(lambda: fm(*args))
    rows.append(("inverse dynamics, CasADi mirror, mapped", n / t, "samples/s"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CompilationFallbackWarning)
        comp = compile_function(fm)
    if comp.compiled:
        t = median_time(lambda: comp.function(*args))
        rows.append(("inverse dynamics, CasADi mirror, mapped + compiled C", n / t, "samples/s"))
    u_pin, _ = inverse_dynamics(leg, motion.q, motion.v, motion.a, tp)
    u_mir = np.array(comp.function(*args)[0]).T
    rows.append(("  max |u mirror − u Pinocchio|", float(np.max(np.abs(u_mir - u_pin))), "N·m"))

    t = median_time(lambda: run_torque_study(gait, spring, mech=leg, n_samples=200), repeats=3)
    rows.append(
        ("whole torque route (closure, motion, ID ±spring), 200 samples", 200 / t, "samples/s")
    )

    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(sys.executable).with_name("exo-pin")
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            subprocess.run([str(exe), "torques", "--out", tmp], check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    rows.append(("exo-pin torques end to end (warm .venv)", float(np.median(times)), "s"))

    study = run_torque_study(gait, spring, mech=leg)
    problem = design_problem(leg, study.result, gait.fit.period_s)
    rows.append(
        (
            "spring design (k, F0), rms, IPOPT",
            median_time(lambda: optimise_spring(problem, "rms")),
            "s",
        )
    )
    rows.append(
        (
            "spring design (k, F0), rms, exact closed form",
            median_time(lambda: rms_closed_form(problem)),
            "s",
        )
    )
    rows.append(
        (
            "spring design (k, F0), peak, IPOPT",
            median_time(lambda: optimise_spring(problem, "peak")),
            "s",
        )
    )
    t = median_time(
        lambda: optimise_spring_and_pin(leg, study.result, gait.fit.period_s), repeats=3
    )
    rows.append(("spring design (k, F0, a5), rms, mirror + IPOPT", t, "s"))
    return rows
