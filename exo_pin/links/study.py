"""The links study: loads, stresses, buckling and deflection of the rear chain over a gait
cycle, and the flexible-versus-rigid check; what ``exo-pin links`` reports."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError, ParameterError
from ..study.torques import JOINTS, TorqueStudy
from .coupling import FLEXIBLE_LINKS, FlexibleResult, chain_system, flexible_torques
from .flexible import fe_frequencies_hz
from .loads import LINK_NAMES, LinkLoads, link_loads
from .sections import (
    TubeSection,
    critical_load_N,
    extreme_fibre_stress_Pa,
    pinned_deflection_m,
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

DEFAULT_STATIONS = 21
CSV_COLUMNS = ("time_s", "link", "station_m", "N_N", "V_N", "M_Nm", "stress_Pa")
_FINE = 401  # stations of the deflection integration


@dataclass(frozen=True)
class LinksStudy:
    """Everything ``exo-pin links`` reports.

    Attributes:
        torques: the rigid torque study it starts from (same samples as ``exo-pin torques``).
        section: the tube of every link.
        loads: each link's loads.
        station_m: each link's stations.
        N_N, V_N, M_Nm, stress_Pa: per link ``(N_samples, S)``.
        flexible: the flexible ``l4``/``l5`` against the rigid chain.
        summary: the numbers of ``links.json``.
    """

    torques: TorqueStudy
    section: TubeSection
    loads: dict[str, LinkLoads]
    station_m: dict[str, NDArray[np.float64]]
    N_N: dict[str, NDArray[np.float64]]
    V_N: dict[str, NDArray[np.float64]]
    M_Nm: dict[str, NDArray[np.float64]]
    stress_Pa: dict[str, NDArray[np.float64]]
    flexible: FlexibleResult
    summary: dict[str, Any]

    def worst_instant(self, link: str) -> int:
        """The sample of the largest ``|σ|`` on the link."""
        return int(np.argmax(np.max(np.abs(self.stress_Pa[link]), axis=1)))

    def static_deflection(
        self, link: str, sample: int | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Stations ``(_FINE,)`` and the Euler–Bernoulli deflection along ``n`` at a sample [m]
        (``(_FINE,)``), or at every sample (``(N, _FINE)``) for ``sample=None``.

        Only for the pinned–pinned members ``l4`` and ``l5`` (the CS members sit in a slide).
        """
        if link not in FLEXIBLE_LINKS:
            raise ExoPinError(f"the deflection is computed for {list(FLEXIBLE_LINKS)}, not {link}")
        ld = self.loads[link]
        s = np.linspace(0, ld.length_m, _FINE)
        _, _, m = ld.internal(s)
        w = pinned_deflection_m(s, m, self.section.EI_Nm2)
        return s, w if sample is None else w[sample]


def _peak(
    values: NDArray[np.float64], t: NDArray[np.float64], s: NDArray[np.float64]
) -> dict[str, float]:
    i, j = np.unravel_index(int(np.argmax(np.abs(values))), values.shape)
    return {"value": float(values[i, j]), "time_s": float(t[i]), "station_m": float(s[j])}


