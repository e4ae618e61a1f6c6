"""Error-controlled steps (settether.integrator.adaptive) on the parallelogram four-bar, whose
crank angle follows θ̈ = −k cos θ (solved here to 1e-12 by DOP853)."""

import math

import numpy as np
import pytest

from settether.integrator import (
    Ali3pOptions,
    StepControl,
    consistent_initial_state,
    effective_mass_penalty,
    integrate,
    integrate_adaptive,
)
from settether.integrator.adaptive import local_error, stop_times
from settether.integrator.step_control import step_toward
from tests.settether.integrator.rigid_benchmarks import four_bar, four_bar_coordinates
from tests.settether.integrator.test_ali3p_mechanisms import (
    BAR,
    T_BAR,
    THETA0,
    crank_angle_reference,
)

DT = 0.01  # s: the options' (nominal) step; the penalty is scaled to it


def exact(t):
    """(q, q̇) of the four-bar at time(s) t from the crank equation."""
    theta, theta_d = crank_angle_reference()(t)
    return four_bar_coordinates(BAR, theta, theta_d)


def exact_points(times):
    return np.array([exact(t)[0] for t in times])


def setup(t0=0.0):
    system = four_bar(BAR)
    q0, qd0 = exact(t0) if t0 else four_bar_coordinates(BAR, THETA0, 0.0)
    options = Ali3pOptions(dt=DT, alpha=effective_mass_penalty(system, q0, t0, DT))
    return system, options, consistent_initial_state(system, q0, qd0, t0=t0, options=options)


def run(tolerance, stops=(), dt_initial=DT):
    system, options, initial = setup()
    control = StepControl(tolerance=tolerance, dt_initial=dt_initial, dt_min=1e-6)
    result = integrate_adaptive(system, initial, T_BAR, options, control, stops=stops)
    assert result.status == "completed", result.failure
    return result


def test_the_estimate_bounds_the_local_error_of_one_step():
    """One step from the exact state: the true position error against the estimate
    (Δt²/12)(q̈_{n+1} − q̈_n). Both are O(Δt³); on a constrained system the estimate also
    holds the part of q⃛ normal to the constraint manifold (the centripetal acceleration's
    change), in which the step, on the manifold, does not err: here it is 1.72 times the true
    error as Δt → 0, an overestimate, never an under-estimate."""
    t0 = 0.4
    ratios = []
    for dt in (0.04, 0.02, 0.01, 0.005):
        system, options, start = setup(t0)
        result = integrate(system, start, 1, options.at_step(dt))
        true = np.max(np.abs(result.final.q - exact(t0 + dt)[0]))
        ratios.append(local_error(start, result.final) / true)
    assert all(1.0 < ratio < 2.0 for ratio in ratios)
    assert ratios[-1] == pytest.approx(ratios[-2], rel=0.02)  # the leading terms' ratio


def test_the_steps_land_exactly_on_the_stops_and_t_end():
    stops = [0.1, 0.25, 1.0 / 3.0, 0.7]
    result = run(1e-6, stops)
    assert list(result.t) == [0.0, *stops, T_BAR]  # exactly, not approximately
    assert result.final.t == T_BAR
    assert result.stats.step_sizes.sum() == pytest.approx(T_BAR, abs=1e-12)


def test_every_accepted_step_meets_the_tolerance_and_rejections_are_retried():
    """A first step far too large for the tolerance is rejected and retried smaller."""
    tolerance = 1e-7
    result = run(tolerance, dt_initial=0.2)
    stats = result.stats
    assert stats.rejected_error[0] >= 1
    assert np.all(stats.local_errors <= tolerance)
    summary = stats.summary()
    assert summary["adaptive"] is True
    assert summary["rejected_steps"] == stats.rejected_error.sum() + stats.rejected_newton.sum()
    assert summary["dt_min"] <= summary["dt_mean"] <= summary["dt_max"]


def test_the_global_error_follows_the_tolerance():
    """The global error vs the exact crank motion: at most the sum of the local errors allowed
    (no amplification over one second of this mechanism), shrinking like tol^(2/3) (the local
    error is O(Δt³), the global O(Δt²))."""
    tolerances = (1e-5, 1e-7)
    errors = []
    for tolerance in tolerances:
        grid = np.linspace(0.05, 0.95, 19)
        result = run(tolerance, grid)
        error = np.max(np.abs(result.q - exact_points(result.t)))
        assert error <= result.stats.steps * tolerance
        errors.append(error)
    order = math.log(errors[0] / errors[1]) / math.log(tolerances[0] / tolerances[1])
    assert 0.55 < order < 0.8


def test_steps_toward_a_stop_are_equal_and_none_shorter_than_half_the_proposal():
    t, stop, proposal = 0.3, 1.0, 0.3
    sizes = []
    while True:
        dt, lands = step_toward(t, stop, proposal)
        sizes.append(dt)
        t += dt
        if lands:
            break
    assert t == stop
    assert len(sizes) == 3
    assert np.allclose(sizes, 0.7 / 3, rtol=1e-12)


def test_stops_closer_than_the_spacing_are_dropped():
    kept = stop_times([0.5, 0.2, 0.2000001, 0.99999, 0.0], 0.0, 1.0, 1e-3)
    assert list(kept) == [0.2, 0.5, 1.0]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"tolerance": 0.0}, "tolerance must be positive"),
        ({"dt_min": 0.1}, "dt_min <= dt_initial"),
        ({"dt_max": 1e-3}, "dt_initial <= dt_max"),
        ({"safety": 1.5}, "safety"),
        ({"max_growth": 1.0}, "max_growth"),
        ({"hold": 3.0}, "hold"),
        ({"scale": -np.ones(4)}, "scale"),
    ],
)
def test_invalid_controls_are_refused(changes, message):
    arguments = {"tolerance": 1e-6, "dt_initial": 0.01, "dt_min": 1e-4} | changes
    with pytest.raises(ValueError, match=message):
        StepControl(**arguments)
