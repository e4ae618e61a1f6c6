"""Property tests over random initial states and step sizes (hypothesis, deterministic)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from settether.integrator import (
    Ali3pOptions,
    consistent_initial_state,
    effective_mass_penalty,
    integrate,
)
from tests.settether.integrator.rigid_benchmarks import (
    TopParameters,
    heavy_top,
    linear_chain,
    top_coordinates,
)

TOP = TopParameters()


def run(system, q0, qd0, dt, n_steps):
    options = Ali3pOptions(dt=dt, alpha=effective_mass_penalty(system, q0, 0.0, dt))
    initial = consistent_initial_state(system, q0, qd0, options=options)
    result = integrate(system, initial, n_steps, options)
    assert result.status == "completed", result.failure
    return options, result


tops = st.tuples(
    st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),  # attitude, rotation vector, rad
    st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=2),  # transverse rates, rad/s
    st.floats(5.0, 40.0),  # spin, rad/s
    st.floats(1e-3, 1e-2),  # Δt, s
)


def top_state(attitude, transverse, spin):
    omega = np.array([*transverse, spin])
    return (*top_coordinates(Rotation.from_rotvec(attitude).as_matrix(), omega), omega)


@settings(max_examples=12)
@given(tops)
def test_residuals_below_tolerances_after_every_step(case):
    attitude, transverse, spin, dt = case
    system = heavy_top(TOP)
    q0, qd0, _ = top_state(attitude, transverse, spin)
    options, result = run(system, q0, qd0, dt, 12)
    for t, q, qd, qdd in zip(result.t, result.q, result.qd, result.qdd, strict=True):
        Phi_q = system.constraint_jacobian(q, t)
        assert np.max(np.abs(system.constraints(q, t))) <= options.constraint_tol
        velocity = Phi_q @ qd + system.constraint_time_derivative(q, t)
        assert np.max(np.abs(velocity)) <= options.velocity_tol
        acceleration = Phi_q @ qdd + system.constraint_acceleration_terms(q, qd, t)
        assert np.max(np.abs(acceleration)) <= options.acceleration_tol


@settings(max_examples=12)
@given(tops)
def test_undamped_top_keeps_energy_to_the_trapezoidal_bound(case):
    """|E − E₀| ≤ (Ω Δt)²/12 · (1 + Ω T) · (T₀ + m g h): the trapezoidal rule's error constant
    1/12 at the fastest rate Ω of the motion (|ω|² = ½ Σ|ȧ|² over u, v, w), growing with the
    time T = n Δt because the mass-orthogonal velocity projections dissipate."""
    attitude, transverse, spin, dt = case
    system = heavy_top(TOP)
    q0, qd0, _ = top_state(attitude, transverse, spin)
    _, result = run(system, q0, qd0, dt, 20)
    E = np.array([system.energy(q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
    rate = np.sqrt(0.5 * np.max(np.sum(result.qd[:, 3:] ** 2, axis=1)))
    scale = 0.5 * qd0 @ system.M @ qd0 + TOP.m * np.linalg.norm(TOP.g) * TOP.h
    bound = (rate * dt) ** 2 / 12.0 * (1.0 + rate * result.t[-1]) * scale
    assert np.max(np.abs(E - E[0])) <= bound


chains = st.tuples(
    st.lists(st.floats(0.5, 5.0), min_size=4, max_size=4),  # masses, kg
    st.floats(10.0, 1e4),  # spring stiffness, N/m
    st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8),  # q0, qd0
    st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8),  # two constraint rows
    st.floats(1e-3, 5e-2),  # Δt, s
)


def chain_run(case, damping):
    masses, k, state, rows, dt = case
    G = np.array(rows).reshape(2, 4) + np.array([[2.0, 0, 0, 0], [0, 0, 0, 2.0]])
    G = np.vstack([G, G[0] + G[1]])  # a redundant third constraint
    system = linear_chain(masses, k, damping, G, np.array([0.1, -0.2, -0.1]))
    _, result = run(system, np.array(state[:4]), np.array(state[4:]), dt, 30)
    E = np.array([system.energy(q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
    return E, 1e-8 * max(E[0], 1e-3)


@settings(max_examples=15)
@given(chains)
def test_undamped_linear_system_conserves_energy(case):
    """Constant M, linear forces and constraints: the trapezoidal rule conserves E exactly
    (up to the Newton and projection tolerances)."""
    E, slack = chain_run(case, damping=0.0)
    assert np.max(np.abs(E - E[0])) <= slack


@settings(max_examples=15)
@given(chains, st.floats(0.1, 100.0))
def test_damped_linear_system_never_gains_energy(case, damping):
    """E_{n+1} − E_n = −(Δt/4)(q̇_n + q̇_{n+1})ᵀ C (q̇_n + q̇_{n+1}) ≤ 0 for the trapezoidal rule."""
    E, slack = chain_run(case, damping)
    assert np.all(np.diff(E) <= slack)
