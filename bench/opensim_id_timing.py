"""OpenSim's InverseDynamicsTool timed in its own interpreter (driven by ``bench_human``).

The ``opensim`` wheel and the ``casadi`` wheel ship different builds of ``libcasadi``, and
``make bench`` imports casadi first, so OpenSim runs here, in a fresh process that imports
neither casadi nor exo_pin. Usage: ``python opensim_id_timing.py SETUP OUT_DIR``; then, per line
read on stdin, ``model_set`` (the model already read: ``tool.setModel``) or ``whole`` (the tool
reads the ``.osim`` too) runs the tool once and prints ``elapsed <wall time [s]>`` (OpenSim
prints to stdout too); ``quit`` ends. Driving it one run at a time lets the bench alternate
OpenSim and exo-pin runs, so that both see the same machine load.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path


def main(setup: Path, out: Path) -> None:
    import opensim as osim

    osim.Logger.setLevelString("error")
    osim.Logger.removeFileSink()
    os.chdir(setup.parent)  # OpenSim reads model_file relative to the working folder
    model = osim.Model(osim.InverseDynamicsTool(str(setup)).getModelFileName())
    print("ready", flush=True)
    for line in sys.stdin:
        command = line.strip()
        if command == "quit":
            return
        t0 = time.perf_counter()
        tool = osim.InverseDynamicsTool(str(setup))
        if command == "model_set":
            tool.setModel(model)
        tool.setResultsDir(str(out))
        tool.run()
        print(f"elapsed {time.perf_counter() - t0!r}", flush=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve())