def _link_summary(study: LinksStudy, link: str) -> dict[str, Any]:
    ld, sec = study.loads[link], study.section
    t, s = ld.time_s, study.station_m[link]
    nn, sig = study.N_N[link], study.stress_Pa[link]
    peak_sigma = float(np.max(np.abs(sig)))
    compression = float(max(0.0, -np.min(nn)))
    p_cr = critical_load_N(sec, ld.length_m)
    end_force, end_moment = ld.end_mismatch()
    out: dict[str, Any] = {
        "first_end": ld.first_end,
        "second_end": ld.second_end,
        "length_m": ld.length_m,
        "mass_kg": ld.mass_kg,
        "peak_N_N": _peak(nn, t, s),
        "peak_V_N": _peak(study.V_N[link], t, s),
        "peak_M_Nm": _peak(study.M_Nm[link], t, s),
        "peak_stress_Pa": _peak(sig, t, s),
        "max_tension_N": float(max(0.0, np.max(nn))),
        "max_compression_N": compression,
        "safety_factor_yield": sec.yield_Pa / peak_sigma if peak_sigma > 0 else None,
        "euler_critical_load_N": p_cr if compression > 0 else None,
        "buckling_margin": p_cr / compression if compression > 0 else None,
        "check_end_force_mismatch_N": end_force,
        "check_end_moment_mismatch_Nm": end_moment,
    }
    if link in FLEXIBLE_LINKS:
        k = study.worst_instant(link)
        x, w = study.static_deflection(link, k)
        j = int(np.argmax(np.abs(w)))
        resp = study.flexible.responses[link]
        peak_dyn, t_dyn, x_dyn = resp.peak()
        beam = resp.beam
        out["deflection_worst_instant"] = {
            "time_s": float(t[k]),
            "static_max_m": float(w[j]),
            "station_m": float(x[j]),
        }
        x_all, w_all = study.static_deflection(link, None)
        i_c, j_c = np.unravel_index(int(np.argmax(np.abs(w_all))), w_all.shape)
        out["deflection_over_cycle"] = {
            "static_max_m": float(w_all[i_c, j_c]),
            "time_s": float(t[i_c]),
            "station_m": float(x_all[j_c]),
        }
        out["flexible"] = {
            "frequencies_hz": [float(v) for v in beam.frequencies_hz],
            "frequencies_fe_hz": [float(v) for v in fe_frequencies_hz(beam)],
            "peak_dynamic_deflection_m": peak_dyn,
            "peak_dynamic_deflection_time_s": t_dyn,
            "peak_dynamic_deflection_station_m": x_dyn,
            "mass_per_length_kg_m": beam.mass_per_length_kg_m,
            "damping_ratio": beam.damping_ratio,
        }
    else:
        # piston and mouth: stations 1 and 2 of both CS members
        overlap = ld.point_station_m[:, 2] - ld.point_station_m[:, 1]
        out["min_slide_overlap_m"] = float(np.min(overlap))
    return out


def tube_scan(
    study: LinksStudy, outer_diameters_mm: tuple[float, ...] = (30, 20, 15, 10, 8, 6, 5, 4)
) -> list[dict[str, Any]]:
    """The flexible-versus-rigid torque change and the rigid strength for other tubes.

    The wall stays the section's, or ``D/2`` (a solid bar) where the tube is thinner.
    """
    ts = study.torques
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
            {
                "outer_diameter_mm": float(d),
                "wall_mm": sec.wall_mm,
                "first_frequency_l4_hz": float(flex.responses["l4"].beam.frequencies_hz[0]),
                "first_frequency_l5_hz": float(flex.responses["l5"].beam.frequencies_hz[0]),
                "torque_change_pct": [float(v) for v in flex.peak_change_pct()],
                "peak_dynamic_deflection_m": max(r.peak()[0] for r in flex.responses.values()),
                "safety_factor_yield_l4_l5": sec.yield_Pa / sig,
                "buckling_margin_l4_l5": min(
                    (
                        critical_load_N(sec, study.loads[k].length_m) / -float(np.min(study.N_N[k]))
                        for k in FLEXIBLE_LINKS
                        if np.min(study.N_N[k]) < 0
                    ),
                    default=None,
                ),
            }
        )
    return rows


def run_links_study(
    torques: TorqueStudy,
    section: TubeSection,
    *,
    n_stations: int = DEFAULT_STATIONS,
    n_modes: int = 3,
    scan: bool = True,
) -> LinksStudy:
    """Loads, stresses and deflections of the rear chain, and the flexible check.

    Raises:
        ExoPinError: fewer than 21 stations, or the links cannot be evaluated (see
            :func:`exo_pin.links.loads.link_loads`).
    """
    if n_stations < DEFAULT_STATIONS:
        raise ParameterError(
            f"the number of stations along a link must be at least {DEFAULT_STATIONS}, "
            f"got {n_stations}",
            hint=f"ask for {DEFAULT_STATIONS} stations or more",
        )
    loads = link_loads(torques.mech, torques.result)
    stations, nn, vv, mm, sig = {}, {}, {}, {}, {}
    for k in LINK_NAMES:
        s = loads[k].stations(n_stations)
        stations[k] = s
        nn[k], vv[k], mm[k] = loads[k].internal(s)
        sig[k] = extreme_fibre_stress_Pa(section, nn[k], mm[k])
    flex = flexible_torques(
        torques.mech, torques.result, loads, section, torques.gait.fit.period_s, n_modes=n_modes
    )
    partial = LinksStudy(torques, section, loads, stations, nn, vv, mm, sig, flex, {})
    summary: dict[str, Any] = {
        "section": {
            "outer_diameter_mm": section.outer_diameter_mm,
            "wall_mm": section.wall_mm,
            "E_GPa": section.E_GPa,
            "yield_MPa": section.yield_MPa,
            "area_m2": section.area_m2,
            "second_moment_m4": section.second_moment_m4,
            "assumed": True,
            "source": section.source,
        },
        "n_samples": int(torques.result.trajectory.time_s.size),
        "n_stations": n_stations,
        "links": {k: _link_summary(partial, k) for k in LINK_NAMES},
        "flexible_vs_rigid": {
            "links": list(FLEXIBLE_LINKS),
            "n_modes": n_modes,
            "torque_change_peak_Nm": dict(
                zip(JOINTS, map(float, np.max(np.abs(flex.tau_change_Nm), axis=0)), strict=True)
            ),
            "torque_change_pct_of_peak": dict(
                zip(JOINTS, map(float, flex.peak_change_pct()), strict=True)
            ),
            "knee_pin_force_change_peak_N": float(
                np.max(np.linalg.norm(flex.knee_pin_force_change_N, axis=1))
            ),
        },
        "conventions": (
            "study axes (x forward, y down); station 0 at each link's first_end; N > 0 tension; "
            "V along n = e turned +90° (n = (-e_y, e_x)); M about +y (world), dM/ds = -V; "
            "stress_Pa: the extreme-fibre normal stress of largest magnitude, signed"
        ),
        "gait_period_s": float(torques.gait.fit.period_s),
    }
    if scan:
        summary["tube_scan"] = tube_scan(partial)
    return LinksStudy(torques, section, loads, stations, nn, vv, mm, sig, flex, summary)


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


