"""Loads along the rear chain's links with the device on the wearer (a moving base).

On the wearer the rear chain hangs from the trunk, which moves in 3-D: each link's acceleration
field comes from the combined model's motion (:func:`exo_pin.wearer.motion.follow`). It is still
affine along the link's axis ``e`` (rigid body), ``a(x) = a(0) + x·(α × e + ω × (ω × e))``, with
the 3-D ``ω`` and ``α`` of the link; its components in the device plane (the trunk's x–y axes, x
forward, y up) give the distributed load ``q(x) = μ·(g − a(x))`` of
:class:`exo_pin.links.loads.LinkLoads`. The point forces are the in-plane pin reactions ``λ`` of
:func:`exo_pin.wearer.inverse.wearer_moments` (on the device side), the spring force, and the
joint wrenches that Pinocchio's RNEA transmits into the rear chain with ``λ`` applied.

Conventions are those of :mod:`exo_pin.links.loads` in the device plane: ``n = rot90(e)``, ``M``
about the plane's normal (the trunk's ``+z``, lateral). Gravity is folded into the accelerations
(``LinkLoads.gravity_m_s2 = 0``; ``com_acc_m_s2`` holds ``a_G − g``), because the device plane
tilts with the trunk. The out-of-plane loads (the trunk's roll and yaw carried by the hinges)
are not part of ``N``, ``V``, ``M``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..links.loads import LINK_LENGTH, LINK_NAMES, LinkLoads, point_loads
from ..links.profiles import PINNED_LINKS, LinkProfiles, check_stations, link_profiles
from ..links.sections import TubeSection
from ..numbers import fixed
from .device import WearerModel
from .inverse import WearerMoments
from .links_summary import (
    WearerLinksRun,
    WearerLinksSummary,
    WearerLinkSummary,
    wearer_link_summary,
)
from .motion import WearerMotion

if TYPE_CHECKING:
    from ..dynamics.spring import SpringLaw
    from ..selfcheck import Check
    from .fit import CSFit
    from .study import Condition
    from .trial import WearerTrial

__all__ = [
    "WearerLinksStudy",
    "links_run",
    "plot_wearer_deflection",
    "run_wearer_links",
    "stride_period",
    "summarise_wearer_links",
    "wearer_csv_rows",
    "wearer_link_loads",
]

_BODY = {"l4": "rear_hip", "l5": "rear_knee", "cs_cylinder": "cs_hinge", "cs_rod": "cs_slide"}


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def wearer_link_loads(
    wm: WearerModel, motion: WearerMotion, moments: WearerMoments, side: str
) -> dict[str, LinkLoads]:
    """The loads on one device leg's ``l4``, ``l5``, CS cylinder and rod at every frame.

    Raises:
        ExoPinError: the side has no device leg, or the CS rod and cylinder do not overlap at
            some frame (the slide's bearings are undefined), naming the time.
    """
    if side not in wm.legs:
        raise ExoPinError(f"no device leg on side {side!r}; the model has {sorted(wm.legs)}")
    model = wm.model
    leg = wm.legs[side]
    lengths = leg.lengths
    jid = {k: model.getJointId(f"{side}_{v}") for k, v in _BODY.items()}
    sides = list(wm.legs)
    col = 4 * sides.index(side)
    fr = leg.frames
    data = model.createData()
    g_world = np.asarray(model.gravity.linear, dtype=float)
    rec: dict[str, dict[str, list[Any]]] = {
        k: {f: [] for f in ("origin", "axis", "a0", "a1", "st", "pf", "aG", "omega", "alpha")}
        for k in LINK_NAMES
    }
    t = motion.time_s
    for i in range(t.size):
        q, v, a = motion.q[i], motion.v[i], motion.a[i]
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)
        Rb = np.asarray(data.oMf[wm.base_frame].rotation)

        def plane(x: NDArray[np.float64], Rb: NDArray[np.float64] = Rb) -> NDArray[np.float64]:
            return np.asarray(Rb.T @ x)[:2]

        lam = moments.pin_forces[i, col : col + 4]
        lam_w = {"knee": Rb[:, :2] @ lam[:2], "cs": Rb[:, :2] @ lam[2:]}
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        for key, frame in (("knee", fr["knee_device"]), ("cs", fr["cs_device"])):
            p = data.oMf[frame].translation
            j = model.frames[frame].parentJoint
            fext[j] = fext[j] + data.oMi[j].actInv(pin.Force(lam_w[key], np.cross(p, lam_w[key])))
        pin.rnea(model, data, q, v, a, pin.StdVec_Force(fext))
        wrench = {k: data.oMi[j].act(data.f[j]) for k, j in jid.items()}
        p_o = np.asarray(data.oMi[jid["l4"]].translation)
        p_a6 = np.asarray(data.oMi[jid["l5"]].translation)
        e_c = plane(np.asarray(data.oMi[jid["cs_cylinder"]].rotation[:, 0]))
        f_o = plane(wrench["l4"].linear)
        f_a6_l5 = plane(wrench["l5"].linear)
        f_a6_cyl = plane(wrench["cs_cylinder"].linear)
        fs = wrench["cs_rod"]
        f_slide = plane(fs.linear)
        length_cs = float(q[leg.q_idx[3]])
        m_a6 = float((np.asarray(fs.angular) - np.cross(p_a6, fs.linear)) @ Rb[:, 2])
        points = point_loads(
            lengths, length_cs, e_c, f_o, f_a6_l5, f_a6_cyl, lam[:2], lam[2:], f_slide, m_a6,
            where=f"side {side}, t = {fixed(t[i])} s:",
        )  # fmt: skip
        g = plane(g_world)
        for k in LINK_NAMES:
            j = jid[k]
            R = np.asarray(data.oMi[j].rotation)
            sign = -1.0 if k == "cs_rod" else 1.0
            e_loc = np.array([sign, 0.0, 0.0])
            vj, aj = data.v[j], data.a[j]
            w_loc, al_loc = np.asarray(vj.angular), np.asarray(aj.angular)
            a_origin = R @ (np.asarray(aj.linear) + np.cross(w_loc, vj.linear))
            a_slope = R @ (np.cross(al_loc, e_loc) + np.cross(w_loc, np.cross(w_loc, e_loc)))
            inertia = model.inertias[j]
            lever = np.asarray(inertia.lever)
            vg = np.asarray(vj.linear) + np.cross(w_loc, lever)
            a_g = R @ (np.asarray(aj.linear) + np.cross(al_loc, lever) + np.cross(w_loc, vg))
            mu = inertia.mass / lengths[LINK_LENGTH[k]]
            r = rec[k]
            r["origin"].append(plane(np.asarray(data.oMi[j].translation) - p_o))
            r["axis"].append(plane(R @ e_loc))
            r["a0"].append(mu * (g - plane(a_origin)))
            r["a1"].append(-mu * plane(a_slope))
            r["st"].append(np.array(points[k][0]))
            r["pf"].append(np.array(points[k][1]))
            r["aG"].append(plane(a_g) - g)
            r["omega"].append(float((R @ w_loc) @ Rb[:, 2]))
            r["alpha"].append(float((R @ al_loc) @ Rb[:, 2]))
    out = {}
    for k in LINK_NAMES:
        inertia = model.inertias[jid[k]]
        out[k] = LinkLoads.from_record(
            k, rec[k], lengths[LINK_LENGTH[k]], inertia.mass, inertia.inertia[2, 2], 0.0, t
        )
    return out


@dataclass(frozen=True)
class WearerLinksStudy(LinkProfiles):
    """One device leg's links on the wearer: the profiles (:class:`LinkProfiles`: the tube,
    each link's loads from :func:`wearer_link_loads`, ``N``, ``V``, ``M`` and the stress over
    the frames ``(T, S)``), and

    Attributes:
        side: the device leg.
        links: per link, its summary (strength, flexible check or slide overlap).
        stride_period_s: the gait cycle the modes are set against [s];
            ``stride_from_heel_strikes``: from two heel strikes (else the trial's span).
    """

    side: str
    links: Mapping[str, WearerLinkSummary]
    stride_period_s: float
    stride_from_heel_strikes: bool


def run_wearer_links(
    wm: WearerModel,
    motion: WearerMotion,
    moments: WearerMoments,
    section: TubeSection,
    side: str,
    *,
    stride_period_s: float | None = None,
    n_stations: int = 21,
    n_modes: int = 3,
) -> WearerLinksStudy:
    """Loads, stresses, buckling and quasi-static deflection of one leg's rear chain on the
    wearer, and its modes against the gait.

    Args:
        stride_period_s: the gait cycle (heel strike to heel strike); ``None`` takes the
            trial's span (a shorter period: the harmonics' ratio is then conservative).

    Raises:
        ExoPinError: fewer than 21 stations, or see :func:`wearer_link_loads`.
    """
    check_stations(n_stations)
    p = link_profiles(wearer_link_loads(wm, motion, moments, side), section, n_stations)
    t = motion.time_s
    stride = float(t[-1] - t[0]) if stride_period_s is None else stride_period_s
    return WearerLinksStudy(
        p.section, p.loads, p.station_m, p.N_N, p.V_N, p.M_Nm, p.stress_Pa, side=side,
        links={k: wearer_link_summary(p, k, n_modes, stride) for k in LINK_NAMES},
        stride_period_s=stride, stride_from_heel_strikes=stride_period_s is not None,
    )  # fmt: skip


def stride_period(trial: WearerTrial, side: str) -> float | None:
    """Heel strike to heel strike of ``side``'s foot in the trial [s] (the shortest), if it
    holds a full cycle."""
    for ev in trial.id_result.events:
        if ev.side == side and len(ev.heel_strikes) >= 2:
            return float(np.min(np.diff(ev.heel_strikes)))
    return None


def summarise_wearer_links(
    study: WearerLinksStudy,
    run: WearerLinksRun,
    spring: SpringLaw,
    self_checks: Sequence[Check],
) -> WearerLinksSummary:
    """One leg's ``links.json``: the study, the run it was computed in, the spring and the
    run's self-checks."""
    return WearerLinksSummary(
        side=study.side,
        n_samples=int(study.loads["l4"].time_s.size),
        n_stations=int(study.station_m["l4"].size),
        stride_period_s=study.stride_period_s,
        stride_from_heel_strikes=study.stride_from_heel_strikes,
        links=study.links,
        run=run,
        section=study.section,
        spring=spring,
        self_checks=tuple(self_checks),
    )


