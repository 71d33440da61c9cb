"""The summary of the wearer mode of ``exo-pin links`` as typed results: per device leg, its
``DIR/<side>/links.json``.

Each link's entry starts with the same :class:`~exo_pin.links.profiles.LinkStrength` as on a
gait; the pinned links add what of the flexible-body check applies on the wearer
(:class:`WearerFlexibleCheck`), the CS members their slide overlap. :class:`WearerLinksSummary`
adds the run (:class:`WearerLinksRun`: the trial, the mount, the device, the CS fit), the tube,
the spring and the self-checks; its ``record()`` is the file, key for key.
:func:`exo_pin.wearer.links.summarise_wearer_links` builds it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..links.flexible import ModalBeam, fe_frequencies_hz
from ..links.profiles import PINNED_LINKS, LinkProfiles, LinkStrength

if TYPE_CHECKING:
    from ..dynamics.spring import SpringLaw
    from ..links.sections import TubeSection
    from ..selfcheck import Check
    from .fit import CSFit

__all__ = [
    "FLEXIBLE_ON_THE_WEARER",
    "WEARER_CONVENTIONS",
    "WearerFlexibleCheck",
    "WearerLinkSummary",
    "WearerLinksRun",
    "WearerLinksSummary",
    "format_wearer_links",
    "wearer_link_summary",
]

FLEXIBLE_ON_THE_WEARER = (
    "applies: the modal frequencies (closed form and FE), the quasi-static "
    "Euler-Bernoulli deflection, and the first mode against the gait's fundamental and "
    "the frequency holding 99% of the link's transverse load (dynamic amplification "
    "bound 1/(1-r^2)); not computed: the flexible links inside the wearer's closed "
    "chain (the torque change), which needs a periodic cycle"
)
WEARER_CONVENTIONS = (
    "device plane axes (the trunk's x forward, y up); station 0 at each link's "
    "first_end; N > 0 tension; V along n = e turned +90 deg; M about the trunk's +z "
    "(lateral), dM/ds = -V; stress_Pa: the extreme-fibre normal stress of largest "
    "magnitude, signed; in-plane loads only"
)


@dataclass(frozen=True)
class WearerFlexibleCheck:
    """What of the flexible-body check applies on the wearer, for a pinned link.

    Attributes:
        quasi_static_deflection_max_m, time_s, station_m: the largest quasi-static deflection
            [m], when and where.
        frequencies_hz, frequencies_fe_hz: its bending modes, closed form and FE (``None``: a
            massless link, ``note`` says so).
        gait_fundamental_hz: one over the stride period.
        first_mode_over_fundamental: the first mode over the gait's fundamental.
        load_content_99pct_hz: the frequency below which 99 % of the transverse load's energy
            lies.
        first_mode_over_load_content: the first mode over it (``None``: a constant load).
        dynamic_amplification_bound: ``1/(1 − r²)`` with ``r`` its inverse (``None``: r ≥ 1).
    """

    quasi_static_deflection_max_m: float
    time_s: float
    station_m: float
    frequencies_hz: tuple[float, ...] | None
    frequencies_fe_hz: tuple[float, ...] | None = None
    gait_fundamental_hz: float | None = None
    first_mode_over_fundamental: float | None = None
    load_content_99pct_hz: float | None = None
    first_mode_over_load_content: float | None = None
    dynamic_amplification_bound: float | None = None
    note: str | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (a massless link: the deflection, no modes, the note)."""
        out: dict[str, Any] = {
            "quasi_static_deflection_max_m": self.quasi_static_deflection_max_m,
            "time_s": self.time_s,
            "station_m": self.station_m,
        }
        if self.frequencies_hz is None:
            return out | {"frequencies_hz": None, "note": self.note}
        return out | {
            "frequencies_hz": list(self.frequencies_hz),
            "frequencies_fe_hz": list(self.frequencies_fe_hz or ()),
            "gait_fundamental_hz": self.gait_fundamental_hz,
            "first_mode_over_fundamental": self.first_mode_over_fundamental,
            "load_content_99pct_hz": self.load_content_99pct_hz,
            "first_mode_over_load_content": self.first_mode_over_load_content,
            "dynamic_amplification_bound": self.dynamic_amplification_bound,
        }


@dataclass(frozen=True)
class WearerLinkSummary:
    """One link on the wearer: its strength, and the flexible check (``l4``, ``l5``) or the
    least slide overlap [m] (the CS members)."""

    strength: LinkStrength
    flexible: WearerFlexibleCheck | None = None
    min_slide_overlap_m: float | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record: the strength's keys, then ``flexible`` or the overlap."""
        out = self.strength.record()
        if self.flexible is not None:
            out["flexible"] = self.flexible.record()
        if self.min_slide_overlap_m is not None:
            out["min_slide_overlap_m"] = self.min_slide_overlap_m
        return out


def _content_hz(values: NDArray[np.float64], dt: float, share: float = 0.99) -> float:
    """The frequency below which ``share`` of the (mean-removed) signal's energy lies [Hz]."""
    spec = np.abs(np.fft.rfft(values - values.mean())) ** 2
    if spec.sum() == 0:
        return 0.0
    freqs = np.fft.rfftfreq(values.size, dt)
    return float(freqs[int(np.searchsorted(np.cumsum(spec) / spec.sum(), share))])


