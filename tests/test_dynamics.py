"""The closed-chain inverse dynamics against forward dynamics, virtual work and energy."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exo_pin.dynamics.inverse import (
    Trajectory,
    close_trajectory,
    inverse_dynamics,
    passive_forces,
    work_per_joint,
)
from exo_pin.dynamics.leg_torques import leg_torques
from exo_pin.dynamics.simulate import ForwardDynamics, simulate
from exo_pin.dynamics.spring import SpringLaw
from exo_pin.errors import ClosureError, ParameterError, StrokeError
from exo_pin.mechanism.closure import solve_closure

PERIOD = 1.1
OMEGA = 2 * np.pi / PERIOD
# A gait-like periodic motion: waist ±3°, hip −10…30°, knee 5…55°, ankle ±10°.
OFFSET = np.radians([0.0, 10.0, 30.0, 0.0])
AMP = np.radians([3.0, 20.0, 25.0, 10.0])
PHASE = np.array([0.0, 0.0, -1.2, 0.8])


def motion(t):
    t = np.asarray(t, dtype=float)[..., None]
    arg = OMEGA * t + PHASE
    return (OFFSET + AMP * np.sin(arg), AMP * OMEGA * np.cos(arg), -AMP * OMEGA**2 * np.sin(arg))


def trajectory(n=200):
    t = np.arange(n) * PERIOD / n
    return Trajectory(t, *motion(t), source="a synthetic gait")


@pytest.fixture(scope="module")
def spring(leg):
    return SpringLaw.from_user(2.0, 15.0, leg.spring_reference_length_m)


@pytest.fixture(scope="module")
def result(leg, spring):
    return leg_torques(leg, trajectory(), spring)


def test_torques_fed_to_constraint_dynamics_return_the_motion(leg, spring, result):
    fd = ForwardDynamics(leg)
    m = result.motion
    aidx = leg.actuated_idx
    worst = 0.0
    for i in range(0, m.q.shape[0], 7):
        tau = passive_forces(leg, spring, m.q[i])
        tau[aidx] += result.tau_Nm[i]
        ddq = fd(m.q[i], m.v[i], tau)
        worst = max(worst, float(np.max(np.abs(ddq - m.a[i]))))
        # Pinocchio's own constraint forces equal the reactions we solved for.
        lam_pin = fd.data.lambda_c
        lam_ours = np.array(
            [
                result.knee_pin_force_N[i, 0],
                -result.knee_pin_force_N[i, 1],
                result.cs_pin_force_N[i, 0],
                -result.cs_pin_force_N[i, 1],
            ]
        )
        np.testing.assert_allclose(lam_pin[[0, 2, 3, 5]], lam_ours, atol=1e-6)
    assert worst < 1e-7 * (1 + np.abs(m.a).max())


def test_static_torques_equal_virtual_work(leg, spring, rng):
    """At rest, τ_i = ∂(V_gravity + U_spring)/∂θ_i, differentiated through the closure."""
    data = leg.new_data()

    def energy(theta):
        q = solve_closure(leg, theta, data=data, tol_m=1e-14).q
        v_grav = pin.computePotentialEnergy(leg.model, data, q)
        return v_grav + float(spring.energy(q[leg.idx_q("cs_slide")]))

    for _ in range(5):
        theta = OFFSET + rng.uniform(-1, 1, 4) * AMP
        q = solve_closure(leg, theta).q
        zero = np.zeros(4)
        from exo_pin.mechanism.closure import dependent_motion

        mo = dependent_motion(leg, q, zero, zero)
        u, _ = inverse_dynamics(leg, q, mo.v, mo.a, passive_forces(leg, spring, q))
        h = 1e-5
        grad = np.array(
            [(energy(theta + h * e) - energy(theta - h * e)) / (2 * h) for e in np.eye(4)]
        )
        np.testing.assert_allclose(u, grad, atol=1e-7)


def test_energy_balance_over_a_periodic_cycle(leg, spring, result):
    """∮ (Σ τ_i θ̇_i + F·L̇) dt = ΔE = 0, and pointwise power = dE/dt."""
    m = result.motion
    data = leg.new_data()
    energy = np.array(
        [
            pin.computeKineticEnergy(leg.model, data, q, v)
            + pin.computePotentialEnergy(leg.model, data, q)
            for q, v in zip(m.q, m.v, strict=True)
        ]
    )
    power = result.power_W.sum(axis=1) + result.spring_power_W
    n = energy.size
    dt = PERIOD / n
    # Pointwise: spectral derivative of the periodic energy equals the power.
    freq = np.fft.rfftfreq(n, d=dt) * 2 * np.pi
    dE = np.fft.irfft(1j * freq * np.fft.rfft(energy), n)
    np.testing.assert_allclose(power, dE, atol=1e-6 * np.abs(power).max())
    # Over the cycle: the work of the wearer plus the spring is zero (periodic motion).
    assert abs(power.sum() * dt) < 1e-6
    # The spring alone returns what it stores.
    assert abs(result.spring_power_W.sum() * dt) < 1e-8


def test_forward_simulation_follows_the_gait(leg, spring):
    """Feed the torques back (RK4, 1 ms) over one cycle: angles within 1e-3 rad, loops closed."""
    traj = trajectory(4)
    q0 = close_trajectory(leg, traj).q[0]
    from exo_pin.mechanism.closure import dependent_motion, loop_residual

    aidx = leg.actuated_idx
    data = leg.new_data()
    cache = {"q": q0}

    def force(t, q, v):
        th, dth, ddth = motion(t)
        qc = solve_closure(leg, th, q_guess=cache["q"], data=data).q
        cache["q"] = qc
        mo = dependent_motion(leg, qc, dth, ddth, data)
        tp = passive_forces(leg, spring, qc)
        u, _ = inverse_dynamics(leg, qc, mo.v, mo.a, tp)
        tau = passive_forces(leg, spring, q)  # the spring acts on the simulated state
        tau[aidx] += u
        return tau

    v0 = dependent_motion(leg, q0, *motion(0.0)[1:]).v
    sim = simulate(leg, q0, v0, force, PERIOD, dt_s=1e-3)
    th_ref = motion(sim.time_s)[0]
    err = np.max(np.abs(sim.q[:, aidx] - th_ref))
    res = max(np.max(np.abs(loop_residual(leg, q))) for q in sim.q[::10])
    assert err < 1e-6, err  # the issue asks 1e-3 rad; RK4 at 1 ms gives ~1e-9
    assert res < 1e-8, res  # the issue asks 1e-6 m


def test_torques_are_affine_in_the_spring(leg):
    traj = trajectory(40)
    L_ref = leg.spring_reference_length_m
    r = {
        key: leg_torques(leg, traj, SpringLaw.from_user(k, f0, L_ref)).tau_Nm
        for key, (k, f0) in {"0": (0, 0), "k": (3, 0), "f": (0, 20), "kf": (3, 20)}.items()
    }
    np.testing.assert_allclose(r["kf"] - r["0"], (r["k"] - r["0"]) + (r["f"] - r["0"]), atol=1e-9)
    # Without a spring the two columns agree.
    res0 = leg_torques(leg, traj, SpringLaw.from_user(0, 0, L_ref))
    np.testing.assert_allclose(res0.tau_Nm, res0.tau_nospring_Nm, atol=1e-12)


def test_work_per_joint_splits_signs():
    t = np.arange(100) / 100
    p = np.stack([np.sin(2 * np.pi * t), np.ones(100)], axis=1)
    pos, neg = work_per_joint(p, t, period_s=1.0)
    assert pos == pytest.approx([1 / np.pi, 1.0], rel=1e-3)  # the kink of max(0, ·) limits it
    assert neg == pytest.approx([-1 / np.pi, 0.0], rel=1e-3)
    assert pos[0] + neg[0] == pytest.approx(0.0, abs=1e-15)


def test_gait_outside_the_stroke_names_the_time(leg, spring):
    t = np.array([0.0, 0.1, 0.2])
    th = np.radians([[0, 0, 10, 0], [0, 0, -10, 0], [0, 0, -40, 0]])
    traj = Trajectory(t, th, np.zeros((3, 4)), np.zeros((3, 4)), source="bad.mot")
    with pytest.raises(
        StrokeError,
        match=r"^at t = 0\.1000 s of bad\.mot: the CS cannot follow "
        r"at waist = 0 deg, hip = 0 deg, knee = -10 deg, ankle = 0 deg: the passive "
        r"slide 'cs_slide' would need 451\.67 mm, outside its stroke",
    ):
        leg_torques(leg, traj, spring)
    assert issubclass(StrokeError, ClosureError)


def test_bad_stiffness_is_refused(leg):
    with pytest.raises(ParameterError, match="stiffness must be >= 0 N/mm, however it is -1 N/mm"):
        SpringLaw.from_user(-1.0, 0.0, leg.spring_reference_length_m)
    with pytest.raises(ParameterError, match="must be a number, however it is 'stiff'"):
        SpringLaw.from_user("stiff", 0.0, leg.spring_reference_length_m)
    with pytest.raises(ParameterError, match="must be finite"):
        SpringLaw.from_user(float("nan"), 0.0, leg.spring_reference_length_m)


def test_compression_only_spring_reports_slack(leg):
    traj = trajectory(50)
    L_ref = leg.spring_reference_length_m
    law = SpringLaw.from_user(2.0, -30.0, L_ref, compression_only=True)
    r = leg_torques(leg, traj, law)
    assert r.spring_slack.any() and not r.spring_slack.all()
    assert np.all(r.spring_force_N[r.spring_slack] == 0)
    assert np.all(r.spring_force_N >= 0)
    # Where slack, the torques equal the no-spring torques.
    np.testing.assert_allclose(
        r.tau_Nm[r.spring_slack], r.tau_nospring_Nm[r.spring_slack], atol=1e-12
    )


def test_spring_energy_is_the_integral_of_its_force(leg):
    L_ref = leg.spring_reference_length_m
    L = np.linspace(L_ref - 0.06, L_ref + 0.007, 2001)
    for law in (
        SpringLaw.from_user(2.0, 0.0, L_ref),
        SpringLaw.from_user(2.0, 25.0, L_ref),
        SpringLaw.from_user(2.0, -30.0, L_ref, compression_only=True),
        SpringLaw.from_user(2.0, 30.0, L_ref, compression_only=True),
    ):
        U = law.energy(L)
        dU = np.gradient(U, L)
        np.testing.assert_allclose(-dU[1:-1], law.force(L)[1:-1], atol=0.05)  # kink-limited
        assert law.energy(L_ref) == pytest.approx(0.0, abs=1e-12)
    law = SpringLaw.from_user(2.0, 0.0, L_ref)
    assert law.energy(L_ref - 0.01) == pytest.approx(0.5 * 2000 * 0.01**2)


def test_spring_lever_is_the_length_sensitivity(leg, result):
    """Virtual work: the torque per newton of spring force is ∂L/∂θ (closed form, numerically)."""
    from exo_pin.dynamics.inverse import spring_lever
    from exo_pin.mechanism.kinematics import closed_form

    c = spring_lever(leg, result.motion.q[::10])
    theta = result.trajectory.q_act[::10]
    h = 1e-6
    dL = np.stack(
        [
            (
                closed_form(theta + h * e, leg.params).spring_length_m
                - closed_form(theta - h * e, leg.params).spring_length_m
            )
            / (2 * h)
            for e in np.eye(4)
        ],
        axis=-1,
    )
    np.testing.assert_allclose(c, dL, atol=1e-8)
    # And u = u0 − F·c reproduces the torques with the spring.
    np.testing.assert_allclose(
        result.tau_Nm[::10],
        result.tau_nospring_Nm[::10] - result.spring_force_N[::10, None] * c,
        atol=1e-9,
    )
