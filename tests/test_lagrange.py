"""The independent Lagrange model against hand formulas and an independent NumPy mechanics.

The reference quantities here are rebuilt from the NumPy closed form
(:func:`exo_pin.mechanism.kinematics.closed_form`): centres of mass and body angles from the points,
written out again in this file, differentiated by finite differences. Nothing here uses
Pinocchio (the Pinocchio cross-check lives in ``test_dynamics_vs_lagrange.py``).
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
import pytest

from exo_pin.dynamics.lagrange import BODIES, LagrangeModel, build_lagrange
from exo_pin.errors import ParameterError
from exo_pin.mechanism.kinematics import closed_form, spring_reference_length_m
from exo_pin.mechanism.params import LegParams

K_STUDY = 2000.0  # the study's k = 2 N/mm [N/m]
K_OPT = 5799.5  # the study's optimum 5.7995 N/mm [N/m]

# Ranges for random configurations [deg]: inside the study's §5.2 box, where the leg assembles.
LO_DEG = np.array([-20.0, -25.0, -5.0, -20.0])
HI_DEG = np.array([20.0, 35.0, 50.0, 20.0])


@pytest.fixture(scope="module")
def params() -> LegParams:
    return LegParams()


@pytest.fixture(scope="module")
def model(params: LegParams) -> LagrangeModel:
    return build_lagrange(params)


def _configurations(rng: np.random.Generator, n: int, params: LegParams) -> np.ndarray:
    theta = np.radians(rng.uniform(LO_DEG, HI_DEG, size=(4 * n, 4)))
    pose = closed_form(theta, params, check=False)
    lo, hi = params.stroke_m
    margin = 0.005  # [m] inside the stroke, so finite-difference steps stay feasible
    with np.errstate(invalid="ignore"):
        inside = (pose.spring_length_m > lo + margin) & (pose.spring_length_m < hi - margin)
    theta = theta[pose.feasible & inside]
    assert theta.shape[0] >= n
    return theta[:n]


# An independent NumPy mechanics of the eight bodies ------------------------------------------


def _direction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Direction angle of ``a→b`` from the down vertical toward +x [rad]."""
    d = b - a
    return np.arctan2(d[..., 0], d[..., 1])


def numpy_bodies(theta: np.ndarray, p: LegParams) -> dict[str, tuple[float, float, np.ndarray]]:
    """Each body → (mass [kg], length [m], [x_com, y_com, angle] with shape (..., 3))."""
    pose = closed_form(theta, p)
    P = pose.points_m
    L = p.lengths_m
    cs = _direction(P["A6"], P["A5"])
    u = np.stack([np.sin(cs), np.cos(cs)], axis=-1)
    rows = {
        "waist": (p.m2_kg, L["l1"], 0.5 * (P["A1"] + P["A2"]), _direction(P["A1"], P["A2"])),
        "thigh": (p.m3_kg, L["l2"], 0.5 * (P["A2"] + P["A3"]), _direction(P["A2"], P["A3"])),
        "shank": (p.m4_kg, L["l3"], 0.5 * (P["A3"] + P["A4"]), _direction(P["A3"], P["A4"])),
        "foot": (p.m8_kg, L["l8"], 0.5 * (P["A4"] + P["toe"]), _direction(P["A4"], P["toe"])),
        "rear_strut": (p.m5_kg, L["l4"], 0.5 * P["A6"], _direction(P["O"], P["A6"])),
        "rear_link": (p.m6_kg, L["l5"], 0.5 * (P["A6"] + P["A3"]), _direction(P["A6"], P["A3"])),
        "cs_cylinder": (p.m7_cylinder_kg, L["l6"], P["A6"] + 0.5 * L["l6"] * u, cs),
        "cs_rod": (p.m7_rod_kg, L["l7"], P["A5"] - 0.5 * L["l7"] * u, cs),
    }
    return {
        k: (m, length, np.concatenate([c, a[..., None]], axis=-1))
        for k, (m, length, c, a) in rows.items()
    }


def _states(theta: np.ndarray, p: LegParams) -> np.ndarray:
    """``[x_com, y_com, angle]`` of the bodies in the order of ``BODIES``, shape (8, ..., 3)."""
    bodies = numpy_bodies(theta, p)
    return np.stack([bodies[name][2] for name in BODIES])


