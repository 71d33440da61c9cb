"""OpenSim's answers for the signal, loads and ID-tool tests, computed in a separate process.

The ``opensim`` 4.6 wheel and the ``casadi`` wheel ship different builds of ``libcasadi``:
whichever is imported second fails with an undefined symbol, and the test suite imports casadi.
So OpenSim runs here, in a fresh interpreter that imports neither casadi nor exo_pin.
:func:`ask` sends a list of tasks (pickle) and returns one reply per task. Tasks:

- ``("storage", path, pad, lowpass_hz)``: ``osim.Storage(path)``, optionally ``pad(size/2)``
  and ``lowpassIIR(fc)``; reply ``(times, data)``;
- ``("splines", path, lowpass_hz, x)``: the storage padded and filtered, then
  ``GCVSplineSet(5, storage)``; reply ``(times, data, values, d1, d2)`` at ``x`` (per column);
- ``("forces", model, xml, times)``: ``ExternalForce.get{Force,Point,Torque}AtTime`` after
  ``initSystem``; reply ``[(name, F, P, T)]``;
- ``("id", setup, out_dir, options)``: ``InverseDynamicsTool(setup).run()`` from the setup's
  folder with ``options`` (lowpass_hz, start, end, external_loads); reply
  ``(labels, times, data)`` of its ``.sto`` as ``osim.Storage`` reads it.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np


def ask(tasks: list[tuple[Any, ...]], workdir: Path) -> list[Any]:
    """Run the tasks in a new interpreter; the replies in order (raises on failure)."""
    import importlib.util

    import pytest

    if importlib.util.find_spec("opensim") is None:
        pytest.skip("the opensim wheel (test-only reference, dev extra) is not installed")
    req, rep = workdir / "osim_tasks.pkl", workdir / "osim_replies.pkl"
    req.write_bytes(pickle.dumps(tasks))
    done = subprocess.run(
        [sys.executable, __file__, str(req), str(rep)],
        capture_output=True,
        text=True,
        cwd=workdir,
        timeout=900,
    )
    if done.returncode != 0:
        raise RuntimeError(f"the OpenSim worker failed:\n{done.stdout}\n{done.stderr}")
    return pickle.loads(rep.read_bytes())


def _columns(osim: Any, storage: Any) -> tuple[np.ndarray, np.ndarray]:
    t = osim.ArrayDouble()
    storage.getTimeColumn(t)
    times = np.array([t.get(i) for i in range(t.getSize())])
    cols = []
    for j in range(storage.getColumnLabels().getSize() - 1):
        c = osim.ArrayDouble()
        storage.getDataColumn(j, c)
        cols.append([c.get(i) for i in range(c.getSize())])
    return times, np.array(cols).T


def _storage(osim: Any, path: str, pad: bool, lowpass_hz: float | None) -> Any:
    st = osim.Storage(path)
    if pad:
        st.pad(st.getSize() // 2)
    if lowpass_hz is not None:
        st.lowpassIIR(lowpass_hz)
    return st


def _splines(osim: Any, path: str, lowpass_hz: float, x: np.ndarray) -> tuple[Any, ...]:
    st = _storage(osim, path, True, lowpass_hz)
    times, data = _columns(osim, st)
    splines = osim.GCVSplineSet(5, st)
    d1, d2 = osim.StdVectorInt([0]), osim.StdVectorInt([0, 0])
    out = np.empty((3, x.size, data.shape[1]))
    for j in range(data.shape[1]):
        sp = splines.get(j)
        for i, xi in enumerate(x):
            v = osim.Vector(1, float(xi))
            out[:, i, j] = sp.calcValue(v), sp.calcDerivative(d1, v), sp.calcDerivative(d2, v)
    return times, data, out[0], out[1], out[2]


def _forces(osim: Any, model_path: str, xml: str, times: np.ndarray) -> list[Any]:
    model = osim.Model(model_path)
    ext = osim.ExternalLoads(xml, True)
    model.addModelComponent(ext)
    model.initSystem()
    reply = []
    for i in range(ext.getSize()):
        ef = osim.ExternalForce.safeDownCast(ext.get(i))
        arrays = [
            np.array([[get(float(t)).get(k) for k in range(3)] for t in times])
            for get in (ef.getForceAtTime, ef.getPointAtTime, ef.getTorqueAtTime)
        ]
        reply.append((ef.getName(), *arrays))
    return reply


def _id(osim: Any, setup: str, out_dir: str, options: dict[str, Any]) -> tuple[Any, ...]:
    here = os.getcwd()
    os.chdir(Path(setup).parent)  # OpenSim reads model_file relative to the working folder
    try:
        tool = osim.InverseDynamicsTool(setup)
        tool.setResultsDir(out_dir)
        tool.setOutputGenForceFileName("opensim_id.sto")
        if options.get("lowpass_hz") is not None:
            tool.setLowpassCutoffFrequency(options["lowpass_hz"])
        if options.get("start") is not None:
            tool.setStartTime(options["start"])
        if options.get("end") is not None:
            tool.setEndTime(options["end"])
        if options.get("external_loads") is not None:
            tool.setExternalLoadsFileName(str(options["external_loads"]))
        if not tool.run():
            raise RuntimeError(f"InverseDynamicsTool({setup}) failed")
    finally:
        os.chdir(here)
    st = osim.Storage(str(Path(out_dir) / "opensim_id.sto"))
    labels = st.getColumnLabels()
    times, data = _columns(osim, st)
    return tuple(labels.get(i) for i in range(1, labels.getSize())), times, data


def _main(req: Path, rep: Path) -> None:
    import opensim as osim

    osim.Logger.setLevelString("error")
    osim.Logger.removeFileSink()
    replies = []
    for task in pickle.loads(req.read_bytes()):
        kind, *args = task
        if kind == "storage":
            replies.append(_columns(osim, _storage(osim, *args)))
        elif kind == "splines":
            replies.append(_splines(osim, *args))
        elif kind == "forces":
            replies.append(_forces(osim, *args))
        elif kind == "id":
            replies.append(_id(osim, *args))
        else:
            raise ValueError(f"unknown task {kind!r}")
    rep.write_bytes(pickle.dumps(replies))


if __name__ == "__main__":
    _main(Path(sys.argv[1]), Path(sys.argv[2]))
