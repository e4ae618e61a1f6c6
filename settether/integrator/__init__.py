"""A generic constrained-dynamics integrator (ALi3-P, MODEL.md §5) that knows no tether.

Use::

    options = Ali3pOptions(dt=1e-3, alpha=1e8)
    initial = consistent_initial_state(system, q0, qd0, t0=0.0, options=options)
    result = integrate(system, initial, n_steps, options, observer=..., record_every=10)
    if result.failure is not None: print(result.failure)
"""

from settether.integrator.ali3p import Observer, consistent_initial_state, integrate, step
from settether.integrator.compiled_terms import CompiledPlan, CompiledTerms
from settether.integrator.options import Ali3pOptions
from settether.integrator.penalty import effective_mass_penalty, smallest_scaled_penalty
from settether.integrator.results import (
    ConvergenceError,
    IntegrationResult,
    RunStatistics,
    StepChunk,
    StepReport,
    StepState,
)
from settether.integrator.system import ConstrainedSystem, FusedTerms
from settether.integrator.tangent import Tangent

__all__ = [
    "Ali3pOptions",
    "CompiledPlan",
    "CompiledTerms",
    "ConstrainedSystem",
    "ConvergenceError",
    "FusedTerms",
    "IntegrationResult",
    "Observer",
    "RunStatistics",
    "StepChunk",
    "StepReport",
    "StepState",
    "Tangent",
    "consistent_initial_state",
    "effective_mass_penalty",
    "integrate",
    "smallest_scaled_penalty",
    "step",
]