def _masses_lengths(p: LegParams) -> tuple[np.ndarray, np.ndarray]:
    bodies = numpy_bodies(np.zeros(4), p)
    return (
        np.array([bodies[name][0] for name in BODIES]),
        np.array([bodies[name][1] for name in BODIES]),
    )


def numpy_spring_length(theta: np.ndarray, p: LegParams) -> np.ndarray:
    P = closed_form(theta, p).points_m
    return np.linalg.norm(P["A5"] - P["A6"], axis=-1)


def numpy_potential(theta: np.ndarray, p: LegParams, k: float, F0: float) -> np.ndarray:
    """Gravity (``−Σ m g y``) plus spring ``−F0 ΔL + ½ k ΔL²`` energy [J]."""
    V = sum(-m * p.g_m_s2 * s[..., 1] for m, _, s in numpy_bodies(theta, p).values())
    dL = numpy_spring_length(theta, p) - spring_reference_length_m(p)
    return V - F0 * dL + 0.5 * k * dL**2


def d1(f: Callable[[Any], np.ndarray], x: Any, h: float) -> np.ndarray:
    """First derivative of ``f`` at ``x`` along its argument, five-point central stencil."""
    return (-f(x + 2 * h) + 8 * f(x + h) - 8 * f(x - h) + f(x - 2 * h)) / (12 * h)


def d2(f: Callable[[Any], np.ndarray], x: Any, h: float) -> np.ndarray:
    """Second derivative, five-point central stencil."""
    return (-f(x + 2 * h) + 16 * f(x + h) - 30 * f(x) + 16 * f(x - h) - f(x - 2 * h)) / (12 * h**2)


def gradient_fd(f: Callable[[np.ndarray], Any], theta: np.ndarray, h: float = 1e-3) -> np.ndarray:
    """∂f/∂θ_i for one configuration, shape ``f.shape + (4,)``."""
    cols = []
    for i in range(4):
        e = np.zeros(4)
        e[i] = 1.0
        cols.append(d1(lambda s, e=e: np.asarray(f(theta + s * e)), 0.0, h))
    return np.stack(cols, axis=-1)


class Trajectory:
    """Smooth periodic joint motion ``θ(t) = θ0 + A sin(ω t + φ)``, period ``T`` [s]."""

    def __init__(self, rng: np.random.Generator, period_s: float = 1.1) -> None:
        self.period_s = period_s
        self.w = 2 * np.pi / period_s * np.array([1.0, 1.0, 2.0, 1.0])
        self.th0 = np.radians([0.0, 5.0, 15.0, 0.0])
        self.amp = np.radians(rng.uniform(8.0, 15.0, size=4))
        self.phase = rng.uniform(0, 2 * np.pi, size=4)

    def theta(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)[..., None]
        return self.th0 + self.amp * np.sin(self.w * t + self.phase)

    def dtheta(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)[..., None]
        return self.amp * self.w * np.cos(self.w * t + self.phase)

    def ddtheta(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)[..., None]
        return -self.amp * self.w**2 * np.sin(self.w * t + self.phase)


def _eval(fun: ca.Function, n: int, *args: Any) -> np.ndarray:
    """Evaluate a CasADi function on n samples given as (n, ·) arrays or scalars."""
    cols = [np.asarray(a, dtype=float).reshape(n, -1).T if np.ndim(a) else a for a in args]
    return np.asarray(fun.map(n)(*cols), dtype=float).T


# Tests ------------------------------------------------------------------------------------


