"""What the wearer study prints and writes about the cuffs: columns, table, record, self-checks.

Per condition with the device and per strap: the axial, normal and shear forces [N], the
pressure [kPa] and the moment's magnitude [N·m] as ``wearer.sto`` columns; peak and rms against
the strap's limits as a table and in ``summary.json``; the three checks of
:mod:`exo_pin.wearer.cuff_checks` as self-checks.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..selfcheck import Check, at_most
from .cuff_checks import balance_disagreement, massless_disagreement, moments_disagreement
from .cuff_straps import Attachment, StrapSpec, default_attachments, device_straps
from .cuffs import CUFF_ASSUMPTIONS, CuffLoad, CuffLoads, cuff_wrenches

if TYPE_CHECKING:
    from .study import WearerStudy

__all__ = [
    "BALANCE_LIMIT",
    "MASSLESS_LIMIT_N",
    "MOMENTS_LIMIT_NM",
    "CuffChecks",
    "CuffRow",
    "CuffSummary",
    "cuff_self_checks",
    "cuff_summary",
    "cuff_table",
    "format_cuff_table",
    "sto_columns",
    "study_cuff_checks",
    "study_cuffs",
]

BALANCE_LIMIT = 1e-9
"""Largest admissible relative disagreement of the straps' sum with the added bodies' wrench."""
MASSLESS_LIMIT_N = 1e-9
"""Largest admissible cuff force [N] or moment [N·m] of a massless device without spring."""
MOMENTS_LIMIT_NM = 1e-9
"""Largest admissible disagreement of ``Δu`` with ``−Jᵀ·W`` [N·m, or N for a translation]."""


def _series(c: CuffLoad) -> dict[str, NDArray[np.float64]]:
    return {
        "axial_N": c.axial_N,
        "normal_N": c.normal_N,
        "shear_N": c.shear_N,
        "pressure_kPa": c.pressure_kPa,
        "moment_Nm": np.linalg.norm(c.moment_Nm, axis=1),
    }


def sto_columns(
    loads_by_condition: dict[str, CuffLoads],
) -> tuple[list[str], NDArray[np.float64]]:
    """``cuff_<name>_<side>_{axial,normal,shear}_N_<C>``, ``..._pressure_kPa_<C>`` and
    ``..._moment_Nm_<C>`` (the moment's magnitude about the attachment point), per condition in
    the order given, and the data ``(T, columns)``."""
    labels: list[str] = []
    cols: list[NDArray[np.float64]] = []
    for cond, loads in loads_by_condition.items():
        for c in loads.cuffs:
            for q, x in _series(c).items():
                labels.append(f"cuff_{c.attachment.label}_{q}_{cond}")
                cols.append(x)
    T = len(next(iter(loads_by_condition.values())).time_s) if loads_by_condition else 0
    return labels, (np.column_stack(cols) if cols else np.zeros((T, 0)))


@dataclass(frozen=True)
class CuffRow:
    """One strap in one condition: peaks (of the magnitude) and rms, against its limits."""

    condition: str
    name: str
    side: str
    body: str
    axial_peak_N: float
    axial_rms_N: float
    normal_peak_N: float
    normal_rms_N: float
    shear_peak_N: float
    pressure_peak_kPa: float
    pressure_rms_kPa: float
    moment_peak_Nm: float
    axial_limit_N: float | None
    pressure_limit_kPa: float | None

    @property
    def axial_fraction(self) -> float | None:
        """The axial peak as a fraction of its limit (``None`` without a limit)."""
        return None if self.axial_limit_N is None else self.axial_peak_N / self.axial_limit_N

    @property
    def pressure_fraction(self) -> float | None:
        """The pressure peak as a fraction of its limit (``None`` without a limit)."""
        lim = self.pressure_limit_kPa
        return None if lim is None else self.pressure_peak_kPa / lim

    @property
    def within_limits(self) -> bool:
        return all(f is None or f <= 1.0 for f in (self.axial_fraction, self.pressure_fraction))


def _peak(x: NDArray[np.float64]) -> float:
    return float(np.abs(x).max()) if x.size else 0.0


def _rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else 0.0


def cuff_table(loads_by_condition: dict[str, CuffLoads]) -> list[CuffRow]:
    """Per condition and strap, peak and rms against the strap's limits."""
    rows = []
    for cond, loads in loads_by_condition.items():
        for c in loads.cuffs:
            a, s = c.attachment, _series(c)
            rows.append(
                CuffRow(
                    condition=cond,
                    name=a.name,
                    side=a.side,
                    body=a.body,
                    axial_peak_N=_peak(s["axial_N"]),
                    axial_rms_N=_rms(s["axial_N"]),
                    normal_peak_N=_peak(s["normal_N"]),
                    normal_rms_N=_rms(s["normal_N"]),
                    shear_peak_N=_peak(s["shear_N"]),
                    pressure_peak_kPa=_peak(s["pressure_kPa"]),
                    pressure_rms_kPa=_rms(s["pressure_kPa"]),
                    moment_peak_Nm=_peak(s["moment_Nm"]),
                    axial_limit_N=a.axial_limit_N,
                    pressure_limit_kPa=a.pressure_limit_kPa,
                )
            )
    return rows


def _against(value: float, limit: float | None, fmt: str = ".0f") -> str:
    if limit is None:
        return f"{value:{fmt}} (—)"
    return f"{value:{fmt}}/{limit:{fmt}} {'ok' if value <= limit else 'OVER'}"


def format_cuff_table(rows: list[CuffRow]) -> str:
    """The printed table: per condition and strap, peak and rms; axial and pressure peaks
    against their limits (``peak/limit``, ``OVER`` where the peak exceeds it)."""
    lines = [
        "cuff forces on the wearer: peak |.| and rms per strap; axial along the segment, normal "
        "across it in the device plane, pressure = |normal| / area",
        f"{'condition':<19}{'strap':<10}{'axial N (limit)':>18}{'rms':>7}{'normal N':>10}"
        f"{'rms':>7}{'shear N':>9}{'kPa (limit)':>16}{'rms':>7}{'moment N·m':>12}",
    ]
    for r in rows:
        lines.append(
            f"{r.condition:<19}{r.name + '_' + r.side:<10}"
            f"{_against(r.axial_peak_N, r.axial_limit_N):>18}{r.axial_rms_N:>7.0f}"
            f"{r.normal_peak_N:>10.0f}{r.normal_rms_N:>7.0f}{r.shear_peak_N:>9.0f}"
            f"{_against(r.pressure_peak_kPa, r.pressure_limit_kPa, '.1f'):>16}"
            f"{r.pressure_rms_kPa:>7.1f}{r.moment_peak_Nm:>12.1f}"
        )
    return "\n".join(lines)


@dataclass(frozen=True)
class CuffChecks:
    """The three cuff checks' worst values over the conditions (:func:`study_cuff_checks`):
    ``balance`` (relative), ``massless`` [N, N·m], ``moments`` [N·m, N]."""

    balance: float
    massless: float
    moments: float


@dataclass(frozen=True)
class CuffSummary:
    """``summary.json``'s ``cuffs``: the straps (by label), per condition and strap its row of
    :func:`cuff_table`, and the checks' values (``None``: not computed)."""

    straps: Mapping[str, Attachment]
    rows: tuple[CuffRow, ...]
    checks: CuffChecks | None = None

    def record(self) -> dict[str, Any]:
        """The JSON-ready record: the assumptions, the straps (where, area, limits, source), per
        condition the rows (with ``within_limits``), and the checks."""
        straps = {
            label: {
                "link": a.link,
                "body": a.body,
                "side": a.side,
                "point_m": list(a.point_m),
                "axis": list(a.axis),
                "normal": list(a.normal),
                "area_m2": a.area_m2,
                "axial_limit_N": a.axial_limit_N,
                "pressure_limit_kPa": a.pressure_limit_kPa,
                "source": a.source,
            }
            for label, a in self.straps.items()
        }
        conditions: dict[str, Any] = {}
        for r in self.rows:
            row = asdict(r)
            row.pop("condition")
            row["within_limits"] = r.within_limits
            conditions.setdefault(r.condition, {})[f"{r.name}_{r.side}"] = row
        out: dict[str, Any] = {
            "assumptions": list(CUFF_ASSUMPTIONS),
            "straps": straps,
            "conditions": conditions,
        }
        if self.checks is not None:
            out["checks"] = asdict(self.checks)
        return out


def cuff_summary(
    loads_by_condition: dict[str, CuffLoads], checks: CuffChecks | None = None
) -> CuffSummary:
    """The straps of every condition, the rows of :func:`cuff_table`, and the checks."""
    straps: dict[str, Attachment] = {}
    for loads in loads_by_condition.values():
        for c in loads.cuffs:
            straps[c.attachment.label] = c.attachment
    return CuffSummary(straps, tuple(cuff_table(loads_by_condition)), checks)


def cuff_self_checks(balance: float, massless: float, moments: float) -> list[Check]:
    """The three checks' worst disagreements (:mod:`exo_pin.wearer.cuff_checks`) as
    self-checks against their limits."""
    return [
        at_most(
            "cuffs + weights + ground balance the device's momentum rate",
            balance,
            BALANCE_LIMIT,
            detail="Σ straps vs the added bodies' wrench by pin.rnea, relative to its peak",
            hint="the straps do not carry the device: report this",
        ),
        at_most(
            "massless device without spring: cuff forces",
            massless,
            MASSLESS_LIMIT_N,
            "N, N·m",
            detail="largest force or moment",
            hint="a force reaches the wearer from nothing: report this",
        ),
        at_most(
            "Δ wearer moments = −Σ Jᵀ·W (cuffs, ground)",
            moments,
            MOMENTS_LIMIT_NM,
            "N·m, N",
            detail="against no device, same load",
            hint="the cuff wrenches do not explain the device's effect: report this",
        ),
    ]


def study_cuffs(study: WearerStudy, spec: list[StrapSpec] | None = None) -> dict[str, CuffLoads]:
    """Every condition with the device: its straps' wrenches (in the study's order); ``spec``
    (default: the device file's ``[[attachment]]`` entries) changes the default straps."""
    out = {}
    for name, cond in study.conditions.items():
        if cond.model.legs:
            given = device_straps(cond.model) if spec is None else spec
            att = default_attachments(cond.model, given)
            out[name] = cuff_wrenches(cond.model, cond.motion, cond.moments, att)
    return out


def study_cuff_checks(study: WearerStudy, cuffs: dict[str, CuffLoads]) -> CuffChecks:
    """The three checks' worst values over the conditions of ``cuffs``: ``balance`` (relative),
    ``massless`` [N, N·m] and ``moments`` [N·m, N] (against no device with the same load)."""
    worst = {"balance": 0.0, "massless": 0.0, "moments": 0.0}
    for name, loads in cuffs.items():
        cond = study.conditions[name]
        att = tuple(c.attachment for c in loads.cuffs)
        ref = study.conditions["noexo_load" if name.endswith("_load") else "noexo"]
        values = {
            "balance": balance_disagreement(cond.model, cond.motion, loads),
            "massless": massless_disagreement(cond.model, cond.motion, att),
            "moments": moments_disagreement(cond, ref, loads),
        }
        worst = {k: max(worst[k], values[k]) for k in worst}
    return CuffChecks(**worst)