def _cell(peak: dict[str, float], scale: float = 1.0, fmt: str = ".1f") -> str:
    return f"{abs(peak['value']) * scale:>9{fmt}}{peak['station_m'] * 1000:>6.0f}"


def format_summary(summary: dict[str, Any]) -> str:
    """The printed table of ``exo-pin links``."""
    sec = summary["section"]
    lines = [
        f"tube {sec['outer_diameter_mm']:g} × {sec['wall_mm']:g} mm, E = {sec['E_GPa']:g} GPa, "
        f"yield {sec['yield_MPa']:g} MPa (assumed); {summary['n_samples']} samples × "
        f"{summary['n_stations']} stations",
        "",
        "peak over the cycle (at station [mm] from the first end); SF = yield / peak |stress|",
        f"{'link':<12}{'|N| [N]':>9}{'at':>6}{'|V| [N]':>10}{'at':>6}{'|M| [N·m]':>11}{'at':>6}"
        f"{'|σ| [MPa]':>11}{'at':>6}{'SF':>8}{'buckling':>10}",
    ]
    for name, lk in summary["links"].items():
        margin = lk["buckling_margin"]
        lines.append(
            f"{name:<12}{_cell(lk['peak_N_N'])} {_cell(lk['peak_V_N'])}  "
            f"{_cell(lk['peak_M_Nm'], 1, '.2f')}  {_cell(lk['peak_stress_Pa'], 1e-6, '.2f')}"
            f"{lk['safety_factor_yield']:>8.1f}"
            + (f"{margin:>10.0f}" if margin is not None else f"{'-':>10}")
        )
    lines.append("")
    for name in ("l4", "l5"):
        fl = summary["links"][name]["flexible"]
        d = summary["links"][name]["deflection_worst_instant"]
        freqs = ", ".join(f"{f:.1f}" for f in fl["frequencies_hz"])
        lines.append(
            f"{name}: modes {freqs} Hz; static deflection at the worst instant "
            f"{abs(d['static_max_m']) * 1e6:.1f} µm, peak dynamic "
            f"{fl['peak_dynamic_deflection_m'] * 1e6:.1f} µm"
        )
    fx = summary["flexible_vs_rigid"]
    change = ", ".join(
        f"{j} {fx['torque_change_peak_Nm'][j]:.2e} N·m ({fx['torque_change_pct_of_peak'][j]:.1e}%)"
        for j in fx["torque_change_peak_Nm"]
    )
    lines.append(f"flexible − rigid torque, peak: {change}")
    for row in summary.get("tube_scan", []):
        lines.append(
            f"  tube {row['outer_diameter_mm']:g} × {row['wall_mm']:g} mm: f1 "
            f"{row['first_frequency_l4_hz']:.1f} Hz (l4), change "
            f"{max(row['torque_change_pct']):.2g}% of the peak torque, SF "
            f"{row['safety_factor_yield_l4_l5']:.2g}, buckling margin "
            f"{row['buckling_margin_l4_l5']:.2g}"
        )
    return "\n".join(lines)
