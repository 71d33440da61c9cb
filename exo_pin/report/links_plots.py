"""Figures of the links study: the load envelope along a link and the deflection at the worst
instant. Imports matplotlib only when called."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..figures import constrained_figure, save_png

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..links.profiles import LinkProfiles
    from ..links.study import LinksStudy

__all__ = ["deflection_figure", "envelope_figure", "plot_deflection", "plot_envelope"]


def envelope_figure(study: LinkProfiles, link: str = "l4") -> Figure:
    """``N``, ``V``, ``M`` along a link: the band over the cycle, the worst instant drawn and
    each quantity's peak marked (the study's force cloud over ``l4``)."""
    ld = study.loads[link]
    s_mm = study.station_m[link] * 1000
    k = study.worst_instant(link)
    t = ld.time_s
    fig = constrained_figure((12, 3.8))
    axes = fig.subplots(1, 3)
    for ax, (values, name, unit) in zip(
        axes,
        (
            (study.N_N[link], "N (axial, + tension)", "N"),
            (study.V_N[link], "V (shear)", "N"),
            (study.M_Nm[link], "M (bending)", "N·m"),
        ),
        strict=True,
    ):
        ax.fill_between(
            s_mm, values.min(axis=0), values.max(axis=0), alpha=0.3, label="band over the cycle"
        )
        ax.plot(s_mm, values[k], "C3", label=f"worst instant t = {t[k]:.3f} s")
        i, j = np.unravel_index(int(np.argmax(np.abs(values))), values.shape)
        ax.plot(
            s_mm[j],
            values[i, j],
            "kv",
            label=f"peak {values[i, j]:.3g} {unit} at " f"t = {t[i]:.3f} s",
        )
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_xlabel(f"station from {ld.first_end} to {ld.second_end} [mm]")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(fontsize=7)
    fig.suptitle(
        f"loads along {link} over the gait cycle (rigid bodies; worst instant = " "largest stress)"
    )
    return fig


def deflection_figure(study: LinksStudy) -> Figure:
    """Elastic deflection of ``l4`` and ``l5`` at each one's worst instant: the static
    Euler–Bernoulli shape and the flexible (modal, dynamic) shape at that instant."""
    fig = constrained_figure((10, 3.8))
    axes = fig.subplots(1, 2)
    for ax, link in zip(axes, ("l4", "l5"), strict=True):
        k = study.worst_instant(link)
        x, w = study.static_deflection(link, k)
        resp = study.flexible.responses[link]
        wd = resp.deflection_m(x)[k]
        ld = study.loads[link]
        ax.plot(x * 1000, w * 1e6, label="static, Euler–Bernoulli (pinned–pinned)")
        ax.plot(x * 1000, wd * 1e6, "--", label=f"dynamic, {resp.beam.n_modes} modes")
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_xlabel(f"station from {ld.first_end} to {ld.second_end} [mm]")
        ax.set_ylabel("deflection along n [µm]")
        ax.set_title(f"{link} at t = {ld.time_s[k]:.3f} s")
        ax.legend(fontsize=7)
    sec = study.section
    fig.suptitle(
        f"deflection at the worst instant, tube {sec.outer_diameter_mm:g} × "
        f"{sec.wall_mm:g} mm, E = {sec.E_GPa:g} GPa"
    )
    return fig


def plot_envelope(study: LinkProfiles, path: str | Path, link: str = "l4") -> Path:
    return save_png(envelope_figure(study, link), path)


def plot_deflection(study: LinksStudy, path: str | Path) -> Path:
    return save_png(deflection_figure(study), path)
