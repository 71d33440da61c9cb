"""Gait events from ground reactions: heel strikes, toe offs and stance per foot.

A foot is in stance while the vertical ground reaction on it exceeds a threshold (20 N by
default, above force-plate noise and far below body weight). The vertical is the direction
opposite to the model's gravity. Events are the threshold crossings, located by linear
interpolation between the samples of the GRF data file; a stance that runs into the start or
the end of the data has no heel strike or toe off there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .external_loads import ExternalLoads

__all__ = ["DEFAULT_THRESHOLD_N", "FootEvents", "foot_events", "side_of"]

DEFAULT_THRESHOLD_N = 20.0


@dataclass(frozen=True)
class FootEvents:
    """The events of one foot (one ExternalForce).

    Attributes:
        side: ``"r"``, ``"l"`` (from the body's suffix) or the ExternalForce's name.
        body: the body the force is applied to.
        heel_strikes: times [s] the vertical force rises through the threshold.
        toe_offs: times [s] it falls through it.
        stance: (start, end) [s] of every interval above the threshold.
        threshold_N: the threshold used.
    """

    side: str
    body: str
    heel_strikes: tuple[float, ...]
    toe_offs: tuple[float, ...]
    stance: tuple[tuple[float, float], ...]
    threshold_N: float

    def cycle(self, t0: float, t1: float) -> tuple[float, float] | None:
        """The first gait cycle (heel strike to the next heel strike) inside ``[t0, t1]``."""
        inside = [t for t in self.heel_strikes if t0 <= t <= t1]
        return (inside[0], inside[1]) if len(inside) >= 2 else None

    def as_dict(self) -> dict[str, object]:
        """A JSON-ready dict."""
        return {
            "side": self.side,
            "body": self.body,
            "threshold_N": self.threshold_N,
            "heel_strikes_s": list(self.heel_strikes),
            "toe_offs_s": list(self.toe_offs),
            "stance_s": [list(s) for s in self.stance],
        }


def side_of(body: str, fallback: str) -> str:
    """``calcn_r`` → ``r``, ``calcn_l`` → ``l``; otherwise ``fallback``."""
    for suffix in ("_r", "_l"):
        if body.endswith(suffix):
            return suffix[1]
    return fallback


def _crossing(t: np.ndarray, f: np.ndarray, i: int, level: float) -> float:
    """Time between samples ``i`` and ``i + 1`` where ``f`` crosses ``level``."""
    df = f[i + 1] - f[i]
    s = 0.0 if df == 0 else (level - f[i]) / df
    return float(t[i] + s * (t[i + 1] - t[i]))


def foot_events(
    loads: ExternalLoads,
    gravity: np.ndarray,
    threshold_N: float = DEFAULT_THRESHOLD_N,
) -> tuple[FootEvents, ...]:
    """Heel strikes, toe offs and stance of every ExternalForce that applies a force.

    Only forces expressed in ground are used (a body-expressed force has no fixed vertical).

    Args:
        loads: the external loads (their raw data samples are used).
        gravity: (3,) the model's gravity; vertical = −gravity / |gravity|.
        threshold_N: the vertical force above which the foot is in stance.
    """
    g = np.asarray(gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 1.0, 0.0])
    t = loads.data.time
    out = []
    for spec in loads.forces:
        if not spec.force_columns or spec.force_in != "ground":
            continue
        force = np.column_stack([loads.data.column(c) for c in spec.force_columns])
        fv = force @ up
        above = fv > threshold_N
        rises = np.flatnonzero(~above[:-1] & above[1:])
        falls = np.flatnonzero(above[:-1] & ~above[1:])
        strikes = tuple(_crossing(t, fv, int(i), threshold_N) for i in rises)
        offs = tuple(_crossing(t, fv, int(i), threshold_N) for i in falls)
        starts = ([float(t[0])] if above[0] else []) + list(strikes)
        ends = list(offs) + ([float(t[-1])] if above[-1] else [])
        out.append(
            FootEvents(
                side=side_of(spec.body, spec.name),
                body=spec.body,
                heel_strikes=strikes,
                toe_offs=offs,
                stance=tuple(zip(starts, ends, strict=True)),
                threshold_N=float(threshold_N),
            )
        )
    return tuple(out)
