"""The summary of ``exo-pin links`` (on a gait) as typed results, and its ``links.json`` record.

:func:`exo_pin.links.study.run_links_study` builds it (:attr:`LinksStudy.summary
<exo_pin.links.study.LinksStudy>`); :meth:`LinksSummary.record` is ``links.json``, key for key
(the command writes exactly that), and :func:`format_summary` the table the command prints.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..dynamics.spring import SpringLaw
    from ..gait.gait_input import GaitInput
    from ..selfcheck import Check
    from .profiles import LinkStrength, Peak
    from .sections import TubeSection

__all__ = [
    "CONVENTIONS",
    "FlexibleModes",
    "FlexibleVsRigid",
    "LinkSummary",
    "LinksSummary",
    "StaticDeflection",
    "TubeScanRow",
    "format_summary",
    "spring_record",
]

CONVENTIONS = (
    "study axes (x forward, y down); station 0 at each link's first_end; N > 0 tension; "
    "V along n = e turned +90° (n = (-e_y, e_x)); M about +y (world), dM/ds = -V; "
    "stress_Pa: the extreme-fibre normal stress of largest magnitude, signed"
)
ON_THE_WEARER = (
    "see exo-pin links in its wearer mode, on an ID setup, for the device on the wearer "
    "(exo_pin.wearer.links)"
)
"""``links.json``'s ``wearer``: where the device on the wearer is (the core names no flag)."""


def spring_record(spring: SpringLaw) -> dict[str, Any]:
    """The spring as ``links.json`` records it."""
    return {
        "k_N_per_mm": spring.k_N_per_mm,
        "F0_N": spring.F0_N,
        "compression_only": spring.compression_only,
    }


@dataclass(frozen=True)
class StaticDeflection:
    """The largest static Euler–Bernoulli deflection along ``n`` [m], when and where."""

    static_max_m: float
    time_s: float
    station_m: float


@dataclass(frozen=True)
class FlexibleModes:
    """A flexible link's bending modes (closed form and FE) [Hz], its peak dynamic deflection
    [m] with its time [s] and station [m], its mass per length [kg/m] and damping ratio."""

    frequencies_hz: tuple[float, ...]
    frequencies_fe_hz: tuple[float, ...]
    peak_dynamic_deflection_m: float
    peak_dynamic_deflection_time_s: float
    peak_dynamic_deflection_station_m: float
    mass_per_length_kg_m: float
    damping_ratio: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields; frequencies as lists)."""
        out = dataclasses.asdict(self)
        out["frequencies_hz"], out["frequencies_fe_hz"] = (
            list(self.frequencies_hz),
            list(self.frequencies_fe_hz),
        )
        return out


@dataclass(frozen=True)
class LinkSummary:
    """One link over the cycle: its strength; for ``l4`` and ``l5`` the static deflection at
    the worst instant and over the cycle and the flexible modes; for the CS members the least
    slide overlap [m]."""

    strength: LinkStrength
    deflection_worst_instant: StaticDeflection | None = None
    deflection_over_cycle: StaticDeflection | None = None
    flexible: FlexibleModes | None = None
    min_slide_overlap_m: float | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record: the strength's keys, then the deflections and modes (pinned
        links) or the slide overlap (CS members)."""
        out = self.strength.record()
        worst, cycle = self.deflection_worst_instant, self.deflection_over_cycle
        if worst is not None:
            out["deflection_worst_instant"] = {
                "time_s": worst.time_s,
                "static_max_m": worst.static_max_m,
                "station_m": worst.station_m,
            }
        if cycle is not None:
            out["deflection_over_cycle"] = dataclasses.asdict(cycle)
        if self.flexible is not None:
            out["flexible"] = self.flexible.record()
        if self.min_slide_overlap_m is not None:
            out["min_slide_overlap_m"] = self.min_slide_overlap_m
        return out


@dataclass(frozen=True)
class FlexibleVsRigid:
    """The flexible ``l4``/``l5`` inside the closed chain against the rigid chain: per joint the
    peak torque change [N·m] and in % of the rigid peak, and the knee pin force's [N]."""

    links: tuple[str, ...]
    n_modes: int
    torque_change_peak_Nm: Mapping[str, float]
    torque_change_pct_of_peak: Mapping[str, float]
    knee_pin_force_change_peak_N: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields)."""
        return {
            "links": list(self.links),
            "n_modes": self.n_modes,
            "torque_change_peak_Nm": dict(self.torque_change_peak_Nm),
            "torque_change_pct_of_peak": dict(self.torque_change_pct_of_peak),
            "knee_pin_force_change_peak_N": self.knee_pin_force_change_peak_N,
        }


@dataclass(frozen=True)
class TubeScanRow:
    """Another tube (the wall kept, or ``D/2``): the first modes of ``l4`` and ``l5`` [Hz], the
    flexible-versus-rigid torque change per joint [% of the peak], the peak dynamic deflection
    [m], and the rigid strength of ``l4``/``l5`` (``buckling_margin_l4_l5`` ``None``: no
    compression)."""

    outer_diameter_mm: float
    wall_mm: float
    first_frequency_l4_hz: float
    first_frequency_l5_hz: float
    torque_change_pct: tuple[float, ...]
    peak_dynamic_deflection_m: float
    safety_factor_yield_l4_l5: float
    buckling_margin_l4_l5: float | None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields)."""
        return dataclasses.asdict(self) | {"torque_change_pct": list(self.torque_change_pct)}


