"""The cuffs' limits as constraints on a spring's design: affine in each side's CS force.

Every strap's axial and normal force is ``c(t) = c_b(t) + Σ_s F_s(t)·h_s(t)`` (the pin reactions
are affine in the CS forces, :func:`~exo_pin.wearer.cuffs.cuff_response`), so its axial comfort
limit and its pressure limit (normal force over the area) are
:class:`~exo_pin.wearer.spring_limits.LinearLimit` rows for the spring design.
"""

from __future__ import annotations

import numpy as np

from .cuff_straps import Attachment
from .cuffs import added_kinematics, cuff_response, cuff_wrenches
from .device import WearerModel
from .inverse import WearerMoments
from .motion import WearerMotion
from .spring_limits import LinearLimit

__all__ = ["cuff_limits"]


def cuff_limits(
    wm: WearerModel,
    motion: WearerMotion,
    moments: WearerMoments,
    attachments: tuple[Attachment, ...],
    sides: tuple[str, ...] | None = None,
    pin_slope: dict[str, np.ndarray] | None = None,
) -> tuple[LinearLimit, ...]:
    """Per strap with a limit: ``cuff <name> <side> axial`` (``|axial| ≤ axial_limit_N``) and
    ``cuff <name> <side> pressure`` (``|normal| ≤ pressure_limit_kPa·area``, in N; ``scale``
    turns it into kPa).

    Args:
        wm, motion: the device on the wearer and its motion.
        moments: the moments without spring on that motion (the limits' ``base``).
        attachments: the straps.
        sides: the order of the slopes' rows (default: ``wm.legs``'s, as the spring design's).
        pin_slope: the pin reactions' slope per side, when known (the compiled route's).
    """
    order = tuple(wm.legs) if sides is None else sides
    kin = added_kinematics(wm, motion)  # once, for the base and every slope
    base = cuff_wrenches(wm, motion, moments, attachments, kin=kin)
    slopes = cuff_response(wm, motion, attachments, pin_slope=pin_slope, kin=kin)
    out = []
    for c in base.cuffs:
        a = c.attachment
        if a.axial_limit_N is not None:
            slope = np.stack([slopes[s][a.label].axial_N for s in order])
            out.append(
                LinearLimit(f"cuff {a.name} {a.side} axial", c.axial_N, slope, a.axial_limit_N)
            )
        if a.pressure_limit_kPa is not None:
            slope = np.stack([slopes[s][a.label].normal_N for s in order])
            out.append(
                LinearLimit(
                    f"cuff {a.name} {a.side} pressure",
                    c.normal_N,
                    slope,
                    a.pressure_limit_kPa * 1000.0 * a.area_m2,
                    "N",
                    1.0 / (1000.0 * a.area_m2),
                )
            )
    return tuple(out)
