"""Benchmarks of the torque route and the spring design (printed by ``make bench``).

- closed-chain inverse dynamics (given q, v, a): the Pinocchio route (RNEA + loop Jacobians +
  batched 8×8 solves) and the CasADi mirror of the same model (mapped, and compiled to C);
- the whole torque route (closure + dependent motion + inverse dynamics, twice): batched, against
  a Python loop of ``pin.rnea`` timed in the same run, and the per-sample reference route;
- ``exo-pin torques`` end to end in a subprocess (imports, gait fit, torques, files, plots),
  with its figure worker and without;
- the spring design: the (k, F0) optimum once the model is built, and with a5 free.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from exo_pin.design.fixed_geometry import design_problem, optimise_spring, rms_closed_form
from exo_pin.design.pin_position import optimise_spring_and_pin
from exo_pin.dynamics.inverse import close_trajectory, inverse_dynamics, passive_forces
from exo_pin.dynamics.leg_torques import leg_torques
from exo_pin.dynamics.spring import SpringLaw
from exo_pin.gait.gait_input import GaitInput, load_gait_input
from exo_pin.mechanism.leg import Leg, load_leg
from exo_pin.report.figure_worker import ENV_SWITCH
from exo_pin.study.torques import run_torque_study, sample_cycle
from exo_pin.symbolic.mirror import (
    CompilationFallbackWarning,
    closed_chain_inverse_dynamics,
    compile_function,
)

from .bench_kinematics import median_time

Row = tuple[str, float, str]


def route_against_rnea_loop(leg: Leg, gait: GaitInput, spring: SpringLaw) -> list[Row]:
    """The whole torque route (``leg_torques``: closure, motion, ID with and without the spring)
    against a Python loop of ``pin.rnea`` over the same closed states, timed in alternation."""
    n = 1000
    traj = sample_cycle(gait.fit, n)
    motion = close_trajectory(leg, traj)
    model, data = leg.model, leg.new_data()
    q, v, a = motion.q, motion.v, motion.a

    def rnea_loop() -> None:
        for i in range(n):
            pin.rnea(model, data, q[i], v[i], a[i])

    def route() -> None:
        leg_torques(leg, traj, spring)

    t_loop, t_route = [], []
    for _ in range(7):  # alternate, so both see the same machine load
        t_loop.append(median_time(rnea_loop, repeats=3))
        t_route.append(median_time(route, repeats=3))
    loop_rate, route_rate = n / float(np.median(t_loop)), n / float(np.median(t_route))
    short = sample_cycle(gait.fit, 200)
    t_ref = median_time(lambda: leg_torques(leg, short, spring, batched=False), repeats=3)
    return [
        ("pinocchio rnea loop (Python, 1000 closed states)", loop_rate, "samples/s"),
        ("whole torque route, batched (leg_torques, 1000 samples)", route_rate, "samples/s"),
        ("whole torque route, per-sample reference (200 samples)", 200 / t_ref, "samples/s"),
        ("whole torque route / pinocchio rnea loop (same run):", route_rate / loop_rate, ""),
    ]


def _one_torques_run(out: str, worker: bool) -> tuple[float, float]:
    """(seconds until the CSV and JSON are written, seconds until the command ends)."""
    env = {**os.environ, ENV_SWITCH: "1" if worker else "0"}
    exe = Path(sys.executable).with_name("exo-pin")
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [str(exe), "torques", "--out", out], stdout=subprocess.PIPE, text=True, env=env
    )
    assert proc.stdout is not None
    numbers = float("nan")
    for line in proc.stdout:
        if line.startswith("[4/4]"):
            numbers = time.perf_counter() - t0
    if proc.wait() != 0:
        raise RuntimeError("exo-pin torques failed")
    return numbers, time.perf_counter() - t0


def _bare_interpreter() -> float:
    """Seconds for ``python -c pass`` (this venv's interpreter): the floor of any command."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    return time.perf_counter() - t0


def torques_end_to_end() -> list[Row]:
    """``exo-pin torques`` as ``make torques`` runs it (warm .venv), with and without the figure
    worker, and the bare interpreter's start, in alternation: the median wall time and the
    fastest run (the least disturbed on a shared machine), and when the numbers were on disk."""
    runs: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
    bare: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(7):
            for worker in (True, False):
                runs[worker].append(_one_torques_run(tmp, worker))
            bare.append(_bare_interpreter())
    with_worker, alone = np.median(runs[True], axis=0), np.median(runs[False], axis=0)
    fastest = min(end for _, end in runs[True])
    return [
        ("exo-pin torques end to end (warm .venv, figure worker)", float(with_worker[1]), "s"),
        ("  its fastest of 7 runs", fastest, "s"),
        ("  / bare interpreter start, python -c pass (same run)", fastest / min(bare), "×"),
        ("exo-pin torques end to end, figures all in one process", float(alone[1]), "s"),
        ("  of which until the CSV and JSON are written", float(with_worker[0]), "s"),
    ]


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

    rows += route_against_rnea_loop(leg, gait, spring)

    rows += torques_end_to_end()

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
