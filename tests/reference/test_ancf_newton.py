"""The ANCF Newton machinery: the band LU solves newton_system's matrix, the matrix turns with
the drive (objectivity), the predictor is exact on quadratics, and modified Newton with an old
matrix converges to the full-Newton step."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from reference.genalpha import NewtonMatrix, Parameters, State, initial_state, predict, step
from reference.model import build_beam
from settether.scenario import load_scenario, with_overrides


def _beam(law: str = "kelvin-voigt"):
    scenario = with_overrides(
        load_scenario("quick"), ['model="ancf"', f'damping.law="{law}"', "ancf.elements=4"]
    )
    return build_beam(scenario)


def _iterate(beam, q0, seed: int = 0):
    """A deformed, moving iterate with nonzero multipliers."""
    rng = np.random.default_rng(seed)
    q = q0 + 1e-3 * rng.standard_normal(beam.n_q)
    return q, 1e-2 * rng.standard_normal(beam.n_q), rng.standard_normal(beam.n_c)


@pytest.mark.parametrize("law", ["none", "kelvin-voigt"])
def test_the_band_lu_solves_the_sparse_newton_matrix(law):
    # the compiled band assembly against newton_system's sparse (NumPy) one
    beam, q0 = _beam(law)
    q, qd, lam = _iterate(beam, q0)
    _, _, A = beam.newton_system(q, qd, lam, 3.0, 1.2e3, 40.0)
    rhs = np.random.default_rng(1).standard_normal(A.shape[0])
    x = beam.newton_factor(q, qd, lam, 3.0, 1.2e3, 40.0).solve(rhs, q)
    assert np.allclose(x, spla.spsolve(A.tocsc(), rhs), rtol=1e-9, atol=1e-12)
    # an element couples two nodes: the half-bandwidth is one node's coordinates and
    # multipliers (12 + 5) and the next node's coordinates less one
    assert (beam._newton_band.kl, beam._newton_band.ku) == (28, 28)


def test_the_newton_matrix_turns_with_the_drive():
    beam, q0 = _beam()
    q, qd, lam = _iterate(beam, q0, seed=2)
    t0, t1 = 12.0, 15.0
    R = beam.drive.turn(0.3)  # the whole state turned by 0.3 rad about the drive's axis
    m = beam.n_q + len(beam.driven)

    def turn(v: np.ndarray) -> np.ndarray:
        out = v.copy()
        out[:m] = (v[:m].reshape(-1, 3) @ R.T).ravel()
        return out

    x = np.concatenate([q, lam])
    xt = turn(x)
    qt, lamt, qdt = xt[: beam.n_q], xt[beam.n_q :], turn(np.concatenate([qd, lam]))[: beam.n_q]
    _, _, A_turned = beam.newton_system(qt, qdt, lamt, t1, 1.2e3, 40.0)
    rhs = np.random.default_rng(3).standard_normal(len(x))
    old = beam.newton_factor(q, qd, lam, t0, 1.2e3, 40.0)
    # the old factors, turned by the fitted angle, solve the turned state's matrix
    assert np.allclose(old.solve(rhs, qt), spla.spsolve(A_turned.tocsc(), rhs), rtol=1e-8)


def test_the_predictor_is_exact_on_quadratics():
    def a(t: float) -> np.ndarray:
        return np.array([1.0 + 2.0 * t - 3.0 * t * t, -t * t])

    times = [0.3, 0.25, 0.15]
    past = tuple((t, a(t), 2 * a(t)) for t in times[1:])
    s = State(t=0.3, q=a(0), qd=a(0), qdd=a(0), a=a(0.3), lam=2 * a(0.3), past=past)
    a_next, lam_next = predict(s, 0.4)
    assert np.allclose(a_next, a(0.4), rtol=1e-13)
    assert np.allclose(lam_next, 2 * a(0.4), rtol=1e-13)


@pytest.mark.parametrize("law", ["none", "kelvin-voigt"])
def test_an_old_matrix_converges_to_the_full_newton_step(law):
    beam, q0 = _beam(law)
    p = Parameters(tolerance=1e-11, position_scale=beam.length)
    s = initial_state(beam, q0, np.zeros(beam.n_q), 0.0)
    newton = NewtonMatrix()
    for _ in range(20):  # the spin-up moves the tether away from the matrix of step 1
        s, _ = step(beam, s, 0.05, p, newton)
        if newton.factorisations == 1:
            kept = newton.factor
    newton.factor, newton.coefficients = kept, newton.coefficients
    factorisations = newton.factorisations
    old, _ = step(beam, s, 0.05, p, newton)
    fresh, _ = step(beam, s, 0.05, p, NewtonMatrix())
    assert newton.factorisations == factorisations  # the old matrix served the step
    # it stops one contraction below the tolerance
    assert np.max(np.abs(old.q - fresh.q)) < p.contraction * p.tolerance * p.position_scale
    # λ is not part of the stopping test: it follows q to the contraction of the last step
    assert np.allclose(old.lam, fresh.lam, rtol=0, atol=1e-6 * np.max(np.abs(fresh.lam)))


@pytest.mark.parametrize("law", ["none", "kelvin-voigt"])
def test_the_compiled_residual_is_the_sum_of_the_public_terms(law):
    beam, q0 = _beam(law)
    q, qd, lam = _iterate(beam, q0, seed=4)
    qdd = np.random.default_rng(5).standard_normal(beam.n_q)
    Q = beam.generalized_force(q, qd, 7.0)
    J = beam.constraint_jacobian(q)
    expected = np.concatenate([beam.M @ qdd + J.T @ lam - Q, beam.constraints(q, 7.0)])
    r = beam.newton_residual(q, qd, qdd, lam, 7.0)
    scale = np.max(np.abs(expected[: beam.n_q]))
    assert np.allclose(r[: beam.n_q], expected[: beam.n_q], rtol=0, atol=1e-12 * scale)
    assert np.allclose(r[beam.n_q :], expected[beam.n_q :], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "fields",
    [
        {"spin.omega_final": 0.2, "drag.enabled": False, "ancf.elements": 3},
        {"spin.omega_final": 0.2174717949632779, "drag.enabled": True, "ancf.elements": 2},
        {"spin.omega_final": 0.2174717949632779, "drag.enabled": True, "ancf.elements": 3},
    ],
)
def test_large_undamped_steps_converge_to_the_step_s_own_solution(fields):
    """Deflection starts at Δt = 0.2 s with ρ∞ = 1 (undamped high-frequency content): every
    step converges, and the energy balance holds to the trapezoidal rule's accuracy (≈ 1e-4 J;
    with the Newton matrix kept across steps these cases converged to another root, 2.3 J
    off, or failed: found by tests/cross/test_energy_properties.py)."""
    from settether import api

    scenario = api.load("quick", {
        "model": "ancf", "deviation.kind": "deflection", "damping.law": "none",
        "spin.ramp_time": 2.0, "solver.dt": 0.2, "solver.t_end": 3.0,
        "solver.rho_infinity": 1.0, "output.every": 1, "drag.force_per_length": 1e-3,
        "drag.period": 20.0, **fields,
    })  # fmt: skip
    result = api.run(scenario, plots=False)
    assert result.status == "completed", result.message
    assert np.max(np.abs(result.energy_balance_residual)) < 1e-3


def test_a_kept_matrix_that_contracts_too_slowly_gives_way_to_the_fresh_step():
    """A kept matrix factorised far from the step (a perturbed state) is dropped and the
    step restarted from the predictor: the result is the fresh-matrix step's, bit for bit."""
    beam, q0 = _beam("none")
    p = Parameters(tolerance=1e-11, position_scale=beam.length)
    s = initial_state(beam, q0, np.zeros(beam.n_q), 0.0)
    for _ in range(5):
        s, _ = step(beam, s, 0.05, p, NewtonMatrix())
    fresh_newton = NewtonMatrix()
    fresh, fresh_its = step(beam, s, 0.05, p, fresh_newton)
    kept = NewtonMatrix()
    kept.refresh(beam, *_iterate(beam, s.q, seed=6), s.t, *fresh_newton.coefficients)
    new, its = step(beam, s, 0.05, p, kept)
    assert kept.factorisations == 2  # the kept matrix, then the restart's
    assert its > fresh_its
    assert np.array_equal(new.q, fresh.q) and np.array_equal(new.lam, fresh.lam)
