"""The linear growth rate against the nonlinear model: ALi3-P runs started on the relative
equilibrium, perturbed along the most unstable mode.

Independent of the co-rotating layer: the run integrates the inertial, rheonomic equations
(paper eq. 23) with the drive at constant rate after its ramp; only its initial state comes
from the equilibrium and the mode. The contactor's distance from its place at the equilibrium,
seen in the co-rotating frame, grows as e^{σt} while the motion stays small (1e-4 m at the
start, under 1e-2 m at the end: the nonlinear terms are ≤ 1e-3 of the linear ones).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from settether import api
from settether.integrator import consistent_initial_state, integrate
from settether.model.config import integrator_options
from settether.stability import ffrf, rotating

#: displacement of the perturbation at its largest section point, m (well above the ≈ 1e-8 m
#: by which the run's start-up leaves the unperturbed equilibrium)
AMPLITUDE = 1e-4


def _measured_growth_rate(scenario, omega: float, duration: float) -> tuple[float, float]:
    """(σ of the linearisation, the growth rate of the run fitted to ln d(t)), 1/s."""
    scenario = scenario.replace(spin=replace(scenario.spin, omega_final=omega))
    system, state = ffrf.equilibrium(scenario, omega)
    frame = ffrf.spin_frame(system.layout)
    operator = rotating.linear_operator(system, frame, state)
    # the most unstable mode, in the reduced first-order form (test code: the library returns
    # eigenvalues only)
    N = scipy.linalg.null_space(operator.Phi_q)
    M, C, K = (N.T @ X @ N for X in (operator.M, operator.C, operator.K))
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    s, V = np.linalg.eig(A)
    j = int(np.argmax(s.real))
    shape, rate = N @ V[:n, j].real, N @ V[n:, j].real
    points = system.layout.section_coordinates(shape)[:, :3]  # r_0 … r_n
    scale = AMPLITUDE / np.abs(points).max()
    start = scenario.spin.ramp_time  # the drive turns at the constant rate Ω from here
    R, W = frame.rotation(scenario.spin.angle(start)), frame.spin_matrix(omega)
    q_rotating = state.q + scale * shape
    q = R @ q_rotating
    qd = R @ (scale * rate + W @ q_rotating)
    options = integrator_options(scenario, system, q)
    initial = consistent_initial_state(system, q, qd, t0=start, options=options)
    centre = system.contactor_centre(state.q)
    times, distances = [], []

    def observe(k, step_state, report) -> None:
        back = frame.rotation(-scenario.spin.angle(step_state.t)) @ step_state.q
        times.append(step_state.t - start)
        distances.append(np.linalg.norm(system.contactor_centre(back) - centre))

    steps = int(round(duration / scenario.solver.dt))
    result = integrate(system, initial, steps, options, observer=observe, record_every=0)
    assert result.status == "completed", result.failure
    assert max(distances) < 100 * AMPLITUDE
    return float(s[j].real), float(np.polyfit(times, np.log(distances), 1)[0])


def test_growth_rate_of_a_run_at_1_rad_s_kelvin_voigt():
    """σ = 0.209 1/s (n = 3): two e-foldings in 10 s."""
    scenario = api.load(
        "quick", ["ffrf.substructures=3", "damping.law='kelvin-voigt'", "solver.dt=0.02"]
    )
    sigma, measured = _measured_growth_rate(scenario, 1.0, 10.0)
    assert sigma > 0.1
    # measured 1.00002 (the whirl's ellipse ripples ln d by a little)
    assert measured == pytest.approx(sigma, rel=0.01)


@pytest.mark.slow
def test_growth_rate_of_a_run_at_0_1_rad_s_kelvin_voigt():
    """The paper's supercritical case, n = 3, Kelvin–Voigt at ζ₁ = 0.05: σ ≈ 4.0e-3 1/s."""
    scenario = api.load("quick", ["ffrf.substructures=3", "damping.law='kelvin-voigt'"])
    sigma, measured = _measured_growth_rate(scenario, 0.1, 500.0)
    assert sigma > 1e-3
    assert measured == pytest.approx(sigma, rel=0.01)
