"""A link as a flexible beam: assumed pinned–pinned bending modes in its chord frame.

The link's floating frame is its chord (first end → second end); its transverse deflection is
``w(x, t) = Σ_n sin(nπx/L)·η_n(t)`` along the normal ``n``, with no axial deformation. The
modes vanish at both pins, so the loop closures and the rigid coordinates of the chain are those
of the rigid model, and with the chain's motion prescribed by the gait each mode obeys
(Galerkin projection of the exact transverse acceleration ``a_rigid·n + ẅ − ω²·w``)::

    m_n·η̈_n + c_n·η̇_n + (k_n − m_n·ω²)·η_n = ∫ sin(nπx/L)·q_n(x) dx

with ``m_n = μL/2``, ``k_n = EI·(nπ/L)⁴·L/2``, ``c_n = 2ζ·√(k_n·m_n)`` and ``q_n`` the normal
component of the rigid link's distributed load ``μ·(g − a(x))`` (:mod:`exo_pin.links.loads`).
The line mass ``μ = m/L`` is the model's (brackets included), not the bare tube's.

The steady (periodic) response over a gait cycle is found by Fourier collocation on the
uniform samples; :func:`simulate_modes` integrates the same equations in time (free vibration,
cross-checks).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.integrate
import scipy.linalg
from numpy.typing import NDArray

from ..errors import ExoPinError
from .loads import LinkLoads
from .sections import TubeSection

__all__ = [
    "ModalBeam",
    "ModalResponse",
    "fe_frequencies_hz",
    "modal_forcing",
    "periodic_interpolant",
    "periodic_response",
    "simulate_modes",
]


@dataclass(frozen=True)
class ModalBeam:
    """A pinned–pinned Euler–Bernoulli beam with its first ``n_modes`` bending modes.

    Attributes:
        link: which link it models.
        length_m: the pin-to-pin length.
        mass_per_length_kg_m: ``μ``.
        EI_Nm2: the bending stiffness.
        n_modes: how many modes (1–3 in the study; more for convergence checks).
        damping_ratio: ``ζ`` of every mode.
    """

    link: str
    length_m: float
    mass_per_length_kg_m: float
    EI_Nm2: float
    n_modes: int = 3
    damping_ratio: float = 0.0

    def __post_init__(self) -> None:
        if not 1 <= self.n_modes <= 50:
            raise ExoPinError(f"n_modes must be 1 … 50, however it is {self.n_modes}")

    @classmethod
    def of_link(
        cls, loads: LinkLoads, section: TubeSection, n_modes: int = 3, damping: bool = True
    ) -> ModalBeam:
        """The beam of a link: its length and mass, the section's ``E·I`` and damping."""
        return cls(
            link=loads.link,
            length_m=loads.length_m,
            mass_per_length_kg_m=loads.mass_kg / loads.length_m,
            EI_Nm2=section.EI_Nm2,
            n_modes=n_modes,
            damping_ratio=section.modal_damping_ratio if damping else 0.0,
        )

    @property
    def mode_numbers(self) -> NDArray[np.float64]:
        return np.arange(1, self.n_modes + 1, dtype=float)

    @property
    def modal_mass_kg(self) -> NDArray[np.float64]:
        """``m_n = μ·L/2`` (the modes are ``sin(nπx/L)``, unit amplitude)."""
        return np.full(self.n_modes, self.mass_per_length_kg_m * self.length_m / 2)

    @property
    def modal_stiffness_N_m(self) -> NDArray[np.float64]:
        """``k_n = E·I·(nπ/L)⁴·L/2``."""
        return self.EI_Nm2 * (self.mode_numbers * math.pi / self.length_m) ** 4 * self.length_m / 2

    @property
    def modal_damping_N_s_m(self) -> NDArray[np.float64]:
        return 2 * self.damping_ratio * np.sqrt(self.modal_stiffness_N_m * self.modal_mass_kg)

    @property
    def frequencies_hz(self) -> NDArray[np.float64]:
        """``√(k_n/m_n)/(2π)`` (equal to ``(nπ)²·√(EI/(μL⁴))/(2π)``)."""
        return np.sqrt(self.modal_stiffness_N_m / self.modal_mass_kg) / (2 * math.pi)

    def shapes(self, x_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """``sin(nπx/L)``, shape ``(n_modes, X)``."""
        x = np.asarray(x_m, dtype=float)
        return np.sin(np.outer(self.mode_numbers, x) * math.pi / self.length_m)

    def projections(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``∫ φ_n dx`` and ``∫ x·φ_n dx`` over ``[0, L]``, each ``(n_modes,)``."""
        n, length = self.mode_numbers, self.length_m
        sign = (-1.0) ** n
        return length * (1 - sign) / (n * math.pi), -(length**2) * sign / (n * math.pi)


def fe_frequencies_hz(beam: ModalBeam, n_elements: int = 40) -> NDArray[np.float64]:
    """The first ``n_modes`` frequencies of the pinned–pinned beam by finite elements [Hz].

    Hermite-cubic Euler–Bernoulli elements with consistent mass; an independent route to
    :attr:`ModalBeam.frequencies_hz` (the error falls as ``h⁴``).
    """
    h = beam.length_m / n_elements
    hh = h * h
    ke = (beam.EI_Nm2 / h**3) * np.array(
        [
            [12, 6 * h, -12, 6 * h],
            [6 * h, 4 * hh, -6 * h, 2 * hh],
            [-12, -6 * h, 12, -6 * h],
            [6 * h, 2 * hh, -6 * h, 4 * hh],
        ]
    )
    me = (beam.mass_per_length_kg_m * h / 420) * np.array(
        [
            [156, 22 * h, 54, -13 * h],
            [22 * h, 4 * hh, 13 * h, -3 * hh],
            [54, 13 * h, 156, -22 * h],
            [-13 * h, -3 * hh, -22 * h, 4 * hh],
        ]
    )
    ndof = 2 * (n_elements + 1)
    K, M = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    for e in range(n_elements):
        idx = slice(2 * e, 2 * e + 4)
        K[idx, idx] += ke
        M[idx, idx] += me
    keep = [d for d in range(ndof) if d not in (0, ndof - 2)]  # pins: no transverse motion
    omega2 = scipy.linalg.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(omega2[: beam.n_modes]) / (2 * math.pi)


def modal_forcing(
    beam: ModalBeam, loads: LinkLoads
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The modal forces ``∫ φ_n·q_n dx`` [N] ``(N, n_modes)`` and the link's ``ω`` ``(N,)``."""
    normal = loads.normal
    q0n = np.sum(loads.load0_N_m * normal, axis=1)
    q1n = np.sum(loads.load1_N_m2 * normal, axis=1)
    p0, p1 = beam.projections()
    return np.outer(q0n, p0) + np.outer(q1n, p1), loads.angular_vel_rad_s


def _spectral_derivatives(n: int, period_s: float) -> tuple[NDArray[np.float64], ...]:
    """First and second Fourier differentiation matrices on ``n`` uniform periodic samples."""
    k = np.fft.fftfreq(n, d=1.0 / n) * (2 * math.pi / period_s)
    k1 = k.copy()
    if n % 2 == 0:
        k1[n // 2] = 0.0  # the Nyquist mode has no real first derivative
        k[n // 2] = abs(k[n // 2])
    eye = np.eye(n)
    d1 = np.real(np.fft.ifft(1j * k1[:, None] * np.fft.fft(eye, axis=0), axis=0))
    d2 = np.real(np.fft.ifft(-(k[:, None] ** 2) * np.fft.fft(eye, axis=0), axis=0))
    return d1, d2


@dataclass(frozen=True)
class ModalResponse:
    """The modal coordinates of a beam over the samples, each ``(N, n_modes)`` [m, m/s, m/s²]."""

    beam: ModalBeam
    time_s: NDArray[np.float64]
    eta: NDArray[np.float64]
    eta_dot: NDArray[np.float64]
    eta_ddot: NDArray[np.float64]

    def deflection_m(self, x_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """``w(x, t)`` along the normal ``n``, ``(N, X)``."""
        return self.eta @ self.beam.shapes(x_m)

    def peak(self, n_x: int = 201) -> tuple[float, float, float]:
        """``max |w|`` [m], its time [s] and its station [m]."""
        x = np.linspace(0, self.beam.length_m, n_x)
        w = np.abs(self.deflection_m(x))
        i, j = np.unravel_index(int(np.argmax(w)), w.shape)
        return float(w[i, j]), float(self.time_s[i]), float(x[j])


def periodic_response(
    beam: ModalBeam,
    time_s: NDArray[np.float64],
    period_s: float,
    omega_rad_s: NDArray[np.float64],
    force_N: NDArray[np.float64],
) -> ModalResponse:
    """The periodic response to periodic forcing sampled at ``t_i = i·T/N``.

    Solves ``(m·D² + c·D + diag(k − m·ω²))·η = f`` per mode with Fourier differentiation
    matrices ``D``; exact for band-limited data, spectrally accurate for smooth data.

    Raises:
        ExoPinError: the collocation system is singular (a mode is at resonance).
    """
    n = time_s.size
    d1, d2 = _spectral_derivatives(n, period_s)
    eta = np.empty((n, beam.n_modes))
    m, k, c = beam.modal_mass_kg, beam.modal_stiffness_N_m, beam.modal_damping_N_s_m
    for j in range(beam.n_modes):
        lhs = m[j] * d2 + c[j] * d1 + np.diag(k[j] - m[j] * omega_rad_s**2)
        if np.linalg.cond(lhs) > 1e12:
            raise ExoPinError(
                f"{beam.link}: mode {j + 1} ({beam.frequencies_hz[j]:.3g} Hz) is at resonance "
                f"with a harmonic of the gait (period {period_s:.4g} s); the periodic response "
                "does not exist without damping",
                hint="give the modes damping (modal_damping_ratio in the [links] table) or "
                "choose another tube",
            )
        eta[:, j] = np.linalg.solve(lhs, force_N[:, j])
    return ModalResponse(beam, np.asarray(time_s, float), eta, d1 @ eta, d2 @ eta)


def periodic_interpolant(
    time_s: NDArray[np.float64], values: NDArray[np.float64], period_s: float
) -> Callable[[float], NDArray[np.float64]]:
    """The trigonometric interpolant of samples at ``t_i = i·T/N`` (values ``(N, ...)``)."""
    n = time_s.size
    coef = np.fft.fft(np.asarray(values, dtype=float), axis=0) / n
    k = np.fft.fftfreq(n, d=1.0 / n)
    if n % 2 == 0:
        k[n // 2] = 0.0
        coef[n // 2] = coef[n // 2].real  # split the Nyquist term as cos
    w = 2 * math.pi / period_s

    def at(t: float) -> NDArray[np.float64]:
        phase = np.exp(1j * k * w * (t - time_s[0]))
        if n % 2 == 0:
            phase[n // 2] = math.cos(n / 2 * w * (t - time_s[0]))
        return np.real(np.tensordot(phase, coef, axes=(0, 0)))

    return at


def simulate_modes(
    beam: ModalBeam,
    t_eval: NDArray[np.float64],
    omega_rad_s: Callable[[float], float],
    force_N: Callable[[float], NDArray[np.float64]],
    eta0: NDArray[np.float64],
    eta_dot0: NDArray[np.float64],
    *,
    rtol: float = 1e-10,
    atol: float = 1e-14,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Integrate the modal equations in time (DOP853); ``η`` and ``η̇`` at ``t_eval``.

    Raises:
        ExoPinError: the integrator failed (its message is passed on).
    """
    m, k, c = beam.modal_mass_kg, beam.modal_stiffness_N_m, beam.modal_damping_N_s_m
    nm = beam.n_modes

    def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        eta, eta_dot = y[:nm], y[nm:]
        acc = (force_N(t) - c * eta_dot - (k - m * omega_rad_s(t) ** 2) * eta) / m
        return np.concatenate([eta_dot, acc])

    sol = scipy.integrate.solve_ivp(
        rhs,
        (float(t_eval[0]), float(t_eval[-1])),
        np.concatenate([eta0, eta_dot0]),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise ExoPinError(f"{beam.link}: the modal integration failed: {sol.message}")
    return sol.y[:nm].T, sol.y[nm:].T
