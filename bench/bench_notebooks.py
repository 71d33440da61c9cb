"""Wall time of each notebook executed headless (``make bench``; the tests only run them)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import nbclient
import nbformat

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"


def run() -> list[tuple[str, float, str]]:
    import os

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["EXO_PIN_RESULTS"] = tmp
        for path in sorted(NOTEBOOK_DIR.glob("*.ipynb")):
            nb = nbformat.read(path, as_version=4)
            client = nbclient.NotebookClient(
                nb,
                kernel_name="python3",
                timeout=300,
                resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
            )
            t0 = time.perf_counter()
            client.execute()
            rows.append(
                (f"notebook {path.name} (kernel start included)", time.perf_counter() - t0, "s")
            )
    return rows
