"""The internal loads along the rear chain's links, and each link's strength over the samples.

:class:`LinkProfiles` is what the links study on a gait (:class:`exo_pin.links.study.LinksStudy`)
and on the wearer (:class:`exo_pin.wearer.links.WearerLinksStudy`) share: the tube, each link's
loads, and ``N``, ``V``, ``M`` and the extreme-fibre stress at its stations over the samples.
:meth:`LinkProfiles.strength` gives one link's peaks, safety factor and buckling margin
(:class:`LinkStrength`, the first keys of each link's entry in ``links.json``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError, ParameterError
from .loads import LINK_NAMES, LinkLoads
from .sections import (
    TubeSection,
    critical_load_N,
    extreme_fibre_stress_Pa,
    pinned_deflection_m,
)

__all__ = [
    "DEFAULT_STATIONS",
    "DEFLECTION_STATIONS",
    "PINNED_LINKS",
    "LinkProfiles",
    "LinkStrength",
    "Peak",
    "check_stations",
    "link_profiles",
]

DEFAULT_STATIONS = 21
"""The fewest (and default) stations along a link."""

DEFLECTION_STATIONS = 401
"""The stations of the deflection's integration along a pinned link."""

PINNED_LINKS = ("l4", "l5")
"""The pinned–pinned members (the CS members sit in a slide: no beam deflection)."""


def check_stations(n_stations: int) -> None:
    """Refuse fewer than :data:`DEFAULT_STATIONS` stations along a link.

    Raises:
        ParameterError: naming the number asked and the least allowed.
    """
    if n_stations < DEFAULT_STATIONS:
        raise ParameterError(
            f"the number of stations along a link must be at least {DEFAULT_STATIONS}, "
            f"got {n_stations}",
            hint=f"ask for {DEFAULT_STATIONS} stations or more",
        )


@dataclass(frozen=True)
class Peak:
    """The largest ``|value|`` of a quantity over samples × stations, signed, with where and
    when it occurs (``station_m`` from the link's first end)."""

    value: float
    time_s: float
    station_m: float

    @staticmethod
    def of(values: NDArray[np.float64], t: NDArray[np.float64], s: NDArray[np.float64]) -> Peak:
        """The peak of ``values`` ``(samples, stations)`` at times ``t`` and stations ``s``."""
        i, j = np.unravel_index(int(np.argmax(np.abs(values))), values.shape)
        return Peak(float(values[i, j]), float(t[i]), float(s[j]))


@dataclass(frozen=True)
class LinkStrength:
    """One link over the samples: its ends, length [m] and mass [kg]; the peaks of ``N`` [N],
    ``V`` [N], ``M`` [N·m] and the stress [Pa]; the largest tension and compression [N]; the
    yield safety factor, the Euler critical load [N] and the buckling margin (``None``: no stress,
    or no compression); the worst end mismatch of the integrated loads [N, N·m]."""

    first_end: str
    second_end: str
    length_m: float
    mass_kg: float
    peak_N_N: Peak
    peak_V_N: Peak
    peak_M_Nm: Peak
    peak_stress_Pa: Peak
    max_tension_N: float
    max_compression_N: float
    safety_factor_yield: float | None
    euler_critical_load_N: float | None
    buckling_margin: float | None
    check_end_force_mismatch_N: float
    check_end_moment_mismatch_Nm: float

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (same keys as the fields; each peak as a dict)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LinkProfiles:
    """The loads along every link over the samples.

    Attributes:
        section: the tube of every link.
        loads: each link's loads.
        station_m: each link's stations [m] from its first end.
        N_N, V_N, M_Nm, stress_Pa: per link ``(samples, stations)``.
    """

    section: TubeSection
    loads: Mapping[str, LinkLoads]
    station_m: Mapping[str, NDArray[np.float64]]
    N_N: Mapping[str, NDArray[np.float64]]
    V_N: Mapping[str, NDArray[np.float64]]
    M_Nm: Mapping[str, NDArray[np.float64]]
    stress_Pa: Mapping[str, NDArray[np.float64]]

    def worst_instant(self, link: str) -> int:
        """The sample of the largest ``|σ|`` on the link."""
        return int(np.argmax(np.max(np.abs(self.stress_Pa[link]), axis=1)))

    def static_deflection(
        self, link: str, sample: int | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Stations ``(401,)`` and the (quasi-)static Euler–Bernoulli deflection along ``n``
        [m] of a pinned–pinned member, at a sample (``(401,)``) or at every sample
        (``(samples, 401)``, ``sample=None``).

        Raises:
            ExoPinError: the link is not ``l4`` or ``l5``.
        """
        if link not in PINNED_LINKS:
            raise ExoPinError(f"the deflection is computed for {list(PINNED_LINKS)}, not {link}")
        ld = self.loads[link]
        s = np.linspace(0, ld.length_m, DEFLECTION_STATIONS)
        w = pinned_deflection_m(s, ld.internal(s)[2], self.section.EI_Nm2)
        return s, w if sample is None else w[sample]

    def strength(self, link: str) -> LinkStrength:
        """The link's peaks, safety factor, buckling margin and end mismatch."""
        ld, sec = self.loads[link], self.section
        t, s = ld.time_s, self.station_m[link]
        nn, sig = self.N_N[link], self.stress_Pa[link]
        peak_sigma = float(np.max(np.abs(sig)))
        compression = float(max(0.0, -np.min(nn)))
        p_cr = critical_load_N(sec, ld.length_m)
        end_force, end_moment = ld.end_mismatch()
        return LinkStrength(
            first_end=ld.first_end,
            second_end=ld.second_end,
            length_m=ld.length_m,
            mass_kg=ld.mass_kg,
            peak_N_N=Peak.of(nn, t, s),
            peak_V_N=Peak.of(self.V_N[link], t, s),
            peak_M_Nm=Peak.of(self.M_Nm[link], t, s),
            peak_stress_Pa=Peak.of(sig, t, s),
            max_tension_N=float(max(0.0, np.max(nn))),
            max_compression_N=compression,
            safety_factor_yield=sec.yield_Pa / peak_sigma if peak_sigma > 0 else None,
            euler_critical_load_N=p_cr if compression > 0 else None,
            buckling_margin=p_cr / compression if compression > 0 else None,
            check_end_force_mismatch_N=end_force,
            check_end_moment_mismatch_Nm=end_moment,
        )

    def min_slide_overlap_m(self, link: str) -> float:
        """The least overlap of a CS member's piston and mouth (its stations 1 and 2) [m]."""
        ld = self.loads[link]
        return float(np.min(ld.point_station_m[:, 2] - ld.point_station_m[:, 1]))


def link_profiles(
    loads: Mapping[str, LinkLoads], section: TubeSection, n_stations: int = DEFAULT_STATIONS
) -> LinkProfiles:
    """``N``, ``V``, ``M`` and the stress at ``n_stations`` stations along every link.

    Raises:
        ParameterError: fewer than 21 stations.
    """
    check_stations(n_stations)
    stations, nn, vv, mm, sig = {}, {}, {}, {}, {}
    for k in LINK_NAMES:
        s = loads[k].stations(n_stations)
        stations[k] = s
        nn[k], vv[k], mm[k] = loads[k].internal(s)
        sig[k] = extreme_fibre_stress_Pa(section, nn[k], mm[k])
    return LinkProfiles(section, dict(loads), stations, nn, vv, mm, sig)
