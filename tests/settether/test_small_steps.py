"""Small time steps (issue 11, item 13): the penalty keeps (Δt²/4)α/m ≥ ρ_min, so that runs with
Δt ≤ 1e-5 s converge (they stalled: "Newton did not converge", "velocity projection stalled"),
while the default Δt = 0.05 s keeps the scenario's penalty exactly."""

import numpy as np
import pytest

from settether import api
from settether.integrator import Ali3pOptions, smallest_scaled_penalty
from settether.model.config import integrator_options
from settether.model.run import build_system


def test_smallest_scaled_penalty_reaches_round_off():
    rho = smallest_scaled_penalty(Ali3pOptions.max_projection_iterations)
    assert (1.0 + rho) ** -Ali3pOptions.max_projection_iterations == pytest.approx(
        np.finfo(float).eps
    )


@pytest.mark.parametrize("dt", [0.05, 1e-3, 1e-5, 1e-7])
def test_the_penalty_is_raised_only_where_it_would_be_too_small(dt):
    scenario = api.load("quick", [f"solver.dt={dt}"])
    system, q0 = build_system(scenario)
    options = integrator_options(scenario, system, q0)
    mass = float(np.max(system.mass(q0).diagonal()))
    rho = 0.25 * dt**2 * options.alpha / mass
    rho_min = smallest_scaled_penalty(options.max_projection_iterations)
    assert rho >= rho_min * (1 - 1e-12)
    if scenario.solver.penalty * 0.25 * dt**2 >= rho_min:
        assert options.alpha == scenario.solver.penalty * mass  # as the scenario says


@pytest.mark.parametrize(("dt", "t_end"), [(1e-5, 5e-3), (1e-6, 5e-4)])
def test_small_steps_complete(dt, t_end):
    scenario = api.load("quick", [f"solver.dt={dt}", f"solver.t_end={t_end}"])
    result = api.run(scenario)
    assert result.status == "completed", result.message
    assert result.steps == round(t_end / dt)
    velocity_tol = scenario.tether.length * scenario.solver.tolerance / dt  # integrator_options
    assert result.statistics["max_velocity_residual"] <= velocity_tol
