"""The leg's parameters: a frozen dataclass read from a TOML file, units in every name.

The committed parameter file is ``urdf/exo_leg.toml``; :func:`load_params` reads it (or any
other file of the same shape) and validates every value. Lengths stay in millimetres in the
file and in the dataclass (their names end in ``_mm``); the ``*_m`` properties give SI values.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..checks import finite_number
from ..errors import ParameterError

__all__ = ["DEFAULT_PARAMS_PATH", "LegParams", "load_params"]

DEFAULT_PARAMS_PATH = Path(str(importlib.resources.files("exo_pin") / "urdf" / "exo_leg.toml"))
"""The default parameter file, installed with the package (``urdf/`` of the project)."""

_SECTIONS = ("geometry", "mass", "spring", "environment")
_OTHER_SECTIONS = ("links",)
"""Sections read by other modules (``[links]``: :mod:`exo_pin.links.sections`)."""


@dataclass(frozen=True)
class LegParams:
    """Every parameter of the mechanism spec's table (lengths [mm], masses [kg])."""

    l_b_mm: float = 100.0
    l1_mm: float = 133.42
    l2_mm: float = 435.49
    l3_mm: float = 410.0
    l4_mm: float = 569.32
    l5_mm: float = 425.0
    l6_mm: float = 150.0
    l7_mm: float = 300.0
    l8_mm: float = 300.0
    a5_mm: float = 60.0
    m_b_kg: float = 4.0
    m1_kg: float = 3.0
    m2_kg: float = 9.0
    m3_kg: float = 8.0
    m4_kg: float = 10.0
    m5_kg: float = 3.0
    m6_kg: float = 4.0
    m7_cylinder_kg: float = 2.0
    m7_rod_kg: float = 4.0
    m8_kg: float = 3.0
    k_N_per_mm: float = 2.0
    F0_N: float = 0.0
    k_study_opt_N_per_mm: float = 5.7995
    k_max_N_per_mm: float = 30.0
    F0_min_N: float = 0.0
    F0_max_N: float = 500.0
    F_max_N: float = 1000.0
    a5_min_mm: float = 20.0
    a5_max_mm: float = 150.0
    g_m_s2: float = 9.81

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = finite_number(f"parameter {f.name}", getattr(self, f.name))
            positive = f.name.endswith(("_mm", "_kg")) or f.name in ("k_max_N_per_mm", "F_max_N")
            if positive and value <= 0:
                raise ParameterError(f"parameter {f.name} must be > 0, however it is {value!r}")
        if self.k_N_per_mm < 0:
            raise ParameterError(
                f"parameter k_N_per_mm must be >= 0, however it is {self.k_N_per_mm}"
            )
        if not self.F0_min_N <= self.F0_max_N:
            raise ParameterError(
                f"F0_min_N ({self.F0_min_N}) must not exceed F0_max_N ({self.F0_max_N})"
            )
        if not self.a5_min_mm <= self.a5_mm <= self.a5_max_mm:
            raise ParameterError(
                f"a5_mm must lie in [a5_min_mm, a5_max_mm] = [{self.a5_min_mm}, "
                f"{self.a5_max_mm}], however it is {self.a5_mm}"
            )
        if self.a5_max_mm >= self.l3_mm:
            raise ParameterError(
                f"a5_max_mm ({self.a5_max_mm}) must be shorter than the shank l3_mm ({self.l3_mm})"
            )

    # SI views ---------------------------------------------------------------------------
    @property
    def lengths_m(self) -> dict[str, float]:
        """The lengths ``l_b, l1 … l8, a5`` in metres, keyed without the ``_mm`` suffix."""
        return {
            f.name[:-3]: getattr(self, f.name) / 1000.0
            for f in dataclasses.fields(self)
            if f.name.endswith("_mm") and not f.name.startswith(("a5_min", "a5_max"))
        }

    @property
    def stroke_m(self) -> tuple[float, float]:
        """The CS length range ``[l7, l6 + l7]`` [m]."""
        return self.l7_mm / 1000.0, (self.l6_mm + self.l7_mm) / 1000.0

    def replace(self, **changes: float) -> LegParams:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ParameterError(f"unknown parameter(s) {unknown}; known: {self.names()}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def names(cls) -> list[str]:
        """All parameter names, in file order."""
        return [f.name for f in dataclasses.fields(cls)]


def load_params(path: str | Path = DEFAULT_PARAMS_PATH) -> LegParams:
    """Read and validate a parameter file.

    Args:
        path: a TOML file with the sections ``[geometry] [mass] [spring] [environment]``.

    Raises:
        ParameterError: the file is missing, malformed, lacks a parameter, has an unknown one or
            a value out of range; the message names the file and the key.
    """
    from .param_ranges import check_plausible, section_of

    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"{path}: is a folder; expected a parameter TOML file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"{path}: parameter file not found") from None
    except UnicodeDecodeError:
        raise ParameterError(
            f"{path}: not a text file (binary?); expected a parameter TOML file"
        ) from None
    except OSError as exc:
        raise ParameterError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    flat: dict[str, float] = {}
    known = set(LegParams.names())
    for section, values in data.items():
        if section in _OTHER_SECTIONS:
            continue
        if not isinstance(values, dict):
            where = f"[{section_of(section)}]" if section in known else f"one of {list(_SECTIONS)}"
            raise ParameterError(
                f"{path}: {section} = {values!r} stands outside any section; it belongs in {where}"
            )
        if section not in _SECTIONS:
            raise ParameterError(
                f"{path}: unknown section [{section}]; expected {list(_SECTIONS + _OTHER_SECTIONS)}"
            )
        for name in values:
            if name in known and section_of(name) != section:
                raise ParameterError(
                    f"{path}: {name} is in [{section}] but belongs in [{section_of(name)}]"
                )
            if name in flat:
                raise ParameterError(f"{path}: {name} is given twice")
        flat.update(values)
    check_plausible(path, {n: v for n, v in flat.items() if n in known})
    unknown = sorted(set(flat) - known)
    if unknown:
        raise ParameterError(f"{path}: unknown parameter(s) {', '.join(unknown)}")
    missing = [n for n in LegParams.names() if n not in flat]
    if missing:
        raise ParameterError(f"{path}: missing parameter(s) {', '.join(missing)}")
    try:
        return LegParams(**flat)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