def links_run(
    setup: str,
    trial: WearerTrial,
    wm: WearerModel,
    condition: Condition,
    *,
    mount_file: str,
    device_file: str,
    fit: CSFit | None,
) -> WearerLinksRun:
    """The run of the wearer mode of ``exo-pin links``: the setup (as given), the trial, the
    model, the condition the links were computed in."""
    return WearerLinksRun(
        setup=setup, motion=trial.source, mount=mount_file, load_kg=wm.load_kg,
        device_file=device_file, device_mass_kg=wm.device_mass_kg, cs_fit=fit,
        condition=condition.name, loop_residual_m=condition.motion.residual_m,
    )  # fmt: skip


def wearer_csv_rows(study: WearerLinksStudy) -> tuple[NDArray[np.float64], list[str]]:
    """``links.csv``: numeric columns ``(rows, 6)`` (all but ``link``) and the ``link`` names,
    one row per frame × link × station, frames outermost."""
    t = study.loads["l4"].time_s
    blocks, names = [], []
    for i, ti in enumerate(t):
        for k in LINK_NAMES:
            s = study.station_m[k]
            cols = [study.N_N[k][i], study.V_N[k][i], study.M_Nm[k][i], study.stress_Pa[k][i]]
            blocks.append(np.column_stack([np.full(s.size, ti), s, *cols]))
            names += [k] * s.size
    return np.vstack(blocks), names


def plot_wearer_deflection(study: WearerLinksStudy, path: str | Path) -> Path:
    """The quasi-static deflection of ``l4`` and ``l5`` at each one's worst instant."""
    from ..figures import constrained_figure, save_png

    fig = constrained_figure((10, 3.8))
    for ax, link in zip(fig.subplots(1, 2), PINNED_LINKS, strict=True):
        k = study.worst_instant(link)
        x, w = study.static_deflection(link)
        ld = study.loads[link]
        ax.plot(x * 1000, w[k] * 1e6, label="quasi-static, Euler–Bernoulli (pinned–pinned)")
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_xlabel(f"station from {ld.first_end} to {ld.second_end} [mm]")
        ax.set_ylabel("deflection along n [µm]")
        ax.set_title(f"{link} (side {study.side}) at t = {ld.time_s[k]:.3f} s")
        ax.legend(fontsize=7)
    sec = study.section
    fig.suptitle(
        f"on the wearer: deflection at the worst instant, tube {sec.outer_diameter_mm:g} × "
        f"{sec.wall_mm:g} mm, E = {sec.E_GPa:g} GPa"
    )
    return save_png(fig, path)
