"""A redundant planar mechanism and a rheonomic (driven) system against exact answers."""

from functools import cache

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from settether.integrator import (
    Ali3pOptions,
    consistent_initial_state,
    effective_mass_penalty,
    integrate,
)
from tests.settether.integrator.rigid_benchmarks import (
    FourBarParameters,
    WithoutTimeTerms,
    bead_on_spinning_rod,
    bead_radius,
    four_bar,
    four_bar_coordinates,
)

STEPS = (0.02, 0.01, 0.005)  # s


def fitted_order(errors):
    return np.polyfit(np.log(STEPS), np.log(errors), 1)[0]


def simulate(system, q0, qd0, dt, t_end):
    options = Ali3pOptions(dt=dt, alpha=effective_mass_penalty(system, q0, 0.0, dt))
    initial = consistent_initial_state(system, q0, qd0, options=options)
    result = integrate(system, initial, round(t_end / dt), options)
    assert result.status == "completed", result.failure
    return result


# --- parallelogram four-bar, one constraint redundant everywhere ---------------------------------

BAR = FourBarParameters()
THETA0 = 0.3  # rad, released from rest
T_BAR = 1.0  # s


@cache
def crank_angle_reference():
    """θ(t) of the parallelogram from its one-degree-of-freedom equation θ̈ = −k cos θ."""
    k = BAR.theta_acceleration_factor
    return solve_ivp(
        lambda t, y: [y[1], -k * np.cos(y[0])], (0.0, T_BAR), [THETA0, 0.0], method="DOP853",
        rtol=1e-12, atol=1e-12, dense_output=True,
    ).sol  # fmt: skip


@cache
def four_bar_run(dt):
    system = four_bar(BAR)
    return system, simulate(system, *four_bar_coordinates(BAR, THETA0, 0.0), dt, T_BAR)


def test_four_bar_constraints_are_redundant():
    system = four_bar(BAR)
    q, _ = four_bar_coordinates(BAR, 0.7, 0.0)
    Phi_q = system.constraint_jacobian(q, 0.0).toarray()
    assert Phi_q.shape == (4, 4)
    assert np.linalg.matrix_rank(Phi_q) == 3


def test_four_bar_follows_the_crank_equation_at_order_two():
    errors = []
    for dt in STEPS:
        system, result = four_bar_run(dt)
        theta, theta_d = crank_angle_reference()(result.t)
        expected = [four_bar_coordinates(BAR, a, ad) for a, ad in zip(theta, theta_d, strict=True)]
        errors.append(np.max(np.abs(result.q - np.array([e[0] for e in expected]))))
        assert np.max(np.abs(result.qd - np.array([e[1] for e in expected]))) < 10 * errors[-1]
        assert result.stats.constraint_residual.max() <= 1e-10
    assert 1.8 < fitted_order(errors) < 2.2
    # the trapezoidal phase error ω³ Δt² T / 12 at the fastest crank rate (energy: θ̇² =
    # 2k (sin θ₀ − sin θ), largest at θ = −π/2), times the crank length, with a margin of 2
    rate = np.sqrt(2.0 * BAR.theta_acceleration_factor * (np.sin(THETA0) + 1.0))
    assert errors[-1] < 2.0 * rate**3 * STEPS[-1] ** 2 * T_BAR / 12.0 * BAR.l


def test_four_bar_energy_drift_shrinks_like_dt_squared():
    drift = []
    for dt in STEPS:
        system, result = four_bar_run(dt)
        E = np.array([system.energy(q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
        drift.append(np.max(np.abs(E - E[0])))
    assert fitted_order(drift) > 1.8


# --- bead on a rod spun at a prescribed rate: Φ_t, Φ_qt, Φ_tt all non-zero ---------------------

OMEGA = 2.0  # rad/s
R0, RD0 = 0.5, 0.1  # m, m/s
T_BEAD = 1.0  # s


def bead_errors(system, dt):
    """Max radius error, max |Φ_q q̇ + Φ_t| and max |Φ_q q̈ + Φ̇_q q̇ + Φ̇_t| of a run of
    ``system``, all measured on the true system.

    The bead starts with its radial velocity only: the consistent initial state must add the
    rod's own velocity ω r₀ (through Φ_t)."""
    true = bead_on_spinning_rod(OMEGA)
    result = simulate(system, np.array([R0, 0.0]), np.array([RD0, 0.0]), dt, T_BEAD)
    radius = np.hypot(result.q[:, 0], result.q[:, 1])
    velocity, acceleration = [], []
    for t, q, qd, qdd in zip(result.t, result.q, result.qd, result.qdd, strict=True):
        Phi_q = true.constraint_jacobian(q, t)
        velocity.append(np.abs(Phi_q @ qd + true.constraint_time_derivative(q, t)).max())
        gamma = true.constraint_acceleration_terms(q, qd, t)
        acceleration.append(np.abs(Phi_q @ qdd + gamma).max())
    radius_error = np.max(np.abs(radius - bead_radius(OMEGA, R0, RD0, result.t)))
    return radius_error, max(velocity), max(acceleration)


def test_driven_bead_matches_the_closed_form_at_order_two():
    table = np.array([bead_errors(bead_on_spinning_rod(OMEGA), dt) for dt in STEPS])
    assert 1.8 < fitted_order(table[:, 0]) < 2.2
    # trapezoidal error |λ|³ Δt² T / 12 relative to r, for the Cartesian motion's exponents
    # λ = (±1 ± i) ω (r ∝ e^{±ωt}, angle ωt), at the largest radius, with a margin of 2
    rate = np.sqrt(2.0) * OMEGA
    r_max = bead_radius(OMEGA, R0, RD0, T_BEAD)
    assert table[-1, 0] < 2.0 * rate**3 * STEPS[-1] ** 2 * T_BEAD / 12.0 * r_max
    assert table[:, 1].max() < 1e-9  # m/s: on the velocity manifold after every step
    assert table[:, 2].max() < 1e-8  # m/s²: on the acceleration manifold after every step


@pytest.mark.parametrize(
    "velocity, acceleration", [(True, True), (True, False), (False, True)],
    ids=["both", "velocity", "acceleration"],
)  # fmt: skip
def test_dropping_the_time_terms_is_caught(velocity, acceleration):
    """The checks above fail for an integrator that leaves Φ_t or 2Φ_qt q̇ + Φ_tt out of the
    projections (here: the same integrator fed a system whose time terms are zero)."""
    mutant = WithoutTimeTerms(
        system=bead_on_spinning_rod(OMEGA), velocity=velocity, acceleration=acceleration
    )
    radius_error, velocity_residual, acceleration_residual = bead_errors(mutant, STEPS[0])
    assert radius_error > 1e-3
    if velocity:
        assert velocity_residual > 1e-2
    if acceleration:
        assert acceleration_residual > 1e-2
