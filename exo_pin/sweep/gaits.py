"""The gaits of a sweep: files, a folder of files, or the normative variants.

``default-variants`` are gaitutils' normative ``normal.gcd`` curves: the mean, the mean ±1 SD and
±2 SD (every joint shifted by the same multiple of its own SD), each at three stride times (the
file's and ±15 %), 15 gaits. Every gait is fitted (eq. 21) and sampled once, uniformly over one
period; the samples are what the workers receive.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import GaitFileError
from ..gait import GaitCycle, GaitTrial, fit_gait, load_default_gait, load_gait

__all__ = [
    "GAIT_SUFFIXES",
    "SD_MULTIPLES",
    "STRIDE_FACTORS",
    "SweepGait",
    "default_variants",
    "load_sweep_gaits",
]

SD_MULTIPLES = (-2.0, -1.0, 0.0, 1.0, 2.0)
STRIDE_FACTORS = (0.85, 1.0, 1.15)
GAIT_SUFFIXES = (".mot", ".sto", ".gcd", ".csv")


@dataclass(frozen=True)
class SweepGait:
    """One gait cycle, sampled: what a worker needs to evaluate a design on it.

    Attributes:
        name: a short label (file name, or ``normal+1SD@1.12s``).
        time_s: uniform samples over one period ``[0, T)`` ``(N,)``.
        q_act, v_act, a_act: ``θ, θ̇, θ̈`` of the four human joints ``(N, 4)``.
        period_s: the period [s].
    """

    name: str
    time_s: NDArray[np.float64]
    q_act: NDArray[np.float64]
    v_act: NDArray[np.float64]
    a_act: NDArray[np.float64]
    period_s: float


def _sampled(name: str, trial: GaitTrial, cycle: GaitCycle, n_samples: int) -> SweepGait:
    fit = fit_gait(trial, cycle)
    t = np.arange(n_samples) * fit.period_s / n_samples
    th, dth, ddth = fit.evaluate(t)
    return SweepGait(name, t, th, dth, ddth, float(fit.period_s))


def default_variants(n_samples: int, side: str = "r") -> list[SweepGait]:
    """The 15 normative variants (mean, ±1 SD, ±2 SD; three stride times)."""
    trial, cycle0 = load_default_gait(side)
    if trial.angles_sd_rad is None:
        raise GaitFileError(f"{trial.source}: the default gait file carries no SD curves")
    base_stride = float(cycle0.end_s - cycle0.start_s)
    out = []
    for factor in STRIDE_FACTORS:
        stride = base_stride * factor
        trial_t, cycle = load_default_gait(side, stride_time_s=stride)
        assert trial_t.angles_sd_rad is not None
        for m in SD_MULTIPLES:
            shifted = dataclasses.replace(
                trial_t, angles_rad=trial_t.angles_rad + m * trial_t.angles_sd_rad
            )
            label = "normal" if m == 0 else f"normal{m:+.0f}SD"
            out.append(_sampled(f"{label}@{stride:.3f}s", shifted, cycle, n_samples))
    return out


def load_sweep_gaits(spec: list[str], n_samples: int, side: str = "r") -> list[SweepGait]:
    """Gaits from files, folders (their ``.mot .sto .gcd .csv`` files) or ``default-variants``.

    Raises:
        GaitFileError: a path that does not exist, a folder without gait files, or a file
            that cannot be read (the reader's message names the file and column).
    """
    out: list[SweepGait] = []
    for item in spec:
        if item == "default-variants":
            out += default_variants(n_samples, side)
            continue
        path = Path(item)
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.suffix.lower() in GAIT_SUFFIXES)
            files = [p for p in files if not p.name.endswith("_grf.mot")]
            if not files:
                raise GaitFileError(
                    f"{path}: no gait file ({', '.join(GAIT_SUFFIXES)}) in this folder"
                )
        elif path.is_file():
            files = [path]
        else:
            raise GaitFileError(f"{path}: no such gait file or folder")
        for f in files:
            trial, cycle = load_gait(f, side=side)
            out.append(_sampled(f.name, trial, cycle, n_samples))
    names = [g.name for g in out]
    for i, g in enumerate(out):  # unique labels
        if names.count(g.name) > 1:
            out[i] = dataclasses.replace(g, name=f"{g.name}#{names[: i + 1].count(g.name)}")
    return out
