"""The heavy symmetric top in natural coordinates against the Euler equations (solve_ivp).

A top spinning at 30 rad/s about its axis, tilted 0.3 rad, precessing and nutating: the
natural-coordinate model (12 coordinates, 9 constraints) integrated by ALi3-P must converge
to the independent rigid-body solution at order 2 in Δt, for positions, velocities and
accelerations, and keep the energy and the two conserved angular-momentum components (about
the vertical and about the symmetry axis) to errors that shrink like Δt².
"""

from functools import cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from settether.integrator import (
    Ali3pOptions,
    consistent_initial_state,
    effective_mass_penalty,
    integrate,
)
from tests.settether.integrator.rigid_benchmarks import (
    TopParameters,
    angular_momentum,
    heavy_top,
    skew,
    top_attitude,
    top_coordinates,
)

TOP = TopParameters()
R0 = Rotation.from_rotvec([0.3, 0.0, 0.0]).as_matrix()
OMEGA0 = np.array([0.5, -0.3, 30.0])  # body angular velocity, rad/s
T_END = 0.5  # s
STEPS = (0.01, 0.005, 0.0025)  # s


def euler_rhs(t, y):
    """Rigid body about a fixed point, body frame: Ṙ = R[ω]×, I ω̇ = −ω × Iω + c × m Rᵀg."""
    R = y[:9].reshape(3, 3)
    omega = y[9:]
    I = TOP.inertia
    torque = np.cross(TOP.centre, TOP.m * R.T @ np.asarray(TOP.g))
    omega_d = np.linalg.solve(I, torque - np.cross(omega, I @ omega))
    return np.concatenate([(R @ skew(omega)).ravel(), omega_d])


@cache
def reference():
    """(q, q̇, q̈) at T_END from the Euler equations (DOP853, tolerances 1e-12)."""
    y0 = np.concatenate([R0.ravel(), OMEGA0])
    sol = solve_ivp(euler_rhs, (0.0, T_END), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    y = sol.y[:, -1]
    R, omega = y[:9].reshape(3, 3), y[9:]
    omega_d = euler_rhs(T_END, y)[9:]
    q, qd = top_coordinates(R, omega)
    Rdd = R @ (skew(omega) @ skew(omega) + skew(omega_d))
    return q, qd, np.concatenate([np.zeros(3), Rdd.T.ravel()])


@cache
def run(dt):
    system = heavy_top(TOP)
    q0, qd0 = top_coordinates(R0, OMEGA0)
    options = Ali3pOptions(dt=dt, alpha=effective_mass_penalty(system, q0, 0.0, dt))
    initial = consistent_initial_state(system, q0, qd0, options=options)
    result = integrate(system, initial, round(T_END / dt), options)
    assert result.status == "completed"
    return system, result


def fitted_order(errors):
    return np.polyfit(np.log(STEPS), np.log(errors), 1)[0]


def test_initial_state_is_the_given_consistent_one():
    system, result = run(STEPS[0])
    q0, qd0 = top_coordinates(R0, OMEGA0)
    assert np.allclose(result.q[0], q0, atol=1e-14) and np.allclose(result.qd[0], qd0, atol=1e-13)


@pytest.mark.parametrize("level", [0, 1, 2], ids=["q", "qd", "qdd"])
def test_converges_to_euler_equations_at_order_two(level):
    ref = reference()[level]
    errors = []
    for dt in STEPS:
        final = run(dt)[1].final
        errors.append(np.max(np.abs((final.q, final.qd, final.qdd)[level] - ref)))
    assert 1.8 < fitted_order(errors) < 2.2
    # the trapezoidal rule's phase error at the spin rate ω: ω³ Δt² T / 12 in q (·ω in q̇,
    # ·ω² in q̈), at the smallest step, with a margin of 2
    omega = OMEGA0[2]
    assert errors[-1] < 2.0 * omega**3 * STEPS[-1] ** 2 * T_END / 12.0 * omega**level


def drifts(dt):
    system, result = run(dt)
    E = np.array([system.energy(q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
    L = np.array([angular_momentum(TOP, q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
    vertical = L[:, 2]
    spin = np.einsum("ij,ij->i", L, np.array([top_attitude(q)[:, 2] for q in result.q]))
    return [np.max(np.abs(x - x[0])) for x in (E, vertical, spin)]


def test_energy_and_conserved_momenta_drift_like_dt_squared():
    table = np.array([drifts(dt) for dt in STEPS])  # rows Δt, columns E, L_z, L_w
    scales = (TOP.C * OMEGA0[2] ** 2, TOP.C * OMEGA0[2], TOP.C * OMEGA0[2])  # J, N m s, N m s
    for column, scale in enumerate(scales):
        assert fitted_order(table[:, column]) > 1.8
        # at the largest step: the trapezoidal rule's error constant, (ω Δt)²/12 of the scale
        assert table[0, column] < (OMEGA0[2] * STEPS[0]) ** 2 / 12.0 * scale


def test_newton_statistics_are_reported():
    stats = run(STEPS[-1])[1].stats
    assert stats.steps == round(T_END / STEPS[-1])
    assert stats.iterations.min() >= 1
    assert stats.factorisations.sum() >= 1
    assert stats.constraint_residual.max() <= 1e-10
    assert stats.velocity_residual.max() <= 1e-10
    assert stats.acceleration_residual.max() <= 1e-9
