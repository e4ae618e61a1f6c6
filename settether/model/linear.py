"""Linear natural modes of the tether about the straight, unspun, unstressed configuration.

MODEL.md §5–6 (the paper's Table I). At q_s (straight sections along +Y, a = 0, q̇ = 0, θ = 0)
the tangent stiffness is K = −∂Q/∂q (the elastic part: the quadratic-velocity Jacobian
vanishes at rest, and λ = 0 removes the constraint-curvature term), M = M(q_s). With N an
orthonormal basis of the null space of Φ_q(q_s) (the driven root included), the modes solve

    Nᵀ M N v = μ Nᵀ K N v,    ω = 1/√μ,

posed this way round because NᵀKN is positive definite while NᵀMN is singular without the
sections' rotary inertia (μ = 0: massless directions, dropped).

Each mode is classified by where its strain energy sits (K is block diagonal in the groups of
docs/coordinates.md): bending-x (η₁, η₄, ξ_u: EI_x, deflection along u), bending-z (η₂, η₅,
ξ_w: EI_z), axial (η₃, ξ_a), torsion (η_t, ζ).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from settether.model.layout import KINDS, amplitude_groups
from settether.model.run import build_system
from settether.scenario import Scenario

__all__ = ["KINDS", "Mode", "natural_modes"]

#: fraction of μ_max below which a direction counts as massless
_MASSLESS = 1e-12


@dataclass(frozen=True, kw_only=True, eq=False)
class Mode:
    """One linear natural mode."""

    #: one of :data:`KINDS`
    kind: str
    #: 1-based index within its kind, by increasing frequency
    index: int
    #: natural frequency ω, rad/s
    omega: float
    #: mode shape in the coordinates q, (n_q,), mass-normalised (vᵀ M v = 1)
    shape: np.ndarray
    #: strain-energy fraction of each kind, {kind: fraction}
    energy_fractions: dict[str, float]


def natural_modes(scenario: Scenario, *, kernels=None) -> list[Mode]:
    """All finite-frequency modes of the linearised model of ``scenario``, by increasing ω.

    The deviation, drag and damping of the scenario do not enter (straight, unstressed,
    undamped linearisation).
    """
    straight = scenario.replace(
        deviation=replace(scenario.deviation, kind="none"),
        drag=replace(scenario.drag, enabled=False),
    )
    system, q = build_system(straight, kernels)
    lay, kernels = system.layout, system.kernels
    zero = np.zeros_like(q)
    M = system.mass(q).toarray()
    dQ_dq, _ = system.force_jacobians(q, zero, 0.0)
    K = -dQ_dq.toarray()
    K = 0.5 * (K + K.T)
    N = scipy.linalg.null_space(system.constraint_jacobian(q, 0.0).toarray())
    mu, V = scipy.linalg.eigh(N.T @ M @ N, N.T @ K @ N)
    keep = mu > _MASSLESS * mu.max()
    mu, V = mu[keep], V[:, keep]
    order = np.argsort(-mu)
    groups = amplitude_groups(kernels.config.modes)
    stiffness = kernels.data.stiffness
    counters = dict.fromkeys(KINDS, 0)
    modes = []
    for j in order:
        shape = N @ V[:, j]
        shape /= np.sqrt(shape @ M @ shape)
        amplitudes = lay.amplitude_matrix(shape)  # (n, n_a)
        energy = {
            kind: float(np.einsum("ia,ab,ib->", amplitudes[:, g], stiffness[np.ix_(g, g)],
                                  amplitudes[:, g]))
            for kind, g in groups.items()
        }  # fmt: skip
        total = sum(energy.values())
        fractions = {kind: e / total for kind, e in energy.items()}
        kind = max(fractions, key=fractions.get)
        counters[kind] += 1
        modes.append(
            Mode(
                kind=kind,
                index=counters[kind],
                omega=float(1.0 / np.sqrt(mu[j])),
                shape=shape,
                energy_fractions=fractions,
            )
        )
    return modes
