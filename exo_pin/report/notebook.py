"""The notebooks' shared setup: where their files go, and how a pyplot figure is shown.

Imports IPython and matplotlib only when :func:`show` is called (inside a notebook).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["RESULTS_ENV", "results_dir", "show"]

RESULTS_ENV = "EXO_PIN_RESULTS"
"""The environment variable that sends the notebooks' files elsewhere (the tests use it)."""


def results_dir(name: str) -> Path:
    """``results/<name>`` beside the notebook (git-ignored), or ``$EXO_PIN_RESULTS/<name>``.

    The folder is created if needed.
    """
    out = Path(os.environ.get(RESULTS_ENV, "results")) / name
    out.mkdir(parents=True, exist_ok=True)
    return out


def show(fig: Any) -> None:
    """Show a pyplot figure inline now and close it, so the inline backend does not show it a
    second time at the end of the cell."""
    import matplotlib.pyplot as plt
    from IPython.display import display

    display(fig)
    plt.close(fig)
