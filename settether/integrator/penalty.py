"""Penalty choices for ALi3-P: α scaled to the constraints' effective masses (a choice, not part
of the method), and the smallest scaled penalty with which its iterations reach round-off."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from settether.integrator.system import ConstrainedSystem

__all__ = ["effective_mass_penalty", "smallest_scaled_penalty"]


def smallest_scaled_penalty(contraction: float = 0.1) -> float:
    """ρ_min = 1/c − 1: the smallest ratio ρ = (Δt²/4) α / m of the scaled penalty to the mass
    it constrains with which each iteration of the multiplier update and of the projections
    reduces a constraint residual by at least the factor c (default 0.1: a decimal digit per
    iteration, round-off in 16 of the 30 Newton and 50 projection iterations allowed).

    These iterations (paper eq. 25 and the velocity and acceleration projections) reduce the
    residual of a constraint of effective mass m by about 1/(1 + ρ) per iteration. With α fixed,
    ρ falls like Δt²: the default penalty (1e8 1/s²) gives ρ = 6.25e4 at Δt = 0.05 s but
    2.5e-3 at Δt = 1e-5 s, where they stall above the tolerances ("Newton did not converge",
    "velocity projection stalled"). Measured (quick, deflection start, Δt = 1e-4 s over
    0.05 s): ρ = 1 and 2 fail, 5 to 6.25e4 complete.
    """
    if not 0.0 < contraction < 1.0:
        raise ValueError(f"contraction must be in (0, 1), got {contraction}")
    return 1.0 / contraction - 1.0


def effective_mass_penalty(
    system: ConstrainedSystem, q: np.ndarray, t: float, dt: float, ratio: float = 1e3
) -> np.ndarray:
    """Per-constraint penalty α_k = ratio · (4/Δt²) · m_k, m_k = 1 / (Φ_q M⁻¹ Φ_qᵀ)_kk.

    m_k is the mass that constraint k "sees" (the inverse of its row's compliance); with this
    α the scaled penalty (Δt²/4) α_k is ``ratio`` times m_k for every constraint, so the
    multiplier iteration and the projections contract by about 1/ratio per iteration whatever
    the constraints' units, while the tangent's conditioning grows only like ``ratio``.

    Parameters
    ----------
    system, q, t
        the system and the configuration (s) at which the effective masses are taken.
    dt
        time step, s.
    ratio
        (Δt²/4) α_k / m_k, dimensionless. Larger: fewer multiplier iterations, but a
        factorisation kept from an earlier step goes stale sooner (its penalty part is off by
        about ``ratio`` times the rotation of Φ_q since).

    Raises
    ------
    ValueError
        if M(q) is singular (then choose α by hand).
    """
    Phi_q = sp.csr_matrix(system.constraint_jacobian(q, t))
    try:
        compliance = Phi_q @ splu(sp.csc_matrix(system.mass(q))).solve(Phi_q.T.toarray())
    except RuntimeError as error:
        raise ValueError(f"M(q) is singular: {error}") from error
    return ratio * (4.0 / (dt * dt)) / np.diag(compliance)
