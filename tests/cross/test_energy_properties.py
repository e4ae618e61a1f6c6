"""Energy balance E + D − W = E(0) of both models over random tether scenarios (hypothesis).

Each example draws the model (the FFRF substructures or the ANCF reference), the damping law
(``modal``, FFRF only; ``kelvin-voigt``; ``none``), the spin drive (rate, ramp, profile), the
initial deviation, the drag (on, at 25 times the paper's force, or off), the substructure or
element count and the time step Δt, and checks

    max_t |E(t) + D(t) − E(0) − W_drive(t) − W_ext(t)| ≤ B,

    B = E_s · [(ΩΔt)²/12 · (1 + ΩT) + N · tol · L F_s / E_s].

Derivation of B. Both integrators are the trapezoidal rule here (ALi3-P is; generalized-α is
at ρ∞ = 1, α_m = α_f = γ = ½, β = ¼: the average-acceleration Newmark scheme with the
equations at the step ends), and the flows D, W are the trapezoidal quadratures of their
powers over each step. For quadratic energies and linear forces the discrete balance is then
exact; what is left is the rule's local error, the third-order term of each step, −Δt³/12
times the third time derivative of the exchanged energy, of relative size (ΩΔt)³/12 for a
motion whose fastest rate is Ω. Over N = T/Δt steps it accumulates to (ΩΔt)²/12 · ΩT times
the energy scale E_s (the largest energy level or flow of the run, the scale of
:attr:`RunResult.energy_balance_error`), plus the (ΩΔt)²/12 · E_s by which the discrete
energy of a trapezoidal solution differs from the exact one at any instant (the same form as
the rigid top's bound in tests/settether/integrator/test_ali3p_properties.py). Newton stops
each step once the position correction is below tol · L, leaving a position error of that
size, on which the largest force F_s does work at most tol · L F_s per step. Ω is measured on
the run itself, as the mass-weighted rate of change of the velocity,
Ω = max_n √(T(Δq̇_n)/T_max)/Δt (T(v) = ½vᵀM(q)v; a harmonic motion at ω gives ω), and F_s
is the larger of the centrifugal tension at full spin (m + ρAL)ω_f²L and the drag
resultant F L.

Kernels: the FFRF tether is n substructures of one length l = 30 m (L = n l), each damping law
with one fixed value (ξ = 0.05; β of the 30 m tether), so the three kernel configurations are
compiled once and reused; Kelvin–Voigt β is given explicitly for the same reason.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from reference.model import build_beam
from settether import api
from settether.model.config import damping_setting
from settether.model.run import build_system

#: length of one FFRF substructure (the kernels depend on it), m
SUBSTRUCTURE_LENGTH = 30.0
#: simulated time of each example, s
T_END = 3.0
#: the Kelvin–Voigt β of the 30 m tether (2ξ/ω₁), held fixed so that one kernel serves every n
KELVIN_VOIGT_TIME = damping_setting(api.load("quick", ["damping.law='kelvin-voigt'"]))[1]

common = {
    "spin.omega_final": st.floats(0.02, 0.3),
    "spin.ramp_time": st.floats(1.0, 10.0),
    "spin.profile": st.sampled_from(["smooth", "linear"]),
    "deviation.kind": st.sampled_from(["curvature", "deflection", "none"]),
    "drag.enabled": st.booleans(),
    "solver.dt": st.sampled_from([0.05, 0.1, 0.2]),
}
ffrf_cases = st.fixed_dictionaries(
    {
        **common,
        "damping.law": st.sampled_from(["modal", "kelvin-voigt", "none"]),
        "ffrf.substructures": st.integers(1, 2),
    }
)
ancf_cases = st.fixed_dictionaries(
    {
        **common,
        "damping.law": st.sampled_from(["kelvin-voigt", "none"]),
        "ancf.elements": st.integers(2, 4),
    }
)


def scenario_of(model, fields):
    """The drawn scenario: ``fields`` on quick, every step stored, the drag at 1 mN/m rotating
    with a 20 s period (25 times the paper's force, so that its work shows in 3 s)."""
    n = fields.get("ffrf.substructures", 1)
    return api.load(
        "quick",
        {
            **fields,
            "model": model,
            "tether.length": n * SUBSTRUCTURE_LENGTH,
            "damping.kelvin_voigt_time": KELVIN_VOIGT_TIME,
            "drag.force_per_length": 1e-3,
            "drag.period": 20.0,
            "solver.t_end": T_END,
            "solver.rho_infinity": 1.0,
            "output.every": 1,
            "output.snapshot_times": [],
        },
    )


def balance_bound(result, kinetic_energy):
    """B of the module docstring for ``result``; ``kinetic_energy(q, v)`` = ½vᵀM(q)v."""
    scenario = result.scenario
    dt, n_q = scenario.solver.dt, result.states.shape[1] // 2
    q, qd = result.states[:, :n_q], result.states[:, n_q:]
    T_max = max(kinetic_energy(qi, vi) for qi, vi in zip(q, qd, strict=True))
    dT_max = max(kinetic_energy(q[i], qd[i + 1] - qd[i]) for i in range(len(q) - 1))
    omega = math.sqrt(dT_max / T_max) / dt
    energy_scale = max(
        np.max(np.abs(flow))
        for flow in (
            result.total_energy,
            result.dissipated_energy,
            result.drive_work,
            result.external_work,
        )
    )
    length, spin = scenario.tether.length, scenario.spin.omega_final
    mass = scenario.contactor.mass + scenario.tether.material.mass_per_length * length
    force_scale = max(mass * spin**2 * length, scenario.drag.force_per_length * length)
    trapezoid = (omega * dt) ** 2 / 12.0 * (1.0 + omega * result.time[-1]) * energy_scale
    newton = result.steps * scenario.solver.tolerance * length * force_scale
    return trapezoid + newton


def check_balance(result, kinetic_energy):
    assert result.status == "completed", result.message
    assert result.steps == round(T_END / result.scenario.solver.dt)
    residual = np.max(np.abs(result.energy_balance_residual))
    assert residual <= balance_bound(result, kinetic_energy)
    # the balance is not trivially zero: the drive does work (either way)
    assert np.max(np.abs(result.drive_work)) > 0.0


@settings(max_examples=6)
@given(fields=ffrf_cases)
def test_ffrf_energy_balance_within_the_trapezoidal_bound(fields):
    scenario = scenario_of("ffrf", fields)
    result = api.run(scenario, plots=False)
    system, _ = build_system(scenario)
    check_balance(result, system.kinetic_energy)


@settings(max_examples=6)
@given(fields=ancf_cases)
def test_ancf_energy_balance_within_the_trapezoidal_bound(fields):
    scenario = scenario_of("ancf", fields)
    result = api.run(scenario, plots=False)
    beam, _ = build_beam(scenario)
    check_balance(result, lambda q, v: beam.kinetic_energy(v))