def _flexible_check(
    study: LinkProfiles, link: str, n_modes: int, stride_s: float
) -> WearerFlexibleCheck:
    """What of the flexible-body check applies on the wearer: the modes against the gait."""
    ld, t = study.loads[link], study.loads[link].time_s
    x, w = study.static_deflection(link)
    i, j = np.unravel_index(int(np.argmax(np.abs(w))), w.shape)
    peak = (float(w[i, j]), float(t[i]), float(x[j]))
    if ld.mass_kg == 0:
        return WearerFlexibleCheck(*peak, frequencies_hz=None, note="massless link: no modes")
    beam = ModalBeam.of_link(ld, study.section, n_modes)
    f1 = float(beam.frequencies_hz[0])
    qn = np.sum(ld.load0_N_m * ld.normal, axis=1) + np.sum(ld.load1_N_m2 * ld.normal, axis=1) * (
        ld.length_m / 2
    )
    content = _content_hz(qn, float(np.mean(np.diff(t))))
    ratio = content / f1
    return WearerFlexibleCheck(
        *peak,
        frequencies_hz=tuple(float(f) for f in beam.frequencies_hz),
        frequencies_fe_hz=tuple(float(f) for f in fe_frequencies_hz(beam)),
        gait_fundamental_hz=1.0 / stride_s,
        first_mode_over_fundamental=f1 * stride_s,
        load_content_99pct_hz=content,
        first_mode_over_load_content=f1 / content if content > 0 else None,
        dynamic_amplification_bound=1.0 / (1.0 - ratio**2) if ratio < 1 else None,
    )


def wearer_link_summary(
    study: LinkProfiles, link: str, n_modes: int, stride_s: float
) -> WearerLinkSummary:
    """One link's summary on the wearer (``stride_s``: the gait cycle [s])."""
    strength = study.strength(link)
    if link in PINNED_LINKS:
        return WearerLinkSummary(strength, flexible=_flexible_check(study, link, n_modes, stride_s))
    return WearerLinkSummary(strength, min_slide_overlap_m=study.min_slide_overlap_m(link))


@dataclass(frozen=True)
class WearerLinksRun:
    """The run a leg's links were computed in (``links.json``'s ``wearer``): the ID setup and
    its motion, the mount, the load [kg], the device file and mass [kg], the CS fit (``None``:
    the parameter file's), the condition and its loop residual [m]."""

    setup: str
    motion: str
    mount: str
    load_kg: float
    device_file: str
    device_mass_kg: float
    cs_fit: CSFit | None
    condition: str
    loop_residual_m: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields)."""
        return {
            "setup": self.setup,
            "motion": self.motion,
            "mount": self.mount,
            "load_kg": self.load_kg,
            "device_file": self.device_file,
            "device_mass_kg": self.device_mass_kg,
            "cs_fit": None if self.cs_fit is None else self.cs_fit.record(),
            "condition": self.condition,
            "loop_residual_m": self.loop_residual_m,
        }


@dataclass(frozen=True)
class WearerLinksSummary:
    """Everything the wearer mode of ``exo-pin links`` reports for one device leg (``links.json``).

    Attributes:
        side: the device leg.
        n_samples, n_stations: the trial's frames and the stations per link.
        stride_period_s: the gait cycle [s]; ``stride_from_heel_strikes``: from two heel
            strikes of that foot (else the trial's span).
        links: per link, its summary.
        run: the trial, the mount, the device and the condition.
        section: the tube; spring: the CS spring.
        self_checks: the run's self-checks.
    """

    side: str
    n_samples: int
    n_stations: int
    stride_period_s: float
    stride_from_heel_strikes: bool
    links: Mapping[str, WearerLinkSummary]
    run: WearerLinksRun
    section: TubeSection
    spring: SpringLaw
    self_checks: tuple[Check, ...]

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (``DIR/<side>/links.json``)."""
        from ..links.summary import spring_record
        from ..selfcheck import checks_record

        return {
            "side": self.side,
            "n_samples": self.n_samples,
            "n_stations": self.n_stations,
            "stride_period_s": self.stride_period_s,
            "stride_period_source": "heel strikes"
            if self.stride_from_heel_strikes
            else "trial span",
            "links": {k: lk.record() for k, lk in self.links.items()},
            "flexible_on_the_wearer": FLEXIBLE_ON_THE_WEARER,
            "conventions": WEARER_CONVENTIONS,
            "wearer": self.run.record(),
            "section": self.section.record(derived=False),
            "spring": spring_record(self.spring),
            "self_checks": checks_record(self.self_checks),
        }


def format_wearer_links(summary: WearerLinksSummary) -> str:
    """What the wearer mode of ``exo-pin links`` prints for one leg: per link the peaks, the safety
    factor and the buckling margin; the pinned links' modes against the gait."""
    lines = [f"side {summary.side}: peak over the trial (station [mm] from the first end)"]
    for k, lk in summary.links.items():
        st = lk.strength
        sf, bm = st.safety_factor_yield, st.buckling_margin
        lines.append(
            f"  {k:<12}|N| {abs(st.peak_N_N.value):8.1f} N  |V| "
            f"{abs(st.peak_V_N.value):7.1f} N  |M| {abs(st.peak_M_Nm.value):6.2f}"
            f" N·m at {st.peak_M_Nm.station_m * 1000:4.0f}  |σ| "
            f"{abs(st.peak_stress_Pa.value) * 1e-6:6.2f} MPa  SF "
            + ("     -" if sf is None else f"{sf:6.1f}")
            + f"  buckling {'-' if bm is None else f'{bm:.0f}'}"
        )
    for k in PINNED_LINKS:
        fl = summary.links[k].flexible
        if fl is not None and fl.frequencies_hz and fl.first_mode_over_fundamental is not None:
            lines.append(
                f"  {k}: modes {', '.join(f'{f:.1f}' for f in fl.frequencies_hz)} Hz "
                f"= {fl.first_mode_over_fundamental:.0f}× the gait's fundamental; "
                f"quasi-static deflection {abs(fl.quasi_static_deflection_max_m) * 1e6:.1f} µm"
            )
    return "\n".join(lines)