def test_importing_the_model_does_not_load_pinocchio():
    code = (
        "import sys, exo_pin.dynamics.lagrange; assert 'pinocchio' not in sys.modules, 'pinocchio'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_ankle_gravity_torque_by_hand(model, params):
    # θ = 0: the foot points forward, horizontal; its weight m8·g acts l8/2 ahead of the ankle
    # and pulls the toe down, i.e. toward θ4 < 0, so holding it takes τ4 = +m8·g·l8/2.
    tau = np.asarray(model.torques(np.zeros(4), np.zeros(4), np.zeros(4), K_STUDY, 0.0)).ravel()
    assert tau[3] == pytest.approx(params.m8_kg * params.g_m_s2 * params.l8_mm / 2000, abs=1e-12)
    assert tau[3] == pytest.approx(4.4145, abs=1e-9)  # 3 kg · 9.81 m/s² · 0.15 m


def test_foot_swinging_alone_is_a_compound_pendulum(model, params, rng):
    # With the hip, waist and knee at rest only the foot moves, about the fixed ankle:
    # τ4 = (m8 l8²/3) θ̈4 + m8 g (l8/2) sin φ_foot, φ_foot = θ1 + θ2 − θ3 + θ4 + 90°,
    # whatever θ̇4 (the foot's inertia about the ankle does not change).
    m8, l8, g = params.m8_kg, params.l8_mm / 1000, params.g_m_s2
    for theta in _configurations(rng, 20, params):
        dth = np.array([0.0, 0.0, 0.0, rng.normal(0, 3)])
        ddth = np.array([0.0, 0.0, 0.0, rng.normal(0, 30)])
        tau = np.asarray(model.torques(theta, dth, ddth, K_OPT, 40.0)).ravel()
        phi_foot = theta[0] + theta[1] - theta[2] + theta[3] + np.pi / 2
        expected = m8 * l8**2 / 3 * ddth[3] + m8 * g * l8 / 2 * np.sin(phi_foot)
        assert tau[3] == pytest.approx(expected, abs=1e-11)


def test_front_chain_alone_is_a_compound_double_pendulum(params, rng):
    # Rear chain and CS (nearly) massless, no spring: with the knee and ankle locked the leg is
    # a double pendulum, the waist link (m2, l1) about A1 and the rigid thigh+shank+foot body B
    # about A2, in absolute angles q1 = θ1, q2 = θ1 + θ2. B's centre of mass is at
    # A2 + c·d(q2 + δ); its inertia about it is I_B (parallel-axis theorem).
    tiny = 1e-12
    p = params.replace(m5_kg=tiny, m6_kg=tiny, m7_cylinder_kg=tiny, m7_rod_kg=tiny)
    model = build_lagrange(p)
    L = p.lengths_m
    l1, l2, l3, l8, g = L["l1"], L["l2"], L["l3"], L["l8"], p.g_m_s2
    m2 = p.m2_kg
    for theta in _configurations(rng, 10, p):
        t3, t4 = theta[2], theta[3]

        def d(phi):
            return np.array([np.sin(phi), np.cos(phi)])

        # B at q2 = 0: points relative to A2.
        parts = [
            (p.m3_kg, l2, d(0.0) * l2 / 2),
            (p.m4_kg, l3, d(0.0) * l2 + d(-t3) * l3 / 2),
            (p.m8_kg, l8, d(0.0) * l2 + d(-t3) * l3 + d(-t3 + t4 + np.pi / 2) * l8 / 2),
        ]
        mB = sum(m for m, _, _ in parts)
        r = sum(m * s for m, _, s in parts) / mB
        c, delta = np.hypot(*r), np.arctan2(r[0], r[1])
        IB = sum(m * length**2 / 12 + m * np.sum((s - r) ** 2) for m, length, s in parts)

        dq = rng.normal(0, 2, size=2)
        ddq = rng.normal(0, 20, size=2)
        q1, q2 = theta[0], theta[0] + theta[1]
        A, B, C = m2 * l1**2 / 3 + mB * l1**2, mB * l1 * c, mB * c**2 + IB
        D = q1 - q2 - delta
        Q1 = (
            A * ddq[0]
            + B * np.cos(D) * ddq[1]
            + B * np.sin(D) * dq[1] ** 2
            + g * (m2 * l1 / 2 + mB * l1) * np.sin(q1)
        )
        Q2 = (
            C * ddq[1]
            + B * np.cos(D) * ddq[0]
            - B * np.sin(D) * dq[0] ** 2
            + g * mB * c * np.sin(q2 + delta)
        )
        dth = np.array([dq[0], dq[1] - dq[0], 0.0, 0.0])
        ddth = np.array([ddq[0], ddq[1] - ddq[0], 0.0, 0.0])
        tau = np.asarray(model.torques(theta, dth, ddth, 0.0, 0.0)).ravel()
        # τ·δθ = Q1 δq1 + Q2 δq2 with δq1 = δθ1, δq2 = δθ1 + δθ2.
        np.testing.assert_allclose(tau[:2], [Q1 + Q2, Q2], rtol=0, atol=1e-9)  # measured ~6e-11


@pytest.mark.parametrize(("k", "F0"), [(K_STUDY, 0.0), (K_OPT, 60.0), (0.0, -80.0)])
def test_static_torques_are_the_gradient_of_the_potential(model, params, rng, k, F0):
    worst = 0.0
    for theta in _configurations(rng, 25, params):
        tau = np.asarray(model.torques(theta, np.zeros(4), np.zeros(4), k, F0)).ravel()
        grad = gradient_fd(lambda x: numpy_potential(x, params, k, F0), theta)
        worst = max(worst, float(np.max(np.abs(tau - grad))))
    assert worst < 1e-8  # [N·m]; measured ~1e-10


def test_torques_satisfy_dalembert_on_independent_numpy_mechanics(model, params, rng):
    # τ·δθ = Σ_b [m_b (a_b − g e_y)·δc_b + I_b φ̈_b δφ_b] − F δL, every acceleration a_b and
    # φ̈_b by finite differences in time of the NumPy closed form along θ(t).
    traj = Trajectory(rng)
    g, l_ref = params.g_m_s2, spring_reference_length_m(params)
    k, F0 = K_OPT, 25.0
    ht = 5e-4  # [s]
    times = rng.uniform(0, traj.period_s, size=12)
    tau = model.torques_batch(
        traj.theta(times), traj.dtheta(times), traj.ddtheta(times), k_N_per_m=k, F0_N=F0
    )
    mass, length = _masses_lengths(params)
    worst = 0.0
    for n, t in enumerate(times):
        theta = traj.theta(t)
        acc = d2(lambda s: _states(traj.theta(s), params), t, ht)  # (8, 3)
        jac = gradient_fd(lambda x: _states(x, params), theta)  # (8, 3, 4)
        force = mass[:, None] * (acc[:, :2] - np.array([0.0, g]))  # (8, 2)
        ref = np.einsum("bj,bji->i", force, jac[:, :2])
        ref += np.einsum("b,bi->i", mass * length**2 / 12 * acc[:, 2], jac[:, 2])
        L = numpy_spring_length(theta, params)
        ref -= (F0 + k * (l_ref - L)) * gradient_fd(lambda x: numpy_spring_length(x, params), theta)
        worst = max(worst, float(np.max(np.abs(tau[n] - ref))))
    assert worst < 1e-6  # [N·m] against torques up to ~100 N·m; measured ~1e-7


def test_mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy(
    model, params, rng
):
    thetas = _configurations(rng, 50, params)
    for theta in thetas:
        M = np.asarray(model.mass_matrix(theta))
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 1e-2  # [kg·m²]; the smallest seen is ~0.03
        dth = rng.normal(0, 2, size=4)
        T = float(model.kinetic_energy(theta, dth))
        assert T == pytest.approx(0.5 * dth @ M @ dth, rel=1e-13)
        # Independent: every body's velocity by finite differences of the NumPy closed form.
        mass, length = _masses_lengths(params)
        rates = d1(lambda s, th=theta, v=dth: _states(th + s * v, params), 0.0, 1e-3)
        T_ref = np.sum(0.5 * mass * (rates[:, 0] ** 2 + rates[:, 1] ** 2))
        T_ref += np.sum(0.5 * mass * length**2 / 12 * rates[:, 2] ** 2)
        assert T == pytest.approx(T_ref, rel=1e-9)


def test_mass_matrix_at_the_neutral_posture_by_hand(model, params):
    # The ankle row: only the foot moves with θ4; at θ = 0 it points forward, horizontal.
    M = np.asarray(model.mass_matrix(np.zeros(4)))
    m8, l8 = params.m8_kg, params.l8_mm / 1000
    assert M[3, 3] == pytest.approx(m8 * l8**2 / 3, rel=1e-14)
    # θ1, θ2 and θ3 turn the foot about axes A1, A2, A3, all straight above the ankle: the
    # coupling is the foot's inertia about the ankle, with the knee's sign reversed.
    np.testing.assert_allclose(M[3, :3], m8 * l8**2 / 3 * np.array([1.0, 1.0, -1.0]), rtol=1e-13)


def test_energy_balance_along_a_trajectory(model, params, rng):
    traj = Trajectory(rng)
    k, F0 = K_STUDY, 30.0

    def energy(t: np.ndarray) -> np.ndarray:
        """T (model) + V + U_s (independent NumPy) [J]."""
        th, dth = traj.theta(t), traj.dtheta(t)
        T = _eval(model.kinetic_energy, len(t), th, dth).ravel()
        return T + numpy_potential(th, params, k, F0)

    def power(t: np.ndarray) -> np.ndarray:
        tau = model.torques_batch(
            traj.theta(t), traj.dtheta(t), traj.ddtheta(t), k_N_per_m=k, F0_N=F0
        )
        return np.sum(tau * traj.dtheta(t), axis=1)

    # Pointwise: τ·θ̇ = d(T + V + U_s)/dt.
    t = np.linspace(0, traj.period_s, 40)
    dE = d1(energy, t, 1e-4)
    np.testing.assert_allclose(power(t), dE, rtol=0, atol=1e-7)  # [W]; measured ~1e-9

    # Over an arbitrary (non-periodic) interval, Gauss–Legendre: ∫ τ·θ̇ dt = ΔE.
    x, w = np.polynomial.legendre.leggauss(80)
    ta, tb = 0.13, 0.71
    ts = 0.5 * (tb - ta) * x + 0.5 * (tb + ta)
    work = 0.5 * (tb - ta) * np.sum(w * power(ts))
    delta = energy(np.array([tb]))[0] - energy(np.array([ta]))[0]
    assert abs(delta) > 1.0  # [J]: the test has something to balance
    assert work == pytest.approx(delta, abs=1e-8)

    # Over one period (trapezoid on a periodic integrand): the human work plus the spring's
    # work equals the change of kinetic and potential energy, zero.
    n = 1000
    tp = np.arange(n) * traj.period_s / n
    th, dth = traj.theta(tp), traj.dtheta(tp)
    Q_s = _eval(model.spring_generalized_force, n, th, k, F0)
    human = traj.period_s / n * np.sum(power(tp))
    spring = traj.period_s / n * np.sum(Q_s * dth)
    positive = traj.period_s / n * np.sum(np.clip(power(tp), 0, None))
    assert positive > 1.0  # [J]: real work flows in and out over the cycle
    assert abs(human + spring) < 1e-9  # [J]
    assert abs(human) < 1e-9 and abs(spring) < 1e-9


def test_spring_length_and_energy_match_the_closed_form(model, params, rng):
    thetas = _configurations(rng, 50, params)
    L = _eval(model.spring_length, 50, thetas).ravel()
    np.testing.assert_allclose(L, numpy_spring_length(thetas, params), rtol=0, atol=1e-14)
    assert model.L_ref_m == pytest.approx(0.442, abs=5e-4)
    assert float(model.spring_length(np.zeros(4))) == pytest.approx(model.L_ref_m, abs=1e-15)
    U = _eval(model.spring_energy, 50, thetas, K_OPT, 50.0).ravel()
    dL = L - model.L_ref_m
    np.testing.assert_allclose(U, -50.0 * dL + 0.5 * K_OPT * dL**2, rtol=1e-12, atol=1e-12)
    F = _eval(model.spring_force, 50, thetas, K_OPT, 50.0).ravel()
    np.testing.assert_allclose(F, 50.0 + K_OPT * (model.L_ref_m - L), rtol=1e-12)


def test_spring_vanishes_without_stiffness_and_preload(model, params, rng):
    thetas = _configurations(rng, 30, params)
    Q = _eval(model.spring_generalized_force, 30, thetas, 0.0, 0.0)
    assert np.all(Q == 0.0)
    dth, ddth = rng.normal(0, 2, size=(30, 4)), rng.normal(0, 20, size=(30, 4))
    lin = model.torques_batch(thetas, dth, ddth, k_N_per_m=0.0, F0_N=0.0)
    comp = model.torques_batch(thetas, dth, ddth, k_N_per_m=0.0, F0_N=0.0, compression_only=True)
    np.testing.assert_array_equal(lin, comp)
    # The spring does not reach the ankle.
    stiff = model.torques_batch(thetas, dth, ddth, k_N_per_m=K_OPT, F0_N=100.0)
    np.testing.assert_allclose(stiff[:, 3], lin[:, 3], rtol=0, atol=1e-12)
    assert np.max(np.abs(stiff[:, :3] - lin[:, :3])) > 1.0  # [N·m]


def test_torques_are_affine_in_stiffness_and_preload(model, params, rng):
    thetas = _configurations(rng, 30, params)
    dth, ddth = rng.normal(0, 2, size=(30, 4)), rng.normal(0, 20, size=(30, 4))

    def tau(k: float, F0: float) -> np.ndarray:
        return model.torques_batch(thetas, dth, ddth, k_N_per_m=k, F0_N=F0)

    base = tau(0.0, 0.0)
    for (k1, f1), (k2, f2) in [((K_STUDY, 0.0), (K_OPT, 0.0)), ((1500.0, 40.0), (300.0, -90.0))]:
        np.testing.assert_allclose(
            tau(k1, f1) + tau(k2, f2) - base, tau(k1 + k2, f1 + f2), rtol=0, atol=1e-9
        )
    # The spring's share is −F·∂L/∂θ, with ∂L/∂θ from the NumPy closed form.
    for i in range(5):
        L = numpy_spring_length(thetas[i], params)
        dL = gradient_fd(lambda x: numpy_spring_length(x, params), thetas[i])
        F = 70.0 + K_OPT * (model.L_ref_m - L)
        np.testing.assert_allclose(tau(K_OPT, 70.0)[i] - base[i], -F * dL, rtol=0, atol=1e-9)


def test_compression_only_spring_goes_slack_instead_of_pulling(model, params, rng):
    # A negative preload: the spring engages only after 20 mm of compression.
    F0 = -40.0  # [N]
    thetas = _configurations(rng, 200, params)
    n = thetas.shape[0]
    dth, ddth = rng.normal(0, 2, size=(n, 4)), rng.normal(0, 20, size=(n, 4))
    F = _eval(model.spring_force, n, thetas, K_STUDY, F0).ravel()
    pushes, pulls = F > 0, F < 0
    assert pushes.sum() > 10 and pulls.sum() > 10
    comp = model.torques_batch(thetas, dth, ddth, k_N_per_m=K_STUDY, F0_N=F0, compression_only=True)
    lin = model.torques_batch(thetas, dth, ddth, k_N_per_m=K_STUDY, F0_N=F0)
    free = model.torques_batch(thetas, dth, ddth, k_N_per_m=0.0, F0_N=0.0)
    np.testing.assert_allclose(comp[pushes], lin[pushes], rtol=0, atol=1e-12)
    np.testing.assert_allclose(comp[pulls], free[pulls], rtol=0, atol=1e-12)


def test_batch_equals_single_evaluations_and_uses_the_parameter_file_spring(model, params, rng):
    thetas = _configurations(rng, 8, params)
    dth, ddth = rng.normal(0, 2, size=(8, 4)), rng.normal(0, 20, size=(8, 4))
    batch = model.torques_batch(thetas, dth, ddth)  # k = 2 N/mm, F0 = 0 from the file
    for i in range(8):
        one = np.asarray(model.torques(thetas[i], dth[i], ddth[i], K_STUDY, 0.0)).ravel()
        np.testing.assert_allclose(batch[i], one, rtol=1e-14, atol=1e-12)
    single = model.torques_batch(thetas[0], dth[0], ddth[0])
    assert single.shape == (1, 4)


def test_batch_refuses_bad_input(model):
    z = np.zeros((3, 4))
    with pytest.raises(ValueError, match=r"dtheta_rad_s must have the shape of theta_rad \(3, 4\)"):
        model.torques_batch(z, np.zeros((2, 4)), z)
    with pytest.raises(ValueError, match=r"theta_rad must have shape \(N, 4\), however its shape"):
        model.torques_batch(np.zeros((3, 3)), z, z)
    with pytest.raises(ParameterError, match="k_N_per_m must be >= 0, however it is -1.0"):
        model.torques_batch(z, z, z, k_N_per_m=-1.0)
    with pytest.raises(ParameterError, match="F0_N must be finite, however it is nan"):
        model.torques_batch(z, z, z, F0_N=float("nan"))
    with pytest.raises(ParameterError, match="k_N_per_m must be a number, however it is '2'"):
        model.torques_batch(z, z, z, k_N_per_m="2")  # type: ignore[arg-type]
