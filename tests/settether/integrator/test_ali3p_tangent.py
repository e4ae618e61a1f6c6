"""The Newton tangent against finite differences of the step residual (every term's sign)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from settether.integrator import (
    Ali3pOptions,
    Tangent,
    consistent_initial_state,
    effective_mass_penalty,
    integrate,
    step,
)
from tests.settether.integrator.rigid_benchmarks import (
    PolarOscillator,
    TopParameters,
    heavy_top,
    top_coordinates,
)

DT = 0.01  # s


def residual(system, state, q, t1, lam, alpha):
    """f(q) of the step from ``state`` (ali3p module docstring)."""
    qd = 2.0 / DT * (q - state.q) - state.qd
    qdd = 4.0 / DT**2 * (q - state.q) - 4.0 / DT * state.qd - state.qdd
    Phi, Phi_q = system.constraints(q, t1), system.constraint_jacobian(q, t1)
    forces = system.mass(q) @ qdd + Phi_q.T @ (lam + alpha * Phi) - system.forces(q, qd, t1)
    return 0.25 * DT**2 * forces


def polar_case():
    system = PolarOscillator()
    options = Ali3pOptions(dt=DT, alpha=1.0)
    state = consistent_initial_state(
        system, np.array([1.2, 0.3]), np.array([0.4, 2.0]), options=options
    )
    return system, options, state


def top_case():
    system = heavy_top(TopParameters())
    q0, qd0 = top_coordinates(
        Rotation.from_rotvec([0.4, 0.1, 0.0]).as_matrix(), np.array([1, 0, 20])
    )
    options = Ali3pOptions(dt=DT, alpha=effective_mass_penalty(system, q0, 0.0, DT))
    return system, options, consistent_initial_state(system, q0, qd0, options=options)


@pytest.mark.parametrize("case", [polar_case, top_case], ids=["polar", "top"])
def test_tangent_is_the_jacobian_of_the_residual_on_the_manifold(case):
    """At a configuration on the manifold (Φ = 0) the tangent with curvature Σλ*_k ∂²Φ_k/∂q²
    is the exact Jacobian of f: f_q⁻¹ · (finite-difference Jacobian) = 1."""
    system, options, state = case()
    q, t1 = state.q, state.t  # the next step's unknown, placed on the manifold
    qd = 2.0 / DT * (q - state.q) - state.qd
    qdd = 4.0 / DT**2 * (q - state.q) - 4.0 / DT * state.qd - state.qdd
    tangent = Tangent()
    tangent.factorise(
        system, q=q, qd=qd, qdd=qdd, t=t1, lam=state.lam,
        Phi_q=system.constraint_jacobian(q, t1), dt=DT, alpha=options.alpha,
    )  # fmt: skip
    n, eps = q.size, 1e-6
    jacobian = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        plus = residual(system, state, q + e, t1, state.lam, options.alpha)
        minus = residual(system, state, q - e, t1, state.lam, options.alpha)
        jacobian[:, j] = (plus - minus) / (2.0 * eps)
    product = np.column_stack([tangent.solve(column) for column in jacobian.T])
    assert np.allclose(product, np.eye(n), atol=1e-6)


def test_damped_polar_oscillator_never_gains_energy():
    system, options, state = polar_case()
    result = integrate(system, state, 200, options)
    assert result.status == "completed"
    E = np.array([system.energy(q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
    assert np.all(np.diff(E) < 0.0)


def test_refactor_policy_trades_iterations_for_factorisations():
    """The default policy keeps a tangent while corrections shrink 3-fold (few factorisations,
    more iterations); renewing it unless they shrink 1000-fold makes Newton nearly exact."""
    system, options, state = polar_case()
    eager = Ali3pOptions(dt=options.dt, alpha=options.alpha, contraction_limit=1e-3)
    lazy_stats = integrate(system, state, 200, options).stats
    eager_stats = integrate(system, state, 200, eager).stats
    assert eager_stats.iterations.max() <= 5 < lazy_stats.iterations.max()
    assert eager_stats.factorisations.sum() > 10 * lazy_stats.factorisations.sum()


def test_a_failed_reuse_makes_the_next_step_start_fresh():
    """A kept factorisation that has to be renewed (here: one made at 5 times the radius, so
    with 25 times the angular mass) counts as a failed reuse and the next step starts with a
    fresh tangent; a reuse that converges alone lets the step after keep its tangent."""
    system, options, state = polar_case()
    tangent = Tangent()
    state, _ = step(system, state, DT, options, tangent)
    state, kept = step(system, state, DT, options, tangent)
    assert kept.factorisations == 0  # this oscillator's tangent serves several steps
    far = state.q * np.array([5.0, 1.0])
    tangent.factorise(
        system, q=far, qd=state.qd, qdd=state.qdd, t=state.t, lam=state.lam,
        Phi_q=system.constraint_jacobian(far, state.t),
        dt=DT, alpha=options.alpha,
    )  # fmt: skip
    reports = []
    for _ in range(3):
        state, report = step(system, state, DT, options, tangent)
        reports.append(report.factorisations)
    assert reports[0] >= 1 and reports[1] == 1 and reports[2] == 0
