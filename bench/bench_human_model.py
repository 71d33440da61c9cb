"""Benchmarks of the OpenSim model reader and human inverse dynamics (printed by ``make bench``).

- ``load_osim`` of Gait10dof18musc (parse + pin.Model);
- ``inverse_dynamics_trajectory`` over 151 frames (the example's length), without and with a
  point load on each foot;
- OpenSim's ``InverseDynamicsSolver.solve`` at the same states (if the opensim wheel is there).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from exo_pin.human.osim import HumanModel, PointLoad, load_osim

from .bench_kinematics import median_time

Row = tuple[str, float, str]
MODEL = (
    Path(__file__).resolve().parents[1].parent
    / "shared/data/opensim/Gait10dof18musc/subject01.osim"
)
FRAMES = 151


def _states(hm: HumanModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    t = np.linspace(0.0, 2.5, FRAMES)[:, None]
    w = 2 * np.pi / 1.1 * (1 + 0.1 * np.arange(hm.n))[None, :]
    q0 = np.array([c.default_value for c in hm.coordinates])[None, :]
    Q, V, A = q0 + 0.3 * np.sin(w * t), 0.3 * w * np.cos(w * t), -0.3 * w**2 * np.sin(w * t)
    loads = [
        (
            PointLoad("calcn_r", np.array([30.0, 700.0, 5.0]), np.array([0.1, 0.0, 0.1])),
            PointLoad("calcn_l", np.array([-20.0, 300.0, -5.0]), np.array([0.5, 0.0, -0.1])),
        )
        for _ in range(FRAMES)
    ]
    return Q, V, A, loads


OPENSIM_TIMING = """
import sys, time
import numpy as np
import opensim as osim
osim.Logger.setLevelString("error")
data = np.load(sys.argv[2])
model = osim.Model(sys.argv[1])
state = model.initSystem()
for muscle in model.getMuscles():
    muscle.setAppliesForce(state, False)
coords = [model.getCoordinateSet().get(str(n)) for n in data["names"]]
solver = osim.InverseDynamicsSolver(model)
t0 = time.perf_counter()
for q, v, a in zip(data["Q"], data["V"], data["A"]):
    for i, c in enumerate(coords):
        c.setValue(state, float(q[i]), False)
        c.setSpeedValue(state, float(v[i]))
    udot = osim.Vector(len(a), 0.0)
    for i, x in enumerate(a):
        udot.set(i, float(x))
    solver.solve(state, udot)
print(len(data["Q"]) / (time.perf_counter() - t0))
"""


def _opensim_rate(hm: HumanModel, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> float | None:
    """OpenSim's frames/s at the same states, in its own process (its libcasadi clashes with
    the casadi wheel's); None without the opensim wheel."""
    if importlib.util.find_spec("opensim") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        states = Path(tmp) / "states.npz"
        np.savez(states, Q=Q, V=V, A=A, names=[c.name for c in hm.coordinates])
        done = subprocess.run(
            [sys.executable, "-c", OPENSIM_TIMING, str(MODEL), str(states)],
            capture_output=True,
            text=True,
            cwd=tmp,
            timeout=300,
        )
    if done.returncode != 0:
        raise RuntimeError(f"timing OpenSim failed: {done.stderr}")
    return float(done.stdout.split()[-1])


def run() -> list[Row]:
    if not MODEL.exists():
        return []
    rows: list[Row] = []
    t = median_time(lambda: load_osim(MODEL))
    rows.append(("load_osim (Gait10dof18musc: parse + pin.Model)", t * 1e3, "ms"))
    hm = load_osim(MODEL)
    Q, V, A, loads = _states(hm)
    t = median_time(lambda: hm.inverse_dynamics_trajectory(Q, V, A))
    rows.append(("human inverse dynamics, 151 frames, no loads", FRAMES / t, "frames/s"))
    t = median_time(lambda: hm.inverse_dynamics_trajectory(Q, V, A, loads))
    rows.append(("human inverse dynamics, 151 frames, a load on each foot", FRAMES / t, "frames/s"))
    rate = _opensim_rate(hm, Q, V, A)
    if rate is not None:
        rows.append(
            ("OpenSim InverseDynamicsSolver.solve, same states (set + solve)", rate, "frames/s")
        )
    return rows
