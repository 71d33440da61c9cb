"""OpenSim InverseDynamicsTool setup files, and the same inputs from command-line options.

:func:`read_setup` reads a setup ``.xml`` of any OpenSim version (``Version="20302"`` setups
with padded values included; only the ``.osim`` model must be OpenSim 4). Paths are resolved
against the setup file's folder, as OpenSim resolves them (it changes into that folder).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SetupFileError

__all__ = ["IDSetup", "read_setup", "setup_from_options"]


@dataclass(frozen=True)
class IDSetup:
    """An InverseDynamicsTool setup, paths resolved (OpenSim resolves them from its folder).

    Attributes:
        path: the setup file (None when built from command-line options).
        name: the tool's name.
        model_file, coordinates_file: the model and the motion.
        external_loads_file: the ExternalLoads ``.xml`` (or a bare GRF ``.mot``), or None.
        time_range: (t0, t1) [s]; ``(-inf, inf)`` when the setup has none.
        lowpass_hz: the coordinates' cutoff [Hz]; negative: no filtering.
        forces_to_exclude: names or groups of model forces excluded (recorded; exo-pin's
            model has no force elements, see ``HumanModel.ignored``).
        results_directory: where OpenSim would write.
        output_gen_force_file: the ``.sto`` name OpenSim would write.
    """

    path: Path | None
    name: str
    model_file: Path
    coordinates_file: Path
    external_loads_file: Path | None
    time_range: tuple[float, float] = (-np.inf, np.inf)
    lowpass_hz: float = -1.0
    forces_to_exclude: tuple[str, ...] = ()
    results_directory: Path = Path("Results")
    output_gen_force_file: str = "inverse_dynamics.sto"


def _resolve(base: Path, text: str) -> Path:
    p = Path(text)
    return p if p.is_absolute() else Path(os.path.normpath(base / p))


def read_setup(path: str | Path) -> IDSetup:
    """Read an OpenSim ``InverseDynamicsTool`` setup ``.xml`` (any OpenSim version).

    Raises:
        SetupFileError: unreadable or malformed XML, no ``InverseDynamicsTool``, no model or
            coordinates file, a non-numeric time range or cutoff, a named file that is missing.
    """
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise SetupFileError(path, "file", f"cannot be read ({exc.strerror})") from exc
    except ET.ParseError as exc:
        raise SetupFileError(path, "XML", f"is not well-formed ({exc})") from exc
    tool = root if root.tag == "InverseDynamicsTool" else root.find("InverseDynamicsTool")
    if tool is None:
        raise SetupFileError(path, f"<{root.tag}>", "holds no <InverseDynamicsTool> element")
    base = path.parent

    def text(tag: str) -> str:
        elem = tool.find(tag)
        return (elem.text or "").strip() if elem is not None else ""

    def number_list(tag: str, count: int) -> list[float] | None:
        raw = text(tag)
        if not raw:
            return None
        try:
            values = [float(v) for v in raw.split()]
        except ValueError:
            values = []
        if len(values) != count:
            raise SetupFileError(path, f"<{tag}>", f"{raw!r} is not {count} number(s)")
        return values

    def existing(tag: str, required: bool) -> Path | None:
        raw = text(tag)
        if not raw or raw == "Unassigned":
            if required:
                raise SetupFileError(path, f"<{tag}>", "is empty: name the file")
            return None
        p = _resolve(base, raw)
        if not p.is_file():
            raise SetupFileError(path, f"<{tag}>", f"'{raw}' not found (looked at {p})")
        return p

    model = existing("model_file", True)
    coords = existing("coordinates_file", True)
    assert model is not None and coords is not None
    tr = number_list("time_range", 2)
    cutoff = number_list("lowpass_cutoff_frequency_for_coordinates", 1)
    return IDSetup(
        path=path,
        name=tool.get("name", path.stem),
        model_file=model,
        coordinates_file=coords,
        external_loads_file=existing("external_loads_file", False),
        time_range=(tr[0], tr[1]) if tr else (-np.inf, np.inf),
        lowpass_hz=cutoff[0] if cutoff else -1.0,
        forces_to_exclude=tuple(text("forces_to_exclude").split()),
        results_directory=_resolve(base, text("results_directory") or "."),
        output_gen_force_file=text("output_gen_force_file") or "inverse_dynamics.sto",
    )


def setup_from_options(
    model: str | Path,
    motion: str | Path,
    external_loads: str | Path | None = None,
    lowpass_hz: float = -1.0,
    start: float | None = None,
    end: float | None = None,
) -> IDSetup:
    """An :class:`IDSetup` from command-line style options (files checked to exist)."""
    for what, p in (("model", model), ("motion", motion), ("external loads", external_loads)):
        if p is not None and not Path(p).is_file():
            raise SetupFileError(p, what, "file not found")
    return IDSetup(
        path=None,
        name=Path(motion).stem,
        model_file=Path(model),
        coordinates_file=Path(motion),
        external_loads_file=Path(external_loads) if external_loads is not None else None,
        time_range=(-np.inf if start is None else start, np.inf if end is None else end),
        lowpass_hz=lowpass_hz,
    )
