"""A walking trial for the wearer study: the ID tool's motion and ground loads, frame by frame.

The wearer study runs on exactly the frames, filtered coordinates, spline derivatives and ground
loads that ``exo-pin id`` (OpenSim's InverseDynamicsTool) uses, so condition (a) *is* that tool's
result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import WearerError
from ..human.id_setup import IDSetup, read_setup
from ..human.id_tool import InverseDynamicsResult, _point_loads, run_inverse_dynamics
from ..human.osim import HumanModel, PointLoad, load_osim

__all__ = ["WearerTrial", "load_trial"]


@dataclass(frozen=True)
class WearerTrial:
    """The wearer's motion and measured ground loads on the ID tool's frames.

    Attributes:
        human: the wearer's model.
        id_result: the unassisted inverse dynamics (condition (a) without load).
        loads: per frame, the measured ground loads as PointLoads in ground.
        source: the motion file's name.
    """

    human: HumanModel
    id_result: InverseDynamicsResult
    loads: list[tuple[PointLoad, ...]]
    source: str

    @property
    def time_s(self) -> NDArray[np.float64]:
        return self.id_result.times

    @property
    def q(self) -> NDArray[np.float64]:
        return self.id_result.q

    @property
    def v(self) -> NDArray[np.float64]:
        return self.id_result.qd

    @property
    def a(self) -> NDArray[np.float64]:
        return self.id_result.qdd


def load_trial(setup: IDSetup | str | Path, human: HumanModel | None = None) -> WearerTrial:
    """Read an ID setup (or take one), run the ID tool's steps and keep the per-frame loads.

    Raises:
        WearerError: the setup has no ground reactions (the wearer study needs them).
    """
    s = read_setup(setup) if not isinstance(setup, IDSetup) else setup
    if s.external_loads_file is None:
        raise WearerError(
            f"{s.path or s.coordinates_file}: no external loads: the wearer study needs the "
            "measured ground reactions",
            hint="give the ground reactions (an ExternalLoads .xml, or a setup that names one)",
            options=("external_loads",),
        )
    hm = (
        human if human is not None else load_osim(s.model_file, s.forces_to_exclude or ("Muscles",))
    )
    result = run_inverse_dynamics(s, hm)
    from ..human.external_loads import read_loads

    workdir = s.path.parent if s.path is not None else None
    ext = read_loads(s.external_loads_file, workdir)
    gt0, gt1 = float(ext.data.time[0]), float(ext.data.time[-1])
    t0, t1 = float(result.times[0]), float(result.times[-1])
    slack = 1e-6 * max(1.0, abs(gt0), abs(gt1))
    if t0 < gt0 - slack or t1 > gt1 + slack:
        raise WearerError(
            f"the motion's frames [{t0:.4f}, {t1:.4f}] s leave the force plates' time range "
            f"[{gt0:.4f}, {gt1:.4f}] s of {Path(s.external_loads_file).name}",
            hint="trim the time range to the ground reactions' span",
            options=("time_range",),
        )
    loads = _point_loads(ext, hm, result.times, result.q)
    return WearerTrial(hm, result, loads, Path(s.coordinates_file).name)
