"""Human inverse dynamics against OpenSim's InverseDynamicsTool, same case, same run.

The headline ratio compares the ID computation of the Gait10dof18musc setup with the model
already read on both sides (OpenSim: ``tool.setModel(model)`` then ``tool.run()``, which also
builds its system; exo-pin: ``run_inverse_dynamics(setup, hm)`` and the ``.sto``): read the
motion and the ground reactions, pad and low-pass the coordinates, fit the splines, compute the
generalized forces at every frame, write the result. Rows also give both sides' whole setup
including reading the ``.osim``. Skipped when the shared data or the ``opensim`` wheel are
absent.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from exo_pin.human.id_setup import read_setup
from exo_pin.human.id_tool import run_inverse_dynamics
from exo_pin.human.osim import load_osim
from exo_pin.human.storage import write_storage

from .bench_kinematics import median_time

Row = tuple[str, float, str]

SETUP = (
    Path(__file__).resolve().parents[2]
    / "shared"
    / "data"
    / "opensim"
    / "Gait10dof18musc"
    / "ID"
    / "walk_Setup_ID.xml"
)


@contextlib.contextmanager
def _in(folder: Path):
    here = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(here)


def run() -> list[Row]:
    if not SETUP.exists():
        print(f"(bench_human skipped: {SETUP} not found)")
        return []
    try:
        import opensim as osim
    except ImportError:
        print("(bench_human skipped: the opensim wheel is not installed)")
        return []
    osim.Logger.setLevelString("error")
    osim.Logger.removeFileSink()  # no opensim.log in the working folder
    out = Path(tempfile.mkdtemp(prefix="exo_pin_bench_id_"))

    def exo_pin_whole() -> None:
        setup = read_setup(SETUP)
        result = run_inverse_dynamics(setup, load_osim(setup.model_file))
        write_storage(out / "exo.sto", "ID", result.labels, result.times, result.forces)

    def opensim_run(model: object = None) -> None:
        with _in(SETUP.parent):  # OpenSim reads model_file relative to the working folder
            tool = osim.InverseDynamicsTool(str(SETUP))
            if model is not None:
                tool.setModel(model)
            tool.setResultsDir(str(out))
            tool.run()

    setup = read_setup(SETUP)
    hm = load_osim(setup.model_file)
    model = osim.Model(str(setup.model_file))

    def exo_pin_run() -> None:
        result = run_inverse_dynamics(setup, hm)
        write_storage(out / "exo.sto", "ID", result.labels, result.times, result.forces)

    frames = run_inverse_dynamics(setup, hm).times.size
    t_exo = median_time(exo_pin_run, repeats=7)
    t_osim = median_time(lambda: opensim_run(model), repeats=7)
    t_exo_whole = median_time(exo_pin_whole, repeats=7)
    t_osim_whole = median_time(opensim_run, repeats=7)
    print(
        "inverse dynamics vs OpenSim InverseDynamicsTool (Gait10dof18musc, same run): "
        f"{t_osim / t_exo:.1f}× faster",
        flush=True,
    )
    whole = "whole setup incl. reading the .osim"
    return [
        ("human ID, exo-pin (filter, splines, loads, ID, .sto)", frames / t_exo, "frames/s"),
        ("human ID, OpenSim InverseDynamicsTool.run (model set)", frames / t_osim, "frames/s"),
        ("human ID, exo-pin speed-up over OpenSim (model read once)", t_osim / t_exo, "×"),
        (f"human ID, exo-pin {whole}", frames / t_exo_whole, "frames/s"),
        (f"human ID, OpenSim {whole}", frames / t_osim_whole, "frames/s"),
        ("human ID, exo-pin speed-up over OpenSim (whole setup)", t_osim_whole / t_exo_whole, "×"),
    ]
