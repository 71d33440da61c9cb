"""Figure of the Fourier fit against the measured gait (the study's Fig. 11).

matplotlib is imported inside the function and drawn with the Agg canvas (no display, no
global backend switch), so importing this module costs nothing.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..figures import Margins, grid_figure, save_png
from .cycle import GaitCycle
from .fourier import GaitFit, cycle_samples
from .trial import JOINT_LABELS, GaitTrial

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["fit_figure", "plot_fit"]


def plot_fit(
    trial: GaitTrial,
    cycle: GaitCycle,
    fit: GaitFit,
    path: str | Path,
    *,
    title: str | None = None,
    dpi: int = 120,
) -> Path:
    """Write :func:`fit_figure` to ``path`` (PNG; its folder must exist) at ``dpi``."""
    return save_png(fit_figure(trial, cycle, fit, title=title), path, dpi)


def fit_figure(
    trial: GaitTrial, cycle: GaitCycle, fit: GaitFit, *, title: str | None = None
) -> Figure:
    """The four joints' samples and fits over one cycle.

    Each panel shows the cycle's samples [deg], their ±1 SD band when the source has one
    (normative curves), the fitted eq. 21 [deg], and the order and RMSE in its title.

    Args:
        trial: the measured gait.
        cycle: the cycle fitted.
        fit: the fit.
        title: the figure's title (default: the file name and side).
    """
    t, y = cycle_samples(trial, cycle)
    t_dense = np.linspace(0.0, cycle.period_s, 400)
    theta, _, _ = fit.evaluate(t_dense)
    sd = None
    if trial.angles_sd_rad is not None:
        tol = 1e-9 * max(1.0, abs(cycle.end_s))
        inside = (trial.time_s >= cycle.start_s - tol) & (trial.time_s <= cycle.end_s + tol)
        sd = trial.angles_sd_rad[inside]

    fig, axes = grid_figure((8.0, 9.0), 4, 1, sharex=True, margins=Margins(hspace=0.3))
    for j, ax in enumerate(axes):
        data_deg = np.degrees(y[:, j])
        if sd is not None:
            band = np.degrees(sd[:, j])
            ax.fill_between(t, data_deg - band, data_deg + band, color="0.85", label="data ± 1 SD")
        ax.plot(t, data_deg, "o", ms=3, color="0.25", label="data")
        ax.plot(t_dense, np.degrees(theta[:, j]), "-", color="C3", lw=1.5, label="Fourier fit")
        ax.set_ylabel(f"{JOINT_LABELS[j]} [deg]")
        ax.set_title(
            f"{JOINT_LABELS[j]}: n = {fit.orders[j]}, RMSE {fit.rmse_deg[j]:.2f}°, "
            f"max {fit.max_error_deg[j]:.2f}°, R² {fit.r2[j]:.4f}",
            fontsize=9,
            loc="left",
        )
        ax.grid(True, lw=0.4, alpha=0.6)
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel(
        f"time from heel strike [s] (cycle {cycle.start_s:.3f}–{cycle.end_s:.3f} s, "
        f"T = {cycle.period_s:.3f} s)"
    )
    fig.suptitle(title or f"{Path(trial.source).name}, side {trial.side}: eq. 21 fit")
    return fig
