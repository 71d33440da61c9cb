"""The links study: loads, stresses, buckling and deflection of the rear chain over a gait
cycle, and the flexible-versus-rigid check; what ``exo-pin links`` reports (its summary, the
typed ``links.json``, in :mod:`.summary`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..study.torques import JOINTS, TorqueStudy
from .coupling import FLEXIBLE_LINKS, FlexibleResult, chain_system, flexible_torques
from .flexible import fe_frequencies_hz
from .loads import LINK_NAMES, link_loads
from .profiles import DEFAULT_STATIONS, LinkProfiles, check_stations, link_profiles
from .sections import TubeSection, critical_load_N, extreme_fibre_stress_Pa
from .summary import (
    FlexibleModes,
    FlexibleVsRigid,
    LinksSummary,
    LinkSummary,
    StaticDeflection,
    TubeScanRow,
    format_summary,
)

__all__ = [
    "CSV_COLUMNS",
    "DEFAULT_STATIONS",
    "LinksStudy",
    "csv_rows",
    "format_summary",
    "run_links_study",
    "tube_scan",
]

CSV_COLUMNS = ("time_s", "link", "station_m", "N_N", "V_N", "M_Nm", "stress_Pa")


@dataclass(frozen=True)
class LinksStudy(LinkProfiles):
    """Everything ``exo-pin links`` reports: the links' profiles (:class:`LinkProfiles`: the
    tube, each link's loads, ``N``, ``V``, ``M`` and the stress over the samples), and

    Attributes:
        torques: the rigid torque study it starts from (same samples as ``exo-pin torques``).
        flexible: the flexible ``l4``/``l5`` against the rigid chain.
        summary: the numbers of ``links.json`` (:meth:`LinksSummary.record` is the file).
    """

    torques: TorqueStudy
    flexible: FlexibleResult
    summary: LinksSummary


def _link_summary(study: LinkProfiles, flexible: FlexibleResult, link: str) -> LinkSummary:
    strength = study.strength(link)
    if link not in FLEXIBLE_LINKS:
        # piston and mouth: stations 1 and 2 of both CS members
        return LinkSummary(strength, min_slide_overlap_m=study.min_slide_overlap_m(link))
    t = study.loads[link].time_s
    k = study.worst_instant(link)
    x, w = study.static_deflection(link, k)
    j = int(np.argmax(np.abs(w)))
    x_all, w_all = study.static_deflection(link)
    i_c, j_c = np.unravel_index(int(np.argmax(np.abs(w_all))), w_all.shape)
    resp = flexible.responses[link]
    peak_dyn, t_dyn, x_dyn = resp.peak()
    beam = resp.beam
    return LinkSummary(
        strength,
        deflection_worst_instant=StaticDeflection(float(w[j]), float(t[k]), float(x[j])),
        deflection_over_cycle=StaticDeflection(
            float(w_all[i_c, j_c]), float(t[i_c]), float(x_all[j_c])
        ),
        flexible=FlexibleModes(
            frequencies_hz=tuple(float(v) for v in beam.frequencies_hz),
            frequencies_fe_hz=tuple(float(v) for v in fe_frequencies_hz(beam)),
            peak_dynamic_deflection_m=peak_dyn,
            peak_dynamic_deflection_time_s=t_dyn,
            peak_dynamic_deflection_station_m=x_dyn,
            mass_per_length_kg_m=beam.mass_per_length_kg_m,
            damping_ratio=beam.damping_ratio,
        ),
    )


def tube_scan(
    study: LinkProfiles,
    ts: TorqueStudy,
    outer_diameters_mm: tuple[float, ...] = (30, 20, 15, 10, 8, 6, 5, 4),
) -> tuple[TubeScanRow, ...]:
    """The flexible-versus-rigid torque change and the rigid strength for other tubes, the
    links' loads ``study`` taken from the torque study ``ts``.

    The wall stays the section's, or ``D/2`` (a solid bar) where the tube is thinner.
    """
    system = chain_system(ts.mech, ts.result)
    rows = []
    for d in outer_diameters_mm:
        sec = study.section.with_changes(
            outer_diameter_mm=float(d), wall_mm=min(study.section.wall_mm, d / 2)
        )
        flex = flexible_torques(
            ts.mech, ts.result, study.loads, sec, ts.gait.fit.period_s, system=system
        )
        sig = max(
            float(np.max(np.abs(extreme_fibre_stress_Pa(sec, study.N_N[k], study.M_Nm[k]))))
            for k in FLEXIBLE_LINKS
        )
        rows.append(
            TubeScanRow(
                outer_diameter_mm=float(d),
                wall_mm=sec.wall_mm,
                first_frequency_l4_hz=float(flex.responses["l4"].beam.frequencies_hz[0]),
                first_frequency_l5_hz=float(flex.responses["l5"].beam.frequencies_hz[0]),
                torque_change_pct=tuple(float(v) for v in flex.peak_change_pct()),
                peak_dynamic_deflection_m=max(r.peak()[0] for r in flex.responses.values()),
                safety_factor_yield_l4_l5=sec.yield_Pa / sig,
                buckling_margin_l4_l5=min(
                    (
                        critical_load_N(sec, study.loads[k].length_m) / -float(np.min(study.N_N[k]))
                        for k in FLEXIBLE_LINKS
                        if np.min(study.N_N[k]) < 0
                    ),
                    default=None,
                ),
            )
        )
    return tuple(rows)


def run_links_study(
    torques: TorqueStudy,
    section: TubeSection,
    *,
    n_stations: int = DEFAULT_STATIONS,
    n_modes: int = 3,
    scan: bool = True,
) -> LinksStudy:
    """Loads, stresses and deflections of the rear chain, the flexible check, and their
    summary (``links.json``: :attr:`LinksStudy.summary`, with the self-checks).

    Raises:
        ExoPinError: fewer than 21 stations, or the links cannot be evaluated (see
            :func:`exo_pin.links.loads.link_loads`).
    """
    from ..mechanism.closure import worst_loop_residual
    from ..selfcheck import loop_residual_check
    from .checks import links_checks

    check_stations(n_stations)
    p = link_profiles(link_loads(torques.mech, torques.result), section, n_stations)
    flex = flexible_torques(
        torques.mech, torques.result, p.loads, section, torques.gait.fit.period_s, n_modes=n_modes
    )
    q = torques.result.motion.q
    checks = [loop_residual_check(worst_loop_residual(torques.mech, q), q.shape[0])]
    summary = LinksSummary(
        section=section,
        n_samples=int(torques.result.trajectory.time_s.size),
        n_stations=n_stations,
        links={k: _link_summary(p, flex, k) for k in LINK_NAMES},
        flexible_vs_rigid=FlexibleVsRigid(
            links=tuple(FLEXIBLE_LINKS),
            n_modes=n_modes,
            torque_change_peak_Nm=dict(
                zip(JOINTS, map(float, np.max(np.abs(flex.tau_change_Nm), axis=0)), strict=True)
            ),
            torque_change_pct_of_peak=dict(
                zip(JOINTS, map(float, flex.peak_change_pct()), strict=True)
            ),
            knee_pin_force_change_peak_N=float(
                np.max(np.linalg.norm(flex.knee_pin_force_change_N, axis=1))
            ),
        ),
        gait_period_s=float(torques.gait.fit.period_s),
        tube_scan=tube_scan(p, torques) if scan else None,
        gait=torques.gait,
        spring=torques.result.spring,
        self_checks=(*checks, *links_checks(p)),
    )
    return LinksStudy(
        p.section, p.loads, p.station_m, p.N_N, p.V_N, p.M_Nm, p.stress_Pa,
        torques=torques, flexible=flex, summary=summary,
    )  # fmt: skip


def csv_rows(study: LinksStudy) -> tuple[NDArray[np.float64], list[str]]:
    """``links.csv``: numeric columns ``(rows, 6)`` (all but ``link``) and the ``link`` names.

    One row per sample × link × station, samples outermost.
    """
    t = study.torques.result.trajectory.time_s
    blocks, names = [], []
    for i, ti in enumerate(t):
        for k in LINK_NAMES:
            s = study.station_m[k]
            blocks.append(
                np.column_stack(
                    [
                        np.full(s.size, ti),
                        s,
                        study.N_N[k][i],
                        study.V_N[k][i],
                        study.M_Nm[k][i],
                        study.stress_Pa[k][i],
                    ]
                )
            )
            names += [k] * s.size
    return np.vstack(blocks), names