@dataclass(frozen=True)
class LinksSummary:
    """Everything ``exo-pin links`` reports in numbers (``links.json``).

    Attributes:
        section: the tube of every link.
        n_samples, n_stations: samples per cycle and stations per link.
        links: per link (``l4``, ``l5``, ``cs_cylinder``, ``cs_rod``), its summary.
        flexible_vs_rigid: the flexible links in the closed chain against the rigid one.
        gait_period_s: the cycle's period [s].
        tube_scan: other tubes (``None``: not scanned).
        gait: the gait the torques were computed on.
        spring: the CS spring.
        self_checks: the loop residual and each link's end mismatch.
    """

    section: TubeSection
    n_samples: int
    n_stations: int
    links: Mapping[str, LinkSummary]
    flexible_vs_rigid: FlexibleVsRigid
    gait_period_s: float
    tube_scan: tuple[TubeScanRow, ...] | None
    gait: GaitInput
    spring: SpringLaw
    self_checks: tuple[Check, ...]

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``links.json``)."""
        from ..selfcheck import checks_record

        out: dict[str, Any] = {
            "section": self.section.record(),
            "n_samples": self.n_samples,
            "n_stations": self.n_stations,
            "links": {k: lk.record() for k, lk in self.links.items()},
            "flexible_vs_rigid": self.flexible_vs_rigid.record(),
            "conventions": CONVENTIONS,
            "gait_period_s": self.gait_period_s,
        }
        if self.tube_scan is not None:
            out["tube_scan"] = [row.record() for row in self.tube_scan]
        return out | {
            "gait": self.gait.record(self.n_samples),
            "spring": spring_record(self.spring),
            "wearer": ON_THE_WEARER,
            "self_checks": checks_record(self.self_checks),
        }


def _cell(peak: Peak, scale: float = 1.0, fmt: str = ".1f") -> str:
    return f"{abs(peak.value) * scale:>9{fmt}}{peak.station_m * 1000:>6.0f}"


def format_summary(summary: LinksSummary) -> str:
    """The printed table of ``exo-pin links``."""
    sec = summary.section
    lines = [
        f"tube {sec.outer_diameter_mm:g} × {sec.wall_mm:g} mm, E = {sec.E_GPa:g} GPa, "
        f"yield {sec.yield_MPa:g} MPa (assumed); {summary.n_samples} samples × "
        f"{summary.n_stations} stations",
        "",
        "peak over the cycle (at station [mm] from the first end); SF = yield / peak |stress|",
        f"{'link':<12}{'|N| [N]':>9}{'at':>6}{'|V| [N]':>10}{'at':>6}{'|M| [N·m]':>11}{'at':>6}"
        f"{'|σ| [MPa]':>11}{'at':>6}{'SF':>8}{'buckling':>10}",
    ]
    for name, lk in summary.links.items():
        st = lk.strength
        margin, sf = st.buckling_margin, st.safety_factor_yield
        lines.append(
            f"{name:<12}{_cell(st.peak_N_N)} {_cell(st.peak_V_N)}  "
            f"{_cell(st.peak_M_Nm, 1, '.2f')}  {_cell(st.peak_stress_Pa, 1e-6, '.2f')}"
            + (f"{sf:>8.1f}" if sf is not None else f"{'-':>8}")
            + (f"{margin:>10.0f}" if margin is not None else f"{'-':>10}")
        )
    lines.append("")
    for name in ("l4", "l5"):
        fl, d = summary.links[name].flexible, summary.links[name].deflection_worst_instant
        if fl is None or d is None:
            continue
        freqs = ", ".join(f"{f:.1f}" for f in fl.frequencies_hz)
        lines.append(
            f"{name}: modes {freqs} Hz; static deflection at the worst instant "
            f"{abs(d.static_max_m) * 1e6:.1f} µm, peak dynamic "
            f"{fl.peak_dynamic_deflection_m * 1e6:.1f} µm"
        )
    fx = summary.flexible_vs_rigid
    change = ", ".join(
        f"{j} {fx.torque_change_peak_Nm[j]:.2e} N·m ({fx.torque_change_pct_of_peak[j]:.1e}%)"
        for j in fx.torque_change_peak_Nm
    )
    lines.append(f"flexible − rigid torque, peak: {change}")
    for row in summary.tube_scan or ():
        margin = row.buckling_margin_l4_l5
        lines.append(
            f"  tube {row.outer_diameter_mm:g} × {row.wall_mm:g} mm: f1 "
            f"{row.first_frequency_l4_hz:.1f} Hz (l4), change "
            f"{max(row.torque_change_pct):.2g}% of the peak torque, SF "
            f"{row.safety_factor_yield_l4_l5:.2g}, buckling margin "
            + ("-" if margin is None else f"{margin:.2g}")
        )
    return "\n".join(lines)
