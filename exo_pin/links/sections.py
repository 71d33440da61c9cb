"""The links' cross-section: a round tube; its stresses, Euler buckling and static deflection.

The section and the material are the ``[links]`` table of the parameter file (all *assumed*;
default aluminium 6061-T6, outer diameter 30 mm, wall 2 mm, ``E`` = 69 GPa, yield 276 MPa).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError
from ..mechanism.params import DEFAULT_PARAMS_PATH

__all__ = [
    "TubeSection",
    "critical_load_N",
    "extreme_fibre_stress_Pa",
    "load_section",
    "pinned_deflection_m",
]

_KEYS = ("outer_diameter_mm", "wall_mm", "E_GPa", "yield_MPa", "modal_damping_ratio")


@dataclass(frozen=True)
class TubeSection:
    """A thin-walled round tube and its material.

    Attributes:
        outer_diameter_mm, wall_mm: the tube.
        E_GPa: Young's modulus.
        yield_MPa: the yield strength.
        modal_damping_ratio: the damping ratio of every flexible mode (dimensionless).
        source: where it was read from.
    """

    outer_diameter_mm: float = 30.0
    wall_mm: float = 2.0
    E_GPa: float = 69.0
    yield_MPa: float = 276.0
    modal_damping_ratio: float = 0.02
    source: str = ""

    def __post_init__(self) -> None:
        where = f"{self.source}: [links] " if self.source else "[links] "
        for key in _KEYS:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"{where}{key} must be a number, however it is {value!r}")
            if not math.isfinite(value) or value < 0 or (value == 0 and key != _KEYS[-1]):
                expected = ">= 0" if key == _KEYS[-1] else "> 0"
                raise ParameterError(f"{where}{key} must be finite and {expected}, got {value!r}")
        if not 2 * self.wall_mm <= self.outer_diameter_mm:
            raise ParameterError(
                f"{where}wall_mm = {self.wall_mm} must be at most half of outer_diameter_mm = "
                f"{self.outer_diameter_mm} (a solid bar has wall = diameter / 2)"
            )
        if self.modal_damping_ratio >= 1:
            raise ParameterError(
                f"{where}modal_damping_ratio must be < 1 (underdamped), got "
                f"{self.modal_damping_ratio}"
            )

    @property
    def outer_radius_m(self) -> float:
        """``c``, the distance of the extreme fibre [m]."""
        return self.outer_diameter_mm / 2000.0

    @property
    def inner_radius_m(self) -> float:
        return (self.outer_diameter_mm - 2 * self.wall_mm) / 2000.0

    @property
    def area_m2(self) -> float:
        return math.pi * (self.outer_radius_m**2 - self.inner_radius_m**2)

    @property
    def second_moment_m4(self) -> float:
        """``I = π·(r_o⁴ − r_i⁴)/4`` [m⁴]."""
        return math.pi * (self.outer_radius_m**4 - self.inner_radius_m**4) / 4

    @property
    def E_Pa(self) -> float:
        return self.E_GPa * 1e9

    @property
    def yield_Pa(self) -> float:
        return self.yield_MPa * 1e6

    @property
    def EI_Nm2(self) -> float:
        """The bending stiffness ``E·I`` [N·m²]."""
        return self.E_Pa * self.second_moment_m4

    def record(self, *, derived: bool = True) -> dict[str, Any]:
        """The tube as ``links.json`` records it (the area and second moment when
        ``derived``); its values are assumed."""
        out: dict[str, Any] = {
            "outer_diameter_mm": self.outer_diameter_mm,
            "wall_mm": self.wall_mm,
            "E_GPa": self.E_GPa,
            "yield_MPa": self.yield_MPa,
        }
        if derived:
            out |= {"area_m2": self.area_m2, "second_moment_m4": self.second_moment_m4}
        return out | {"assumed": True, "source": self.source}

    def with_changes(self, **changes: float) -> TubeSection:
        """A copy with some fields changed (validated again)."""
        values = {k: getattr(self, k) for k in _KEYS} | changes
        return TubeSection(**values, source=self.source)


def load_section(path: str | Path | None = None) -> TubeSection:
    """The ``[links]`` table of a parameter file (default ``urdf/exo_leg.toml``).

    A file without a ``[links]`` table gets the defaults.

    Raises:
        ParameterError: the file is unreadable, or the table has an unknown key or a bad value
            (the message names the file and the key).
    """
    path = Path(path) if path is not None else DEFAULT_PARAMS_PATH
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"{path}: parameter file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    table = doc.get("links", {})
    if not isinstance(table, dict):
        raise ParameterError(f"{path}: [links] must be a table")
    unknown = sorted(set(table) - set(_KEYS))
    if unknown:
        raise ParameterError(f"{path}: [links] unknown key(s) {unknown}; known: {list(_KEYS)}")
    return TubeSection(**table, source=str(path))


def extreme_fibre_stress_Pa(
    section: TubeSection, N_N: NDArray[np.float64], M_Nm: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The normal stress of largest magnitude over the section, signed (> 0 tension) [Pa].

    ``σ = N/A ± |M|·c/I``: the fibre where bending adds to the axial stress (the tension side
    when ``N ≥ 0``).
    """
    axial = np.asarray(N_N, dtype=float) / section.area_m2
    bending = np.abs(np.asarray(M_Nm, dtype=float)) * section.outer_radius_m
    bending = bending / section.second_moment_m4
    return np.where(axial >= 0, axial + bending, axial - bending)


def critical_load_N(section: TubeSection, length_m: float) -> float:
    """Euler's buckling load of a pinned–pinned member, ``π²·E·I/L²`` [N]."""
    return math.pi**2 * section.EI_Nm2 / length_m**2


def pinned_deflection_m(
    station_m: NDArray[np.float64], M_Nm: NDArray[np.float64], EI_Nm2: float
) -> NDArray[np.float64]:
    """The Euler–Bernoulli deflection along ``n`` of a pinned–pinned member, ``EI·w'' = M``.

    Args:
        station_m: increasing stations from the first end (station 0) to the second.
        M_Nm: the bending moment there, ``(..., S)`` (the convention of
            :mod:`exo_pin.links.loads`).
        EI_Nm2: the bending stiffness.

    Returns:
        ``w`` with ``w(0) = w(L) = 0``, shape of ``M_Nm``; integrated twice with the
        trapezoid rule (use a fine grid: the error falls as the square of the spacing).
    """
    s = np.asarray(station_m, dtype=float)
    curv = np.asarray(M_Nm, dtype=float) / EI_Nm2
    ds = np.diff(s)
    slope = np.concatenate(
        [np.zeros((*curv.shape[:-1], 1)), np.cumsum((curv[..., 1:] + curv[..., :-1]) / 2 * ds, -1)],
        axis=-1,
    )
    w = np.concatenate(
        [
            np.zeros((*curv.shape[:-1], 1)),
            np.cumsum((slope[..., 1:] + slope[..., :-1]) / 2 * ds, -1),
        ],
        axis=-1,
    )
    return w - w[..., -1:] * (s - s[0]) / (s[-1] - s[0])
