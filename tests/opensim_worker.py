"""OpenSim's answers for the model tests, computed in a separate Python process.

The ``opensim`` 4.6 wheel and the ``casadi`` wheel each ship their own ``libcasadi.so.3.7``
(different builds): whichever is imported second fails with an undefined symbol. The test suite
imports casadi, so OpenSim runs here, in a fresh interpreter that imports neither casadi nor
exo_pin. :func:`ask_opensim` sends a request (pickle) and returns the reply.

Request: ``{"models": [{"path", "coordinates", "states": [(q, v, a, loads | None)]}],
"functions": [(kind, args, xs)]}`` with loads as ``[(body, force, point, torque)]`` in ground.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np


def ask_opensim(request: dict[str, Any], workdir: Path) -> dict[str, Any]:
    """Run this file on ``request`` in a new interpreter; its reply (raises on failure)."""
    req, rep = workdir / "opensim_request.pkl", workdir / "opensim_reply.pkl"
    req.write_bytes(pickle.dumps(request))
    done = subprocess.run(
        [sys.executable, __file__, str(req), str(rep)],
        capture_output=True,
        text=True,
        cwd=workdir,
        timeout=600,
    )
    if done.returncode != 0:
        raise RuntimeError(f"the OpenSim worker failed:\n{done.stdout}\n{done.stderr}")
    return pickle.loads(rep.read_bytes())


def _vec(v: Any) -> np.ndarray:
    return np.array([v.get(k) for k in range(3)])


def _model_reply(osim: Any, spec: dict[str, Any]) -> dict[str, Any]:
    model = osim.Model(str(spec["path"]))
    state = model.initSystem()
    for muscle in model.getMuscles():  # as the ID tool with forces_to_exclude = Muscles
        muscle.setAppliesForce(state, False)
    cs = model.getCoordinateSet()
    coords = [cs.get(name) for name in spec["coordinates"]]
    uindex = []  # for each coordinate (in the request's order) its index in OpenSim's u
    for c in coords:
        for other in coords:
            other.setSpeedValue(state, 0.0)
        c.setSpeedValue(state, 1.0)
        u = state.getU()
        uindex.append([u.get(i) for i in range(u.size())].index(1.0))
    bodies = model.getBodySet()
    solver = osim.InverseDynamicsSolver(model)
    gravity = _vec(model.getGravity())
    n = len(coords)
    out: dict[str, Any] = {"uindex": uindex, "poses": [], "M": [], "tau": [], "tau_solve": []}
    out["coordinates"] = [
        {
            "name": c.getName(),
            "motion_type": {1: "rotational", 2: "translational", 3: "coupled"}[c.getMotionType()],
            "joint": c.getJoint().getName(),
            "default_value": c.getDefaultValue(),
            "locked": c.getDefaultLocked(),
            "range": (c.getRangeMin(), c.getRangeMax()),
        }
        for c in coords
    ]
    out["total_mass"] = model.getTotalMass(state)
    for q, v, a, loads in spec["states"]:
        for i, c in enumerate(coords):
            c.setValue(state, float(q[i]), False)
            c.setSpeedValue(state, float(v[i]))
        model.realizeVelocity(state)
        poses = {}
        for body in bodies:
            X = body.getTransformInGround(state)
            R = np.array([[X.R().get(i, j) for j in range(3)] for i in range(3)])
            poses[body.getName()] = (R, _vec(X.p()))
        out["poses"].append(poses)
        M = osim.Matrix()
        model.getMatterSubsystem().calcM(state, M)
        full = np.array([[M.get(i, j) for j in range(M.ncol())] for i in range(M.nrow())])
        out["M"].append(full[np.ix_(uindex, uindex)])
        udot = osim.Vector(n, 0.0)
        for i in range(n):
            udot.set(uindex[i], float(a[i]))
        tau = solver.solve(state, udot)
        out["tau_solve"].append(np.array([tau.get(uindex[i]) for i in range(n)]))
        if loads is not None:
            # The overload with applied forces replaces the model's forces: gravity goes in too.
            wrench = {}
            for body in bodies:
                o = _vec(body.getPositionInGround(state))
                com = _vec(body.findStationLocationInGround(state, body.getMassCenter()))
                mg = body.getMass() * gravity
                wrench[body.getName()] = np.concatenate([np.cross(com - o, mg), mg])
            for name, force, point, torque in loads:
                o = _vec(bodies.get(name).getPositionInGround(state))
                moment = np.asarray(torque) + np.cross(np.asarray(point) - o, force)
                wrench[name] = wrench[name] + np.concatenate([moment, force])
            zero = osim.SpatialVec(osim.Vec3(0.0), osim.Vec3(0.0))
            applied = osim.VectorOfSpatialVec(bodies.getSize() + 1, zero)
            for name, w in wrench.items():
                applied.set(
                    bodies.get(name).getMobilizedBodyIndex(),
                    osim.SpatialVec(osim.Vec3(*w[:3]), osim.Vec3(*w[3:])),
                )
            tau = solver.solve(state, udot, osim.Vector(n, 0.0), applied)
        out["tau"].append(np.array([tau.get(uindex[i]) for i in range(n)]))
    return out


def _function(osim: Any, kind: str, args: tuple) -> tuple[Any, list]:
    """An OpenSim Function (and the objects that must stay alive with it)."""
    if kind in ("SimmSpline", "PiecewiseLinearFunction"):
        fn = getattr(osim, kind)()
        for x, y in zip(*args, strict=True):
            fn.addPoint(x, y)
        return fn, []
    if kind == "PolynomialFunction":
        v = osim.Vector(len(args[0]), 0.0)
        for i, c in enumerate(args[0]):
            v.set(i, c)
        return osim.PolynomialFunction(v), [v]
    if kind == "LinearFunction":
        return osim.LinearFunction(*args), []
    if kind == "Constant":
        return osim.Constant(*args), []
    if kind == "MultiplierFunction":
        (inner_kind, inner_args), scale = args
        inner, keep = _function(osim, inner_kind, inner_args)
        inner.thisown = False  # the MultiplierFunction owns (and frees) its inner function
        return osim.MultiplierFunction(inner, scale), keep
    raise ValueError(kind)


def _function_reply(osim: Any, kind: str, args: tuple, xs: np.ndarray) -> np.ndarray:
    fn, _keep = _function(osim, kind, args)
    d1, d2 = osim.StdVectorInt([0]), osim.StdVectorInt([0, 0])
    rows = []
    for x in xs:
        xv = osim.Vector(1, float(x))
        rows.append([fn.calcValue(xv), fn.calcDerivative(d1, xv), fn.calcDerivative(d2, xv)])
    return np.array(rows)


def main(request_file: str, reply_file: str) -> None:
    import opensim as osim

    osim.Logger.setLevelString("error")
    osim.Logger.removeFileSink()
    request = pickle.loads(Path(request_file).read_bytes())
    reply = {
        "models": [_model_reply(osim, spec) for spec in request.get("models", [])],
        "functions": [_function_reply(osim, *f) for f in request.get("functions", [])],
    }
    Path(reply_file).write_bytes(pickle.dumps(reply))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
