"""Matplotlib figures of the study (Figs. 5–8, 12–13). Imports matplotlib only when called.

Each ``*_figure`` function returns a matplotlib ``Figure`` on its own Agg canvas (no pyplot
state, no global backend switch, so notebooks keep their backend); each ``plot_*`` function
writes that figure to a PNG and returns the path. Axes carry units and the study's figure
numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..figures import Margins, constrained_figure, grid_figure, save_png

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..dynamics.leg_torques import TorqueResult
    from ..mechanism.kinematics import LegPose
    from ..mechanism.workspace import WorkspaceResult

__all__ = [
    "ObjectiveCurve",
    "TorqueCurves",
    "angle_relations_figure",
    "objective_curve_figure",
    "plot_angle_relations",
    "plot_objective_curve",
    "plot_spring",
    "plot_torques",
    "plot_workspace",
    "spring_figure",
    "torques_figure",
    "workspace_figure",
]


def angle_relations_figure(pose: LegPose, title: str = "") -> Figure:
    """``α``, ``β``, ``β1`` against the knee angle ``θ3`` (the study's Figs. 5–7)."""
    knee = np.degrees(pose.theta_rad[..., 2]).reshape(-1)
    fig, axes = grid_figure((12, 3.6), 1, 3, margins=Margins(top=0.55 if title else 0.35))
    for ax, values, name, fig_no in zip(
        axes,
        (pose.alpha_rad, pose.beta_rad, pose.beta1_rad),
        ("α", "β", "β1"),
        (5, 6, 7),
        strict=True,
    ):
        ax.plot(knee, np.degrees(np.asarray(values).reshape(-1)), ".-", ms=3, lw=1)
        ax.set_xlabel("knee angle θ3 [deg]")
        ax.set_ylabel(f"{name} [deg]")
        ax.set_title(f"Fig. {fig_no}: knee and {name}")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def workspace_figure(result: WorkspaceResult) -> Figure:
    """The spring compression ``x`` over ``(θ2, θ3)`` at three waist angles (the study's Fig. 8)."""
    a1, a2, a3 = result.axes_deg[:3]
    picks = sorted({0, a1.size // 2, a1.size - 1})
    x_mm = result.compression_m * 1000
    vmin, vmax = np.nanmin(x_mm), np.nanmax(x_mm)
    fig = constrained_figure((4.2 * len(picks), 3.8))
    axes = fig.subplots(1, len(picks))
    axes = np.atleast_1d(axes)
    im = None
    for ax, i in zip(axes, picks, strict=True):
        im = ax.pcolormesh(
            a2, a3, x_mm[i].T, shading="nearest", vmin=vmin, vmax=vmax, cmap="viridis"
        )
        out = ~result.in_stroke[i].T & result.closes[i].T
        if out.any():
            ax.contourf(
                a2, a3, out.astype(float), levels=[0.5, 1.5], colors="none", hatches=["///"]
            )
        ax.set_xlabel("hip θ2 [deg]")
        ax.set_ylabel("knee θ3 [deg]")
        ax.set_title(f"θ1 = {a1[i]:.0f}°")
    if im is not None:
        fig.colorbar(im, ax=list(axes), label="spring compression x = L_ref − L [mm]")
    fig.suptitle(
        f"Fig. 8: workspace of the spring deformation (x in [{vmin:.1f}, {vmax:.1f}] mm; "
        "hatched: CS outside its stroke; x does not depend on θ4)"
    )
    return fig


@dataclass(frozen=True)
class TorqueCurves:
    """What :func:`torques_figure` and :func:`spring_figure` draw of a torque study: plain
    arrays, so that it pickles without the dynamics (the figure worker draws from it).

    Attributes:
        time_s: the samples' times [s]; ``tau_Nm``, ``tau_nospring_Nm``: ``(N, 4)`` [N·m].
        spring_force_N, spring_compression_m, spring_slack: the CS over the cycle.
        k_N_per_mm, F0_N: the spring's stiffness and preload.
    """

    time_s: NDArray[np.float64]
    tau_Nm: NDArray[np.float64]
    tau_nospring_Nm: NDArray[np.float64]
    spring_force_N: NDArray[np.float64]
    spring_compression_m: NDArray[np.float64]
    spring_slack: NDArray[np.bool_]
    k_N_per_mm: float
    F0_N: float

    @classmethod
    def of(cls, result: TorqueResult | TorqueCurves) -> TorqueCurves:
        """The curves of ``result`` (``result`` itself if it is curves already)."""
        if isinstance(result, TorqueCurves):
            return result
        return cls(
            time_s=result.trajectory.time_s,
            tau_Nm=result.tau_Nm,
            tau_nospring_Nm=result.tau_nospring_Nm,
            spring_force_N=result.spring_force_N,
            spring_compression_m=result.spring_compression_m,
            spring_slack=result.spring_slack,
            k_N_per_mm=float(result.spring.k_N_per_mm),
            F0_N=float(result.spring.F0_N),
        )


def torques_figure(result: TorqueResult | TorqueCurves, title: str = "") -> Figure:
    """Human-joint torques over the cycle with and without the spring (the study's Fig. 12)."""
    result = TorqueCurves.of(result)
    t = result.time_s
    fig, axes = grid_figure((8, 9), 4, 1, sharex=True, margins=Margins(hspace=0.2))
    for i, (ax, name) in enumerate(
        zip(axes, ("waist τ1", "hip τ2", "knee τ3", "ankle τ4"), strict=True)
    ):
        ax.plot(t, result.tau_nospring_Nm[:, i], "--", color="0.45", label="without spring")
        ax.plot(
            t,
            result.tau_Nm[:, i],
            color="C0",
            label=f"with spring (k = {result.k_N_per_mm:g} N/mm)",
        )
        ax.set_ylabel(f"{name} [N·m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time from heel strike [s]")
    fig.suptitle(title or "Fig. 12: driving torques over the gait cycle")
    return fig


def spring_figure(result: TorqueResult | TorqueCurves, title: str = "") -> Figure:
    """Spring force and compression over the cycle (the study's Fig. 13)."""
    result = TorqueCurves.of(result)
    t = result.time_s
    fig, (a1, a2) = grid_figure((8, 5.5), 2, 1, sharex=True, margins=Margins(hspace=0.2))
    a1.plot(t, result.spring_force_N, color="C3")
    if result.spring_slack.any():
        a1.plot(
            t[result.spring_slack],
            result.spring_force_N[result.spring_slack],
            "x",
            color="k",
            label="slack (compression-only)",
        )
        a1.legend(fontsize=8)
    a1.set_ylabel("spring force F [N]")
    a1.grid(alpha=0.3)
    a2.plot(t, result.spring_compression_m * 1000, color="C2")
    a2.set_ylabel("compression x = L_ref − L [mm]")
    a2.set_xlabel("time from heel strike [s]")
    a2.grid(alpha=0.3)
    fig.suptitle(
        title
        or f"Fig. 13: CS spring over the gait (k = {result.k_N_per_mm:g} N/mm, "
        f"F0 = {result.F0_N:g} N)"
    )
    return fig


@dataclass(frozen=True)
class ObjectiveCurve:
    """A design objective against the stiffness, with its optimum and the study's values.

    Attributes:
        k_N_per_mm: the stiffnesses [N/mm]; ``values``: the objective there.
        objective, unit: the objective's name and unit.
        k_opt_N_per_mm, value_opt: the optimum.
        study_points: label → ``(k [N/mm], value)`` of points to mark.
        F0_N: the preload of the curve [N].
        values_no_preload: the objective at ``F0 = 0``, if drawn as well.
    """

    k_N_per_mm: NDArray[np.float64]
    values: NDArray[np.float64]
    objective: str
    unit: str
    k_opt_N_per_mm: float
    value_opt: float
    study_points: dict[str, tuple[float, float]]
    F0_N: float
    values_no_preload: NDArray[np.float64] | None = None


def objective_curve_figure(curve: ObjectiveCurve) -> Figure:
    """The design objective against the stiffness, with the optimum and the study's values."""
    c = curve
    fig = constrained_figure((7, 4.2))
    ax = fig.subplots()
    ax.plot(c.k_N_per_mm, c.values, color="C0", label=f"{c.objective} at F0 = {c.F0_N:.1f} N")
    if c.values_no_preload is not None and c.F0_N != 0:
        label = f"{c.objective} at F0 = 0"
        ax.plot(c.k_N_per_mm, c.values_no_preload, "--", color="0.5", label=label)
    ax.plot(
        [c.k_opt_N_per_mm],
        [c.value_opt],
        "o",
        color="C3",
        ms=8,
        label=f"optimum k = {c.k_opt_N_per_mm:.3f} N/mm",
    )
    for i, (label, (k, v)) in enumerate(c.study_points.items()):
        ax.plot([k], [v], "s", color=f"C{i + 1}", ms=7, label=label)
    ax.set_xlabel("CS stiffness k [N/mm]")
    ax.set_ylabel(f"{c.objective} [{c.unit}]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Spring design: the wearer's objective against the stiffness")
    return fig


def plot_angle_relations(pose: LegPose, path: str | Path, title: str = "") -> Path:
    """Write :func:`angle_relations_figure` to ``path`` (PNG)."""
    return save_png(angle_relations_figure(pose, title), path)


def plot_workspace(result: WorkspaceResult, path: str | Path) -> Path:
    """Write :func:`workspace_figure` to ``path`` (PNG)."""
    return save_png(workspace_figure(result), path)


def plot_torques(result: TorqueResult | TorqueCurves, path: str | Path, title: str = "") -> Path:
    """Write :func:`torques_figure` to ``path`` (PNG)."""
    return save_png(torques_figure(result, title), path)


def plot_spring(result: TorqueResult | TorqueCurves, path: str | Path, title: str = "") -> Path:
    """Write :func:`spring_figure` to ``path`` (PNG)."""
    return save_png(spring_figure(result, title), path)


def plot_objective_curve(curve: ObjectiveCurve, path: str | Path) -> Path:
    """Write :func:`objective_curve_figure` to ``path`` (PNG)."""
    return save_png(objective_curve_figure(curve), path)
